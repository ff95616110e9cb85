"""Held-out evaluation: ``afsnc-drake evaluate SUITE.yaml --gains BEST.yaml --seeds N --out DIR``
(THEORY.md section 13).

Every controller runs on every scenario of the suite over N seeds, with each scenario's own
gains ("paper": the paper's, or the hand-set gains of docs/ARMS.md on other arms) and, with
``--gains``, with the tuned gains. Tuned gains transfer as multipliers: ``BEST.yaml`` (what
``tune`` writes) holds the tuned gains of its ``gains_scenario`` (``best.json`` beside it
names it; the paper scenario without one), and each gain of each suite scenario is that
scenario's own value times BEST's value over ``gains_scenario``'s value, so the tuned
gains fit arms whose gains differ per joint. Only tunable gains may differ in BEST.yaml.

The suite file (YAML)::

    scenarios: [suite/a.yaml, paper]   # relative to the suite file; or presets
    first_seed: 1000                   # --seeds N runs seeds first_seed .. first_seed + N - 1
    initial_q_std: 0.02                # per seed: q(0) += N(0, std^2) per joint (rad)
    duration: null                     # optional override of every scenario's duration (s)
    controllers: [smc, nnsmc, nnsmac, afsnc]

When ``best.json`` is there, the suite must be held out: no suite scenario may be a
training scenario (by file or by content, duration aside) and no seed a training seed.

Each run's per-joint metrics reduce to one number (:mod:`afsnc_drake.studies.runs`). Per scenario,
gain set, controller and metric ``DIR/table.json`` and ``DIR/table.md`` give the IQM of the
runs that finished with its 95 % bootstrap interval, the failure (divergence) rate with its
Wilson interval and the worst case (:mod:`afsnc_drake.core.stats`); ``DIR/<metric>.png`` draws
them. The paper's claims are judged with paired probabilities of improvement over the seeds
(a failed run ranks last): see :func:`paper_claims`. Runs are in ``DIR/runs/<scenario>/``
(one resumable sweep each).
"""

import json
import math
import time
from pathlib import Path

import numpy as np

from afsnc_drake.core.kinds import get_kind, proposed_kind
from afsnc_drake.core.stats import iqm, probability_of_improvement, summarize, wilson_interval
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import (
    RunnerOptions,
    check_sweeps,
    config_json,
    read_manifest,
    study_session,
    warn_manifest_rewritten,
)
from afsnc_drake.studies.evaluate_suite import (
    CONVERGE_BY,
    F_CONVERGE_BY,
    GAIN_SETS,
    MANIFEST,
    METRICS,
    NETWORK_METRICS,
    PAPER_ORDER,
    check_held_out,
    check_seed_count,
    load_gains,
    suite_kinds,
    tuned_point,
)
from afsnc_drake.studies.runs import DESCRIPTIONS, HOOK, reduce_metric


# --- running --------------------------------------------------------------------------------
def labels(suite):
    """A unique folder label per suite scenario (its file stem)."""
    out, seen = [], {}
    for name in suite.scenarios:
        stem = Path(name).stem
        seen[stem] = seen.get(stem, 0) + 1
        out.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return out


def _sweep_configs(suite, seeds, multipliers):
    from afsnc_drake.studies.sweep.config import SweepConfig

    points = [{}] + ([tuned_point(multipliers)] if multipliers is not None else [])
    return [
        (
            label,
            SweepConfig(
                scenario=name,
                duration=suite.duration,
                controllers=suite_kinds(suite),
                seeds=list(seeds),
                initial_q_std=suite.initial_q_std,
                points=points,
                true_f=True,
                extra_metrics=HOOK,
            ),
        )
        for label, name in zip(labels(suite), suite.scenarios)
    ]


def run_evaluate(
    suite,
    out,
    gains=None,
    num_seeds=10,
    resume=False,
    workers=None,
    backend="local",
    scheduler=None,
    progress=True,
    figures=True,
    options=None,
):
    """Runs (or resumes) the evaluation and writes ``table.json``, ``table.md`` and the
    figures into ``out``.

    Args:
        suite: a :class:`SuiteConfig` (see :func:`load_suite`).
        out: output folder.
        gains: optional path of the tuned gains (``tune``'s ``best.yaml``).
        num_seeds: N, the seeds per scenario.
        resume: continue the evaluation in ``out``.
        workers: processes per sweep (default: the number of CPUs).
        backend: ``local`` or ``dask``.
        scheduler: Dask scheduler address (None with ``dask``: one LocalCluster for all).
        progress: show a tqdm progress bar (runs).
        figures: draw one figure per metric.
        options: ``workers``, ``backend``, ``scheduler`` and ``progress`` as one
            :class:`~afsnc_drake.studies.common.RunnerOptions` (instead of the keywords).

    Returns:
        The table (the content of ``table.json``).
    """
    from afsnc_drake.config.paths import validate_output_folder
    from afsnc_drake.files.outputs import write_json, write_text
    from afsnc_drake.studies.sweep.config import RESULTS
    from afsnc_drake.studies.sweep.results import read_results
    from afsnc_drake.studies.sweep.run import run_sweep

    validate_output_folder(out)  # before Path(out): Path("") is the current folder
    options = RunnerOptions.of(options, workers, backend, scheduler, progress).check()
    if isinstance(num_seeds, bool) or not isinstance(num_seeds, int) or num_seeds < 2:
        raise ConfigError(
            "--seeds", f"must be an integer >= 2 (intervals need a sample), got {num_seeds!r}"
        )
    multipliers, meta = load_gains(gains) if gains is not None else (None, None)
    check_seed_count(suite, num_seeds, multipliers)
    seeds = list(range(suite.first_seed, suite.first_seed + num_seeds))
    check_held_out(suite, seeds, meta)
    sweeps = _sweep_configs(suite, seeds, multipliers)

    def rename(index, field):
        if field in ("duration", "control_period") and suite.duration is not None:
            return "duration"
        if field.startswith("seeds"):
            return "--seeds"
        if field == "initial_q_std":
            return field
        if field.startswith("points"):
            return "--gains"
        return f"scenarios[{index}]: {field}"

    check_sweeps(sweeps, rename)  # every run as its sweep checks it, before any write
    manifest = {
        "suite": config_json(suite),
        "seeds": seeds,
        "gains": None if gains is None else str(Path(gains).resolve()),
        "multipliers": multipliers,
    }
    out = Path(out)
    t0 = time.perf_counter()
    with study_session(out, options) as session:
        if resume and (out / MANIFEST).exists():
            old = read_manifest(out / MANIFEST)
            if old is None:
                warn_manifest_rewritten(out / MANIFEST)
            elif old != json.loads(json.dumps(manifest)):
                raise ConfigError(
                    "--resume", f"{out} holds a different evaluation; use a new --out"
                )
        elif not resume and (out / "runs").exists():
            raise ConfigError(
                "--out", f"{out} holds an evaluation: pass --resume to continue it, or a new folder"
            )
        write_json(out / MANIFEST, manifest)
        session.start_cluster()
        sets = len(sweeps[0][1].points)
        per_sweep = sets * len(suite_kinds(suite)) * len(seeds)
        bar = session.progress_bar(per_sweep * len(sweeps), "run", "evaluate")
        records = {}
        for label, cfg in sweeps:
            folder = out / "runs" / label
            run_sweep(cfg, folder, resume=True, options=session.sweep_options())
            records[label] = read_results(folder / RESULTS)[0]
            if bar is not None:
                bar.update(per_sweep)
    table = build_table(suite, seeds, records, multipliers)
    table["meta"].update(
        gains=manifest["gains"],
        tune=meta,
        wall_time_s=time.perf_counter() - t0,
        runs=sum(len(r) for r in records.values()),
    )
    write_json(out / "table.json", table)
    write_text(out / "table.md", format_table(table))
    if figures:
        plot_metrics(table, out)
    return table


# --- statistics -----------------------------------------------------------------------------
def _values(records, kind, point, metric, seeds):
    """Per seed (in order), the run's reduced metric; ``None`` for a failed run."""
    by_seed = {}
    for r in records:
        if r["controller"] == kind and r["point_index"] == point:
            by_seed.setdefault(r["seed"], r)
    out = []
    for s in seeds:
        r = by_seed.get(s)
        if r is None or r["status"] != "ok":
            out.append(None)
        else:
            out.append(reduce_metric(metric, r["metrics"].get(metric)))
    return out


def _with_failures(values):
    """A failed run ranks last: its value is +inf."""
    return np.array([math.inf if v is None else v for v in values], dtype=float)


def build_table(suite, seeds, records, multipliers):
    """The statistics of every scenario, gain set, controller and metric.

    Args:
        suite: the :class:`SuiteConfig`.
        seeds: the evaluation seeds.
        records: scenario label -> its sweep records.
        multipliers: the tuned multipliers, or None (paper gains only).

    Returns:
        A dict: ``meta``, ``results`` (label -> set -> kind -> metric -> the dict of
        :func:`~afsnc_drake.core.stats.summarize`, with ``values`` per seed), ``pairs`` (label
        -> set -> metric -> "a<b" -> [P, low, high]) and ``claims``
        (:func:`paper_claims`).
    """
    from afsnc_drake.config.scenario import load_scenario

    kinds = suite_kinds(suite)
    sets = GAIN_SETS[: 1 if multipliers is None else 2]
    results, pairs = {}, {}
    for label in labels(suite):
        results[label], pairs[label] = {}, {}
        for p, gs in enumerate(sets):
            res = results[label][gs] = {}
            for kind in kinds:
                res[kind] = {}
                for metric in METRICS:
                    if metric in NETWORK_METRICS and not get_kind(kind).uses_network:
                        continue
                    values = _values(records[label], kind, p, metric, seeds)
                    finished = [v for v in values if v is not None]
                    entry = summarize(finished, failures=len(values) - len(finished))
                    with np.errstate(invalid="ignore"):
                        entry["iqm_failures_last"] = float(iqm(_with_failures(values)))
                    entry["values"] = values
                    res[kind][metric] = entry
            pr = pairs[label][gs] = {}
            for metric in ("rms", "t_c", "tv_per_s"):
                pr[metric] = {}
                for i, a in enumerate(kinds):
                    for b in kinds[i + 1 :]:
                        va = _with_failures(res[a][metric]["values"])
                        vb = _with_failures(res[b][metric]["values"])
                        pr[metric][f"{a}<{b}"] = list(probability_of_improvement(va, vb))
    arms = {label: _arm(load_scenario(name)) for label, name in zip(labels(suite), suite.scenarios)}
    table = {
        "meta": {
            "scenarios": dict(zip(labels(suite), suite.scenarios)),
            "arms": arms,
            "seeds": list(seeds),
            "controllers": kinds,
            "gain_sets": list(sets),
            "multipliers": multipliers,
            "initial_q_std": suite.initial_q_std,
        },
        "results": results,
        "pairs": pairs,
    }
    table["claims"] = paper_claims(table)
    return table


def _arm(sc):
    return Path(sc.plant.model).stem


def p_better(table, label, gs, metric, a, b):
    """P(a's metric < b's) over the seeds, [P, low, high], from the table's pairs."""
    pr = table["pairs"][label][gs][metric]
    if f"{a}<{b}" in pr:
        return pr[f"{a}<{b}"]
    p, low, high = pr[f"{b}<{a}"]
    return [1.0 - p, 1.0 - high, 1.0 - low]


def _share(values, limit):
    """Share of runs with a value <= limit (a failed run counts as not), Wilson interval."""
    ok = sum(v is not None and v <= limit for v in values)
    low, high = wilson_interval(ok, len(values))
    return [ok / len(values), low, high]


def paper_claims(table):
    """The paper's four claims, per scenario and gain set.

    - ``ranking``: the RMS order SMC > NNSMC > NNSMAC > AFSNC. ``observed``: the order of
      the IQMs with failed runs ranked last; per adjacent pair of the paper's order, P(the
      later one has lower RMS) over the seeds; ``verdict``: ``holds`` when every pair's
      95 % interval is above 1/2, ``contradicted`` when one is below, else ``unresolved``;
      ``afsnc_best`` likewise for P(AFSNC lower than each other controller).
    - ``converges``: the share of AFSNC's runs with t_c <= 1.6 s (Wilson interval), and of
      the others'.
    - ``f_hat``: the share of each network controller's runs whose estimate settles
      within 2 s.
    - ``chattering``: P(AFSNC's tv_per_s lower than each other controller's), and the
      verdict as for ``afsnc_best``.

    Args:
        table: the table of :func:`build_table` (without claims).

    Returns:
        label -> gain set -> claim -> dict.
    """
    kinds = table["meta"]["controllers"]
    out = {}
    for label, sets in table["results"].items():
        out[label] = {}
        for gs, res in sets.items():
            c = out[label][gs] = {}
            if all(k in kinds for k in PAPER_ORDER):
                order = sorted(
                    kinds, key=lambda k: -_finite_or_inf(res[k]["rms"]["iqm_failures_last"])
                )
                steps = [
                    p_better(table, label, gs, "rms", b, a)
                    for a, b in zip(PAPER_ORDER, PAPER_ORDER[1:])
                ]
                c["ranking"] = {
                    "observed": order,
                    "pairs": {
                        f"{b}<{a}": s for (a, b), s in zip(zip(PAPER_ORDER, PAPER_ORDER[1:]), steps)
                    },
                    "verdict": _verdict(steps),
                }
            proposed = proposed_kind()  # the claims are about the paper's method
            if proposed in kinds:
                others = [k for k in kinds if k != proposed]
                best = [p_better(table, label, gs, "rms", proposed, k) for k in others]
                c[f"{proposed}_best"] = {
                    "pairs": dict(zip(others, best)),
                    "verdict": _verdict(best),
                }
                c["converges"] = {k: _share(res[k]["t_c"]["values"], CONVERGE_BY) for k in kinds}
                c["f_hat"] = {
                    k: _share(res[k]["f_settle"]["values"], F_CONVERGE_BY)
                    for k in kinds
                    if "f_settle" in res[k]
                }
                chat = [p_better(table, label, gs, "tv_per_s", proposed, k) for k in others]
                c["chattering"] = {"pairs": dict(zip(others, chat)), "verdict": _verdict(chat)}
    return out


def _finite_or_inf(x):
    return math.inf if x is None or (isinstance(x, float) and math.isnan(x)) else x


def _verdict(intervals):
    """``holds`` if every P's interval is above 1/2, ``contradicted`` if one is below."""
    if all(low > 0.5 for _, low, _ in intervals):
        return "holds"
    if any(high < 0.5 for _, _, high in intervals):
        return "contradicted"
    return "unresolved"


# --- the table ------------------------------------------------------------------------------
#: Number formats per metric.
FORMATS = {
    "rms": "{:.2e}",
    "rms_late": "{:.2e}",
    "t_c": "{:.2f}",
    "tv_per_s": "{:.0f}",
    "hf_fraction": "{:.2f}",
    "peak_tau": "{:.1f}",
    "tau_rms": "{:.2f}",
    "f_error_rms": "{:.2f}",
    "f_settle": "{:.2f}",
}


def fmt(x, metric):
    """A value of a metric as text: ``never`` for infinity, ``-`` for none."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if x == math.inf:
        return "never"
    return FORMATS[metric].format(x)


def cell(entry, metric):
    """``IQM [low, high]`` of a summary."""
    lo, hi = entry["ci"]
    return f"{fmt(entry['iqm'], metric)} [{fmt(lo, metric)}, {fmt(hi, metric)}]"


def failures(entry):
    """``k/n`` failed runs."""
    return f"{entry['failures']}/{entry['n']}"


def metric_table(table, metric):
    """The Markdown lines of one metric's table: rows scenario x controller, per gain set
    the IQM [95 % CI], the failed runs and the worst case."""
    sets = table["meta"]["gain_sets"]
    head = "| scenario | controller | " + " | ".join(
        f"{gs}: IQM [95 % CI] | {gs}: failed | {gs}: worst" for gs in sets
    )
    lines = [head + " |", "| --- | --- |" + " --- | --- | --- |" * len(sets)]
    for label, by_set in table["results"].items():
        for kind in table["meta"]["controllers"]:
            if metric not in by_set[sets[0]][kind]:
                continue
            cells = []
            for gs in sets:
                e = by_set[gs][kind][metric]
                cells += [cell(e, metric), failures(e), fmt(e["worst"], metric)]
            lines.append(f"| {label} | {get_kind(kind).label} | " + " | ".join(cells) + " |")
    return lines


def format_table(table):
    """The Markdown of ``table.md``: the claims, then one table per metric."""
    meta = table["meta"]
    lines = [
        "# Held-out evaluation (afsnc-drake evaluate, THEORY.md section 13)",
        "",
        f"{len(meta['scenarios'])} scenarios x {len(meta['controllers'])} controllers x "
        f"{len(meta['seeds'])} seeds ({meta['seeds'][0]}..{meta['seeds'][-1]}), gain sets: "
        f"{', '.join(meta['gain_sets'])}. IQM over the runs that finished, with its 95 % "
        "percentile-bootstrap interval over the seeds; failed = diverged runs; worst = the "
        "largest value of a finished run (never: did not converge).",
        "",
        "## The paper's claims",
        "",
    ]
    lines += claims_table(table)
    for metric in METRICS:
        unit, what = DESCRIPTIONS[metric]
        lines += ["", f"## {metric}{f' ({unit})' if unit else ''}: {what}", ""]
        lines += metric_table(table, metric)
    return "\n".join(lines) + "\n"


def _p(triple):
    p, lo, hi = triple
    return f"{p:.2f} [{lo:.2f}, {hi:.2f}]"


def claims_table(table):
    """Markdown lines: each claim's verdict per scenario and gain set."""
    sets = table["meta"]["gain_sets"]
    lines = [
        "| scenario | "
        + " | ".join(
            f"{gs}: RMS order (IQM) | {gs}: paper order | {gs}: AFSNC best RMS | "
            f"{gs}: AFSNC t_c <= {CONVERGE_BY:g} s | {gs}: AFSNC f_hat <= {F_CONVERGE_BY:g} s "
            f"| {gs}: AFSNC least chattering"
            for gs in sets
        )
        + " |",
        "| --- |" + " --- | --- | --- | --- | --- | --- |" * len(sets),
    ]
    for label, by_set in table["claims"].items():
        cells = []
        for gs in sets:
            c = by_set[gs]
            order = (
                " > ".join(get_kind(k).label for k in c["ranking"]["observed"])
                if "ranking" in c
                else "-"
            )
            cells += [
                order,
                c.get("ranking", {}).get("verdict", "-"),
                c.get(f"{proposed_kind()}_best", {}).get("verdict", "-"),
                _share_text(c.get("converges", {}).get(proposed_kind())),
                _share_text(c.get("f_hat", {}).get(proposed_kind())),
                c.get("chattering", {}).get("verdict", "-"),
            ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def _share_text(share):
    if share is None:
        return "-"
    p, lo, hi = share
    return f"{p:.0%} [{lo:.0%}, {hi:.0%}]"


# --- figures --------------------------------------------------------------------------------
def plot_metrics(table, out):
    """One figure per metric, ``out/<metric>.png``: per scenario and controller the IQM
    with its 95 % interval, the paper's gains (open) beside the tuned ones (filled), one
    panel per arm.

    Returns:
        The paths written.
    """
    from afsnc_drake.views.plots import STYLE, pyplot, save_figure

    plt = pyplot()

    meta = table["meta"]
    sets = meta["gain_sets"]
    kinds = meta["controllers"]
    arms = list(dict.fromkeys(meta["arms"].values()))
    paths = []
    for metric in METRICS:
        unit, what = DESCRIPTIONS[metric]
        by_arm = [[lab for lab in table["results"] if meta["arms"][lab] == arm] for arm in arms]
        fig, axes = plt.subplots(
            len(arms),
            1,
            figsize=(max(7.0, 1.3 * max(len(b) for b in by_arm) + 2), 3.4 * len(arms)),
            squeeze=False,
        )
        width = 0.8 / (len(kinds) * len(sets))
        positive = metric != "hf_fraction"
        for ax, arm, labs in zip(axes[:, 0], arms, by_arm):
            drawn = []  # the IQMs drawn on this panel
            for ki, kind in enumerate(kinds):
                for si, gs in enumerate(sets):
                    xs, ys, lo, hi, never = [], [], [], [], []
                    for x, lab in enumerate(labs):
                        e = table["results"][lab][gs][kind].get(metric)
                        if e is None:
                            continue
                        pos = x - 0.4 + width * (ki * len(sets) + si + 0.5)
                        y, (a, b) = e["iqm"], e["ci"]
                        if y is None or not math.isfinite(y):
                            never.append(pos)
                            continue
                        xs.append(pos)
                        ys.append(y)
                        drawn.append(y)
                        lo.append(y - a if a is not None and math.isfinite(a) else 0.0)
                        hi.append(b - y if b is not None and math.isfinite(b) else 0.0)
                    color = STYLE[kind]["color"]
                    ax.errorbar(
                        xs,
                        ys,
                        yerr=[lo, hi],
                        fmt="o",
                        color=color,
                        mfc=color if gs == "tuned" else "white",
                        ms=5,
                        capsize=2,
                        lw=1,
                        label=f"{get_kind(kind).label} ({gs} gains)",
                    )
                    for pos in never:
                        ax.annotate(
                            "x",
                            (pos, 0.98),
                            xycoords=("data", "axes fraction"),
                            color=color,
                            ha="center",
                            va="top",
                        )
            ax.set_xticks(range(len(labs)), labs, rotation=20, ha="right", fontsize=8)
            ax.set_xlim(-0.6, len(labs) - 0.4)
            if positive and drawn and max(drawn) > 0:  # none or all zero (short runs): linear
                ax.set_yscale("log")
            ax.set_ylabel(f"{metric}{f' ({unit})' if unit else ''}")
            ax.set_title(f"{arm}", fontsize=9)
            ax.grid(axis="y", alpha=0.3)
        axes[0, 0].legend(fontsize=7, ncol=len(kinds), loc="lower left", bbox_to_anchor=(0, 1.08))
        fig.suptitle(
            f"{metric}: {what}\nIQM and 95 % bootstrap interval over "
            f"{len(meta['seeds'])} seeds (x: IQM undefined or never)",
            fontsize=9,
        )
        fig.tight_layout()
        path = Path(out) / f"{metric}.png"
        save_figure(fig, path)
        paths.append(path)
    return paths
