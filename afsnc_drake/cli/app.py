"""The ``afsnc-drake`` command line (THEORY.md section 9).

Subcommands:
    run [SCENARIO] --controller KIND --out DIR: one controller; writes DIR/log.npz and
        DIR/metrics.json. With --meshcat it is drawn live in Meshcat (loopback only by
        default); with --replay FILE.html it is recorded into a self-contained replay.
    compare [SCENARIO] --out DIR: the four controllers; writes DIR/<kind>/log.npz and
        metrics.json, DIR/table.md and the figures DIR/fig2_position.png ...
        fig6_f_estimate.png. --meshcat and --replay as for run, with the four arms side
        by side in one view.
    sweep SWEEP.yaml --out DIR [--resume] [--workers N] [--backend local|dask]: a
        parallel, resumable Monte Carlo / parameter sweep (see :mod:`afsnc_drake.studies.sweep`).
    drive SCENARIO --lcm-url URL [--controller KIND] [--out DIR]: the controller alone,
        in real time, against a robot on an LCM bus (drake-iiwa-driver in torque-only
        mode, or ``sim-robot``); writes DIR/log.npz, timing.npz and metrics.json
        (:mod:`afsnc_drake.hardware.programs`, docs/HARDWARE.md).
    sim-robot SCENARIO --lcm-url URL [--out DIR]: the simulated iiwa alone, in real time
        (Drake's hardware_sim pattern); writes DIR/log.npz and metrics.json.
    tune TUNE.yaml --out DIR: equal-budget tuning of every controller (Optuna); writes
        DIR/best.yaml and DIR/trials.jsonl (see :mod:`afsnc_drake.studies.tune`).
    evaluate SUITE.yaml [--gains BEST.yaml] --seeds N --out DIR: held-out scenarios with
        intervals; writes DIR/table.md, table.json and figures
        (:mod:`afsnc_drake.studies.evaluate`).

The contract, for every subcommand (the handling is in one place, :func:`run_command`, so
that subcommands added later inherit it): exit 0 on success; bad input prints one line
``afsnc-drake: error: <field or option>: <message>`` and exits with 2, before any output
is written; a simulation that diverges prints one line with its time and joint and exits
with 3; a sweep some of whose runs failed exits with 1 (one line saying how many); an
interrupt exits with 130. Warnings are one line each (``afsnc-drake: warning: ...``).
Anything else is a bug: one line ``afsnc-drake: internal error: ...`` and exit 1, with
the traceback only when ``AFSNC_DRAKE_TRACEBACK=1`` is set. Nothing is half-written:
outputs are staged and moved into place together (:mod:`afsnc_drake.files.outputs`).
"""

import argparse
import contextlib
import logging
import math
import os
import sys
import warnings

from afsnc_drake.config.checks import InputWarning
from afsnc_drake.config.params import CONTROLLER_KINDS
from afsnc_drake.config.scenario import PRESETS
from afsnc_drake.errors import ConfigError, SimulationDiverged

PROG = "afsnc-drake"


def _add_scenario_arg(parser):
    parser.add_argument(
        "scenario",
        nargs="?",
        default="paper",
        help=f"a preset ({', '.join(PRESETS)}) or a YAML file (default: paper)",
    )


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line (like bad scenario input), exit 2.

    Args:
        *args: as for ``argparse.ArgumentParser``.
        **kwargs: as for ``argparse.ArgumentParser``.
    """

    def error(self, message):
        """Prints ``<prog>: error: <message> (see --help)`` and exits with status 2.

        Args:
            message: argparse's description of the problem.
        """
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser():
    """The argparse parser of ``afsnc-drake``."""
    parser = OneLineErrorParser(
        prog=PROG, description="AFSNC and its sliding-mode baselines on a Drake arm."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="simulate one controller")
    _add_scenario_arg(run)
    run.add_argument(
        "--controller",
        default="afsnc",
        choices=CONTROLLER_KINDS,
        help="controller kind (default: afsnc)",
    )
    run.add_argument("--out", default="out/run", help="output folder (default: out/run)")
    add_meshcat_args(run)
    run.set_defaults(func=cmd_run)

    compare = sub.add_parser(
        "compare", help="all four controllers, the paper's Table and Figures 2-6"
    )
    _add_scenario_arg(compare)
    compare.add_argument(
        "--out", default="out/compare", help="output folder (default: out/compare)"
    )
    compare.add_argument("--no-figures", action="store_true", help="skip drawing the figures")
    add_meshcat_args(compare)
    compare.set_defaults(func=cmd_compare)

    sweep = sub.add_parser(
        "sweep",
        help="Monte Carlo / parameter sweep over local cores (or a Dask cluster), resumable",
    )
    sweep.add_argument("sweep_file", metavar="SWEEP.yaml", help="the sweep file")
    sweep.add_argument("--out", required=True, help="output folder")
    sweep.add_argument(
        "--resume", action="store_true", help="continue the sweep in --out, skipping finished runs"
    )
    sweep.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes (default: number of CPUs)",
    )
    sweep.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local process pool (default) or Dask distributed",
    )
    sweep.add_argument(
        "--scheduler", default=None, help="Dask scheduler address (default: start a LocalCluster)"
    )
    sweep.add_argument(
        "--run-timeout",
        type=float,
        default=None,
        metavar="S",
        help="a run still going after S seconds is stopped and recorded as an error "
        "(default: 3600)",
    )
    sweep.add_argument(
        "--worker-memory",
        type=float,
        default=None,
        metavar="MB",
        help="address-space limit of each local worker (RLIMIT_AS, MB): a run that needs "
        "more fails as an error of its own instead of waking the OOM killer (default: none)",
    )
    sweep.add_argument(
        "--worker-timeout",
        type=float,
        default=None,
        metavar="S",
        help="with Dask: give up when the scheduler or every worker has been gone for S "
        "seconds (default: 60)",
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)
    add_real_robot_commands(sub)
    add_fair_parsers(sub)
    return parser


def add_real_robot_commands(sub):
    """Adds the ``drive`` and ``sim-robot`` subcommands (docs/HARDWARE.md) to the
    subparsers ``sub``."""
    drive = sub.add_parser(
        "drive",
        help="the controller alone, in real time, against a robot on an LCM bus "
        "(drake-iiwa-driver in torque-only mode, or sim-robot)",
    )
    _add_scenario_arg(drive)
    _add_lcm_url_arg(drive)
    drive.add_argument(
        "--controller",
        default="afsnc",
        choices=CONTROLLER_KINDS,
        help="controller kind (default: afsnc)",
    )
    drive.add_argument("--out", default="out/drive", help="output folder (default: out/drive)")
    drive.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="seconds to control after the first status (default: the scenario's "
        "duration; inf: until Ctrl-C)",
    )
    drive.add_argument(
        "--start-guard",
        type=float,
        default=0.3,
        metavar="S",
        help="seconds of valid status before the first command (default 0.3; "
        "drake-iiwa-driver aborts on a command within 0.25 s of its first status)",
    )
    drive.set_defaults(func=cmd_drive)

    robot = sub.add_parser(
        "sim-robot",
        help="the simulated iiwa alone, in real time, on an LCM bus (Drake's hardware_sim)",
    )
    _add_scenario_arg(robot)
    _add_lcm_url_arg(robot)
    robot.add_argument(
        "--out", default="out/sim_robot", help="output folder (default: out/sim_robot)"
    )
    robot.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated seconds (default: the scenario's duration; inf: until Ctrl-C)",
    )
    robot.add_argument(
        "--no-gravity-compensation",
        action="store_true",
        help="apply the commanded torque alone (default: add gravity compensation, as a "
        "real iiwa in torque mode does)",
    )
    robot.set_defaults(func=cmd_sim_robot)


def _add_lcm_url_arg(parser):
    parser.add_argument(
        "--lcm-url",
        default=None,
        metavar="URL",
        help="the LCM URL, e.g. udpm://239.255.76.67:7667?ttl=0 (default: the scenario's "
        "interface.lcm_url; memq:// reaches only this process)",
    )


def _add_runner_args(parser):
    """The sweep-runner options of ``tune`` and ``evaluate``."""
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--resume", action="store_true", help="continue the work in --out")
    parser.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: number of CPUs)"
    )
    parser.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local process pool (default) or Dask distributed",
    )
    parser.add_argument(
        "--scheduler", default=None, help="Dask scheduler address (default: start a LocalCluster)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_fair_parsers(sub):
    """Adds ``tune`` and ``evaluate`` (the fair comparison, THEORY.md section 13)."""
    tune = sub.add_parser(
        "tune",
        help="tune every controller's gains with the same budget on training scenarios "
        "(Optuna), resumable",
    )
    tune.add_argument("tune_file", metavar="TUNE.yaml", help="the tune file")
    _add_runner_args(tune)
    tune.set_defaults(func=cmd_tune)

    evaluate = sub.add_parser(
        "evaluate",
        help="every controller on held-out scenarios over N seeds: IQM, 95 %% bootstrap "
        "intervals, failure rates, worst cases",
    )
    evaluate.add_argument("suite_file", metavar="SUITE.yaml", help="the suite file")
    evaluate.add_argument(
        "--gains",
        default=None,
        metavar="BEST.yaml",
        help="tuned gains (tune's best.yaml), evaluated beside each scenario's own gains",
    )
    evaluate.add_argument("--seeds", type=int, default=10, help="seeds per scenario (default 10)")
    evaluate.add_argument("--no-figures", action="store_true", help="skip the figures")
    _add_runner_args(evaluate)
    evaluate.set_defaults(func=cmd_evaluate)


def add_meshcat_args(parser):
    """Adds the Meshcat options (``--meshcat``, ``--rate``, ``--meshcat-host``,
    ``--meshcat-port``, ``--replay``) to a subcommand's parser."""
    group = parser.add_argument_group("Meshcat (Drake's browser viewer)")
    group.add_argument(
        "--meshcat",
        action="store_true",
        help="watch the run live in Meshcat (the URL is printed): the arm, "
        "a translucent ghost at the desired qd(t) and the tip paths",
    )
    group.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="R",
        help="target real-time rate with --meshcat (default 1 = real time; "
        "0 = as fast as possible)",
    )
    group.add_argument(
        "--meshcat-host",
        default=None,
        metavar="HOST",
        help="interface Meshcat listens on (default localhost, loopback "
        "only; '*' or 0.0.0.0 = every interface, exposing the viewer: warned about)",
    )
    group.add_argument(
        "--meshcat-port",
        type=int,
        default=None,
        metavar="PORT",
        help="Meshcat's TCP port (default: the first free one in 7000-7099)",
    )
    group.add_argument(
        "--replay",
        default=None,
        metavar="FILE.html",
        help="record the run and write a self-contained replay that opens in any browser from disk",
    )


#: Hosts that make Meshcat listen on every network interface.
EVERY_INTERFACE = ("*", "0.0.0.0", "::", "[::]", "")


def wants_meshcat(args):
    """Checks the Meshcat options of ``args`` (see :func:`add_meshcat_args`), warning
    when the viewer would listen on every interface.

    Args:
        args: parsed arguments with the Meshcat options.

    Returns:
        True when the run should go through Meshcat (``--meshcat`` or ``--replay``).

    Raises:
        ConfigError: an option that needs ``--meshcat`` without it, a rate or port out of
            range, or a replay file that cannot be written (checked before the run).
    """
    from afsnc_drake.model.validation import validate_output_file

    if args.replay is not None:
        validate_output_file(args.replay, "--replay", (".html", ".htm"))
    if not args.meshcat and (
        args.rate is not None or args.meshcat_host is not None or args.meshcat_port is not None
    ):
        raise ConfigError("--meshcat", "--rate, --meshcat-host and --meshcat-port need --meshcat")
    if args.rate is not None and not (math.isfinite(args.rate) and args.rate >= 0):
        raise ConfigError(
            "--rate", f"must be a real-time rate >= 0 (0 = as fast as possible), got {args.rate:g}"
        )
    if args.meshcat_port is not None and not 1 <= args.meshcat_port <= 65535:
        raise ConfigError(
            "--meshcat-port", f"must be a TCP port in 1..65535, got {args.meshcat_port}"
        )
    if args.meshcat_host is not None and args.meshcat_host.strip() in EVERY_INTERFACE:
        warnings.warn(
            InputWarning(
                "--meshcat-host",
                f"{args.meshcat_host or repr('')} listens on every network interface: anyone "
                "who can reach this machine can open the viewer; prefer localhost, and "
                "ssh -L 7000:localhost:7000 to watch from elsewhere",
            ),
            stacklevel=2,
        )
    return bool(args.meshcat or args.replay is not None)


def _start_meshcat(args):
    from afsnc_drake.views.meshcat import DEFAULT_HOST, start_meshcat

    host = args.meshcat_host if args.meshcat_host is not None else DEFAULT_HOST
    try:
        return start_meshcat(host, args.meshcat_port)
    except ConfigError as exc:  # named after the options, not the function's arguments
        option = {"meshcat.host": "--meshcat-host", "meshcat.port": "--meshcat-port"}
        raise ConfigError(option.get(exc.field, exc.field), exc.message) from None


def run_in_meshcat(args, scenario, controllers, on_result=None, keep_going=False):
    """Runs ``controllers`` on ``scenario`` drawn in Meshcat as the Meshcat options of
    ``args`` say (see :func:`add_meshcat_args`; check them first with
    :func:`wants_meshcat`).

    Args:
        args: parsed arguments with the Meshcat options.
        scenario: the Scenario.
        controllers: controller kinds.
        on_result: optional callable ``(kind, result)`` called after each run.
        keep_going: go on after a run that diverges (see
            :func:`~afsnc_drake.views.meshcat.simulate_in_meshcat`).

    Returns:
        (runs, write_replay): the list of
        :class:`~afsnc_drake.views.meshcat.MeshcatRun`, and a callable that writes the
        replay if ``--replay`` asked for one (call it after saving the results: the replay
        is optional, the results are not). A run that diverges raises SimulationDiverged
        with the callable as its ``write_replay`` attribute.
    """
    from afsnc_drake.views.meshcat import simulate_in_meshcat, write_replay

    rate = args.rate if args.meshcat else 0.0
    if rate is None:
        rate = 1.0
    meshcat = _start_meshcat(args)
    if args.meshcat:
        print(
            f"Meshcat: open {meshcat.web_url()} (listening on "
            f"{args.meshcat_host or 'localhost'}:{meshcat.port()}); "
            f"target real-time rate {rate:g}",
            flush=True,
        )

    def save_replay():
        if args.replay is None:
            return
        try:
            size = write_replay(meshcat, args.replay)
        except OSError as exc:
            raise ConfigError(
                "--replay",
                f"could not write {args.replay} ({exc.strerror or exc}); the results are saved",
            ) from None
        print(
            f"wrote replay {args.replay} ({size / 1e6:.1f} MB; open it in a browser, "
            f"no network needed)"
        )

    try:
        runs = simulate_in_meshcat(
            scenario,
            controllers,
            meshcat,
            rate=rate,
            record=args.meshcat or args.replay is not None,
            live=args.meshcat,
            on_result=on_result,
            keep_going=keep_going,
        )
    except SimulationDiverged as exc:
        exc.write_replay = save_replay
        raise
    if args.meshcat and sys.stdin is not None and sys.stdin.isatty():
        # Keep the server up for the user at a terminal (the recording is in the viewer:
        # Open Controls > Animations); scripts and pipes do not wait.
        try:
            input(f"Meshcat is still serving {meshcat.web_url()}: press Enter to quit. ")
        except EOFError:
            pass
    return runs, save_replay


def _format_row(values):
    return " / ".join(f"{v:.4f}" if v is not None else "-" for v in values)


def _warn_limits(resolved, result, kind):
    """Warns (one line each) where a run went beyond the URDF's limits."""
    from afsnc_drake.model.validation import limit_warnings

    for warning in limit_warnings(resolved.model, result, kind):
        warnings.warn(warning, stacklevel=2)


def cmd_run(args):
    """``afsnc-drake run``: one controller on one scenario."""
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.files.outputs import RUN_FILES, save_or_rescue
    from afsnc_drake.loop.assembly import build_closed_loop
    from afsnc_drake.loop.simulation import run_checked
    from afsnc_drake.model.validation import resolve_scenario, validate_output_folder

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
    weights = ", weights.npz" if args.controller != "smc" else ""
    print(f"wrote {args.out}/log.npz, metrics.json{weights}")
    _warn_limits(resolved, result, args.controller)
    if save_replay is not None:
        save_replay()
    return 0


def cmd_compare(args):
    """``afsnc-drake compare``: the four controllers on one scenario, table and figures."""
    import time

    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.files.outputs import save_or_rescue
    from afsnc_drake.model.validation import resolve_scenario, validate_output_folder
    from afsnc_drake.studies.compare import comparison_files, run_comparison, write_comparison

    visual = wants_meshcat(args)
    validate_output_folder(args.out, files=comparison_files())
    scenario = load_scenario(args.scenario)
    resolved = []

    def started(r):
        resolved.append(r)
        print(
            f"comparing {', '.join(CONTROLLER_KINDS)} on scenario '{r.name}' "
            f"({r.duration:g} s, T = {r.control_period * 1e3:g} ms)",
            flush=True,
        )

    wall0 = time.perf_counter()
    save_replay = None
    if visual:
        started(resolve_scenario(scenario))  # all four controllers, before Meshcat starts
        comparison, save_replay = _compare_in_meshcat(args, scenario)
    else:
        comparison = run_comparison(
            scenario, progress=lambda line: print(line, flush=True), started=started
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


def _compare_in_meshcat(args, scenario):
    """The four controllers of ``compare`` drawn side by side in one Meshcat view (and one
    replay); returns (the :class:`~afsnc_drake.studies.compare.Comparison`, the replay writer)."""
    from afsnc_drake.studies.compare import Comparison, _pair

    def progress(kind, result):
        if isinstance(result, SimulationDiverged):
            print(f"  {kind:7s} DIVERGED: {result}", flush=True)
        else:
            print(f"  {kind:7s} rms {_pair(result.metrics['rms'])} rad", flush=True)

    runs, save_replay = run_in_meshcat(
        args, scenario, CONTROLLER_KINDS, on_result=progress, keep_going=True
    )
    comparison = Comparison(
        scenario,
        {r.kind: r.result for r in runs if r.error is None},
        {r.kind: r.error for r in runs if r.error is not None},
    )
    return comparison, save_replay


def cmd_sweep(args):
    """``afsnc-drake sweep``: a parallel, resumable sweep."""
    from afsnc_drake.studies.sweep import (
        RESULTS,
        check_sweep_options,
        count_runs,
        load_sweep,
        read_results,
        run_sweep,
    )

    check_sweep_options(args)
    if args.backend == "dask":
        _adopt_dask_logging()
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
            workers=args.workers,
            backend=args.backend,
            scheduler=args.scheduler,
            progress=not args.no_progress,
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


def _real_robot_setup(args):
    """The scenario, LCM URL and checked options of ``drive`` / ``sim-robot``."""
    import math

    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.model.validation import validate_output_folder, validate_scenario

    scenario = load_scenario(args.scenario)
    validate_scenario(scenario)
    validate_output_folder(args.out)
    if args.duration is not None and not (args.duration > 0 and not math.isnan(args.duration)):
        raise ConfigError("--duration", f"must be > 0 s (or inf), got {args.duration}")
    guard = getattr(args, "start_guard", 0.0)
    if not (guard >= 0 and math.isfinite(guard)):
        raise ConfigError("--start-guard", f"must be >= 0 s, got {guard}")
    url = args.lcm_url if args.lcm_url is not None else scenario.interface.lcm_url
    if not url:
        raise ConfigError("--lcm-url", "must be an LCM URL, e.g. udpm://239.255.76.67:7667?ttl=0")
    if url.startswith("memq"):
        print(
            f"afsnc-drake: note: {url} is in-process: nothing outside this process can answer "
            "(give --lcm-url udpm://...)",
            file=sys.stderr,
        )
    return scenario, url


def cmd_drive(args):
    """``afsnc-drake drive``: the controller alone against a robot on an LCM bus."""
    from afsnc_drake.hardware.programs import drive

    scenario, url = _real_robot_setup(args)
    result = drive(
        scenario, args.controller, url, duration=args.duration, start_guard=args.start_guard
    )
    result.save(args.out)
    print(f"wrote {args.out}/log.npz, timing.npz and metrics.json")
    if "diverged" in result.metrics:
        print(f"afsnc-drake: error: {result.metrics['diverged']}", file=sys.stderr)
        return 3
    return 130 if result.metrics["stopped_by_signal"] else 0


def cmd_sim_robot(args):
    """``afsnc-drake sim-robot``: the simulated iiwa alone on an LCM bus."""
    from afsnc_drake.hardware.programs import sim_robot

    scenario, url = _real_robot_setup(args)
    result = sim_robot(
        scenario,
        url,
        duration=args.duration,
        gravity_compensation=not args.no_gravity_compensation,
    )
    result.save(args.out)
    print(f"wrote {args.out}/log.npz and metrics.json")
    return 130 if result.metrics["stopped_by_signal"] else 0


def cmd_tune(args):
    """``afsnc-drake tune``: equal-budget tuning of every controller (THEORY.md section 13)."""
    from afsnc_drake.studies.tune import BEST_YAML, kinds_of, load_tune, run_tune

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
            workers=args.workers,
            backend=args.backend,
            scheduler=args.scheduler,
            progress=not args.no_progress,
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
    from afsnc_drake.studies.evaluate import load_suite, run_evaluate, suite_kinds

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
            workers=args.workers,
            backend=args.backend,
            scheduler=args.scheduler,
            progress=not args.no_progress,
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


def _adopt_dask_logging():
    """Imports Dask (which gives its loggers handlers of their own at import) and puts the
    one-line handler of :func:`_one_line_warnings` in their place (ERROR and above)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return  # the sweep says how to install it
    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"]
    for name in ["distributed", *names]:
        logger = logging.getLogger(name)
        if logger.handlers or name == "distributed":
            logger.handlers[:] = [_OneLine(level=logging.ERROR)]
            logger.propagate = False


def _one_line(text, limit=400):
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


class _OneLine(logging.Handler):
    """Prints a log record as one warning line on stderr."""

    one_line = True

    def emit(self, record):
        """Prints ``afsnc-drake: warning: <logger>: <message>`` in one line.

        Args:
            record: the log record.
        """
        name = record.name.split(".")[0]
        text = record.getMessage().strip()
        if not text and record.exc_info and record.exc_info[1] is not None:
            exc = record.exc_info[1]
            text = f"{type(exc).__name__}: {exc}"
        print(f"{PROG}: warning: {name}: {_one_line(text)}", file=sys.stderr)


@contextlib.contextmanager
def _one_line_warnings():
    """Prints warnings as one line each on stderr while a command runs: the library's own
    (:class:`~afsnc_drake.config.checks.InputWarning`) and the log messages of Drake and Dask.
    numpy's
    RuntimeWarnings about empty or overflowing arithmetic are dropped: what they concern
    (a metric over an empty window, a diverging state) is reported by the results."""

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RuntimeWarning):
            return
        print(f"{PROG}: warning: {_one_line(message)}", file=sys.stderr)

    # Drake's log (WARNING and above; its INFO lines are dropped: the command says what it
    # does) and Dask's client and local cluster (ERROR and above), one line each.
    levels = {"drake": logging.WARNING, "distributed": logging.ERROR, "asyncio": logging.ERROR}
    saved = {}
    for name, level in levels.items():
        logger = logging.getLogger(name)
        saved[name] = logger.handlers[:], logger.propagate
        logger.handlers[:] = [_OneLine(level=level)]
        logger.propagate = False
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        try:
            yield
        finally:
            for name, (handlers, propagate) in saved.items():
                logger = logging.getLogger(name)
                logger.handlers[:], logger.propagate = handlers, propagate


def run_command(func, args):
    """Runs one subcommand under the command line's contract (see the module docstring):
    the one place where errors become an exit status and one line on stderr.

    Args:
        func: the subcommand, a callable of ``args`` returning the exit status.
        args: the parsed arguments.

    Returns:
        The exit status.
    """
    from afsnc_drake.studies.sweep import SweepError

    try:
        with _one_line_warnings():
            return func(args)
    except ConfigError as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 3
    except SweepError as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"{PROG}: error: out of memory", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: one line, the traceback on request
        if os.environ.get("AFSNC_DRAKE_TRACEBACK"):
            raise
        print(
            f"{PROG}: internal error: {type(exc).__name__}: {_one_line(exc, 300)} (please "
            "report it; AFSNC_DRAKE_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


def main(argv=None):
    """Entry point of the ``afsnc-drake`` console script.

    Args:
        argv: the arguments (None: ``sys.argv[1:]``).

    Returns:
        The exit status (see the module docstring).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_command(args.func, args)


if __name__ == "__main__":
    sys.exit(main())
