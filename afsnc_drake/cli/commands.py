"""The handlers of the simulation subcommands of ``afsnc-drake``: ``run``, ``compare``,
``sweep``, ``tune`` and ``evaluate``. Each takes the parsed arguments and returns the exit
status; errors are left to :func:`afsnc_drake.cli.app.run_command`. The library is imported
inside each handler, so that ``afsnc-drake --help`` stays quick."""

import sys
import warnings

from afsnc_drake.cli.messages import PROG, adopt_dask_logging
from afsnc_drake.cli.viewer import run_in_meshcat, wants_meshcat
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.errors import SimulationDiverged


def _format_row(values):
    return " / ".join(f"{v:.4f}" if v is not None else "-" for v in values)


def _warn_limits(resolved, result, kind):
    """Warns (one line each) where a run went beyond the URDF's limits."""
    from afsnc_drake.config.run_checks import limit_warnings

    for warning in limit_warnings(resolved.model, result, kind):
        warnings.warn(warning, stacklevel=2)


def cmd_run(args):
    """``afsnc-drake run``: one controller on one scenario."""
    from afsnc_drake.config.paths import validate_output_folder
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.files.outputs import RUN_FILES, save_or_rescue
    from afsnc_drake.loop.assembly import build_closed_loop
    from afsnc_drake.loop.simulation import run_checked
    from afsnc_drake.model.resolve import resolve_scenario

    visual = wants_meshcat(args)
    validate_output_folder(args.out, files=RUN_FILES)
    scenario = load_scenario(args.scenario)
    if visual:
        resolved = resolve_scenario(scenario)  # every field, before Meshcat starts
    else:
        loop = build_closed_loop(scenario, args.controller)  # parses and checks the model once
        resolved = loop.resolved
    print(
        f"running {args.controller} on scenario '{resolved.name}' "
        f"({resolved.duration:g} s, T = {resolved.control_period * 1e3:g} ms)",
        flush=True,
    )
    save_replay = None
    try:
        if visual:
            runs, save_replay = run_in_meshcat(args, scenario, [args.controller])
            result = runs[0].result
        else:
            result = run_checked(loop)
    except SimulationDiverged as exc:
        if getattr(exc, "write_replay", None) is not None:
            exc.write_replay()  # the replay shows the divergence
        raise
    save_or_rescue(result.save, args.out)  # saved before anything optional can fail
    m = result.metrics
    print(
        f"{args.controller}: rms {_format_row(m['rms'])} rad, rms_late "
        f"{_format_row(m['rms_late'])} rad, peak_tau {_format_row(m['peak_tau'])} N m, "
        f"{m['wall_time_s']:.2f} s wall ({m['realtime_factor']:.0f}x real time, "
        f"{m['control_step']} step)"
    )
    weights = ", weights.npz" if get_kind(args.controller).uses_network else ""
    print(f"wrote {args.out}/log.npz, metrics.json{weights}")
    _warn_limits(resolved, result, args.controller)
    if save_replay is not None:
        save_replay()
    return 0


def cmd_compare(args):
    """``afsnc-drake compare``: the controllers of ``--controllers`` (default: the paper's
    four) on one scenario, table and figures."""
    import time

    from afsnc_drake.config.paths import validate_output_folder
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.files.outputs import save_or_rescue
    from afsnc_drake.model.resolve import resolve_scenario
    from afsnc_drake.studies.compare import (
        compared_kinds,
        comparison_files,
        run_comparison,
        write_comparison,
    )

    visual = wants_meshcat(args)
    kinds = compared_kinds(getattr(args, "controllers", None))
    validate_output_folder(args.out, files=comparison_files(kinds))
    scenario = load_scenario(args.scenario)
    resolved = []

    def started(r):
        resolved.append(r)
        print(
            f"comparing {', '.join(kinds)} on scenario '{r.name}' "
            f"({r.duration:g} s, T = {r.control_period * 1e3:g} ms)",
            flush=True,
        )

    wall0 = time.perf_counter()
    save_replay = None
    if visual:
        started(resolve_scenario(scenario))  # all four controllers, before Meshcat starts
        comparison, save_replay = _compare_in_meshcat(args, scenario, kinds)
    else:
        comparison = run_comparison(
            scenario, kinds, progress=lambda line: print(line, flush=True), started=started
        )
    if not args.no_figures:
        print("drawing figures", flush=True)
    save_or_rescue(
        lambda out: write_comparison(comparison, out, figures=not args.no_figures), args.out
    )
    print(
        f"wrote {args.out}/<kind>/log.npz, metrics.json, {args.out}/table.md"
        + ("" if args.no_figures else " and fig2_position.png ... fig6_f_estimate.png")
        + f" ({time.perf_counter() - wall0:.1f} s)"
    )
    for kind, result in comparison.results.items():
        _warn_limits(resolved[0], result, kind)
    if save_replay is not None:
        save_replay()
    for kind, exc in comparison.diverged.items():
        print(f"{PROG}: error: {kind}: {exc}", file=sys.stderr)
    return 3 if comparison.diverged else 0


def _compare_in_meshcat(args, scenario, kinds):
    """The controllers ``kinds`` of ``compare`` drawn side by side in one Meshcat view (and one
    replay); returns (the :class:`~afsnc_drake.studies.compare.Comparison`, the replay writer)."""
    from afsnc_drake.studies.compare import Comparison, format_pair

    def progress(kind, result):
        if isinstance(result, SimulationDiverged):
            print(f"  {kind:7s} DIVERGED: {result}", flush=True)
        else:
            print(f"  {kind:7s} rms {format_pair(result.metrics['rms'])} rad", flush=True)

    runs, save_replay = run_in_meshcat(args, scenario, kinds, on_result=progress, keep_going=True)
    comparison = Comparison(
        scenario,
        {r.kind: r.result for r in runs if r.error is None},
        {r.kind: r.error for r in runs if r.error is not None},
        order=tuple(kinds),
    )
    return comparison, save_replay


def cmd_sweep(args):
    """``afsnc-drake sweep``: a parallel, resumable sweep."""
    from afsnc_drake.studies.common import RunnerOptions
    from afsnc_drake.studies.sweep.config import RESULTS, check_sweep_options, count_runs
    from afsnc_drake.studies.sweep.results import read_results
    from afsnc_drake.studies.sweep.run import run_sweep
    from afsnc_drake.studies.sweep.study import load_sweep

    check_sweep_options(args)
    if args.backend == "dask":
        adopt_dask_logging()
    cfg = load_sweep(args.sweep_file)
    print(
        f"sweep {args.sweep_file}: {count_runs(cfg)} runs ({', '.join(cfg.controllers)}) -> "
        f"{args.out}",
        flush=True,
    )
    try:
        info = run_sweep(
            cfg,
            args.out,
            resume=args.resume,
            options=RunnerOptions.from_args(args),
            run_timeout=args.run_timeout,
            worker_memory_mb=args.worker_memory,
            worker_timeout=args.worker_timeout,
        )
    except KeyboardInterrupt:
        done = len({r["id"] for r in read_results(f"{args.out}/{RESULTS}")[0]})
        print(
            f"{PROG}: interrupted: {done} runs are in {args.out}/{RESULTS}; continue with --resume",
            file=sys.stderr,
        )
        return 130
    print(
        f"{info['done_now']} runs done now ({info['done_before']} before) of "
        f"{info['total']} in {info['wall_time_s']:.1f} s on {info['workers']} "
        f"worker(s) ({info['backend']})"
    )
    for kind, e in info["summary"].items():
        rms = " / ".join(f"{v:.4f}" for v in e.get("rms_median", [])) or "-"
        print(
            f"  {kind}: {e['ok']}/{e['runs']} ok, {e['diverged']} diverged, "
            f"{e['error']} errors, median rms {rms} rad"
        )
    print(f"wrote {args.out}/results.jsonl, summary.md, summary.json, rms_distribution.png")
    failed = info["failed"]
    if failed:
        first = failed[0]
        print(
            f"{PROG}: error: {len(failed)} of {info['total']} runs failed (status error in "
            f"{args.out}/{RESULTS}); the first, {first['id']}: {first['message']}",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_tune(args):
    """``afsnc-drake tune``: equal-budget tuning of every controller (THEORY.md section 13)."""
    from afsnc_drake.studies.common import RunnerOptions
    from afsnc_drake.studies.tune import run_tune
    from afsnc_drake.studies.tune_config import BEST_YAML, kinds_of, load_tune

    cfg = load_tune(args.tune_file)
    kinds = kinds_of(cfg)
    print(
        f"tune {args.tune_file}: {cfg.budget} trials per controller ({', '.join(kinds)}), "
        f"{len(cfg.training.scenarios)} training scenarios x {len(cfg.training.seeds)} seeds "
        f"-> {args.out}",
        flush=True,
    )
    try:
        info = run_tune(
            cfg,
            args.out,
            resume=args.resume,
            options=RunnerOptions.from_args(args),
        )
    except KeyboardInterrupt:
        print(
            f"afsnc-drake: interrupted: the finished trials are in {args.out}/trials.jsonl; "
            f"continue with --resume",
            file=sys.stderr,
        )
        return 130
    print(f"{info['trials']} trials in {info['wall_time_s']:.1f} s")
    for kind, b in info["best"].items():
        mult = ", ".join(f"{g} x{m:.3g}" for g, m in b["params"].items())
        print(
            f"  {kind}: best objective {b['value']:.4g} (trial {b['number']}; its scenario "
            f"gains {b['first_value']:.4g}): {mult}"
        )
    print(f"wrote {args.out}/{BEST_YAML}, best.json, trials.jsonl, tuning.png")
    return 0


def cmd_evaluate(args):
    """``afsnc-drake evaluate``: held-out scenarios, N seeds, intervals (THEORY.md section 13)."""
    from afsnc_drake.studies.common import RunnerOptions
    from afsnc_drake.studies.evaluate import run_evaluate
    from afsnc_drake.studies.evaluate_suite import load_suite, suite_kinds

    suite = load_suite(args.suite_file)
    print(
        f"evaluate {args.suite_file}: {len(suite.scenarios)} scenarios x "
        f"{len(suite_kinds(suite))} controllers x {args.seeds} seeds"
        + (f", paper and tuned gains ({args.gains})" if args.gains else ", paper gains")
        + f" -> {args.out}",
        flush=True,
    )
    try:
        table = run_evaluate(
            suite,
            args.out,
            gains=args.gains,
            num_seeds=args.seeds,
            resume=args.resume,
            options=RunnerOptions.from_args(args),
            figures=not args.no_figures,
        )
    except KeyboardInterrupt:
        print(
            f"afsnc-drake: interrupted: the finished runs are in {args.out}/runs; "
            f"continue with --resume",
            file=sys.stderr,
        )
        return 130
    meta = table["meta"]
    print(f"{meta['runs']} runs in {meta['wall_time_s']:.1f} s")
    print(
        f"wrote {args.out}/table.md, table.json"
        + ("" if args.no_figures else " and one figure per metric (<metric>.png)")
    )
    return 0
