"""Regenerates docs/FAIR_COMPARISON.md, docs/figures/fair/*.png and docs/fair/: the fair
comparison of THEORY.md section 13. Every number of the report comes from the runs this
script makes (or finds finished in ``--out``).

Usage (from the repository root, with ``pip install -e ".[tune]"``)::

    python docs/make_fair_comparison.py [--out out/fair] [--seeds 10] [--workers N] [--fresh]

It runs ``afsnc-drake tune scenarios/fair/tune.yaml --out OUT/tune`` and
``afsnc-drake evaluate scenarios/fair/suite.yaml --gains OUT/tune/best.yaml --seeds N
--out OUT/eval`` (both resumable: a second call continues an interrupted study, or only
renders a finished one; ``--fresh`` deletes ``OUT`` first), copies the figures, the tuned
gains and the tables into ``docs/``, and writes ``docs/FAIR_COMPARISON.md``.
"""

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The installed package (pip install . or pip install -e .): it holds the compiled step.

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.core.kinds import get_kind, paper_kinds
from afsnc_drake.files.outputs import write_text
from afsnc_drake.studies.evaluate import cell, failures, fmt, run_evaluate
from afsnc_drake.studies.evaluate_suite import (
    CONVERGE_BY,
    F_CONVERGE_BY,
    PAPER_ORDER,
    load_suite,
)
from afsnc_drake.studies.runs import DESCRIPTIONS
from afsnc_drake.studies.tune import run_tune
from afsnc_drake.studies.tune_config import load_tune

#: The paper's four kinds, in its order (the registry's other kinds are not in these studies).
PAPER_KINDS = paper_kinds()

#: Table labels, from the kind registry.
LABELS = {k: get_kind(k).label for k in PAPER_KINDS}

TUNE = ROOT / "scenarios" / "fair" / "tune.yaml"
SUITE = ROOT / "scenarios" / "fair" / "suite.yaml"
DOC = ROOT / "docs" / "FAIR_COMPARISON.md"
FIGURES = ROOT / "docs" / "figures" / "fair"
DATA = ROOT / "docs" / "fair"
#: The metrics drawn in the report (all are in docs/fair/table.md).
SHOWN = ("rms", "t_c", "tv_per_s", "f_settle", "peak_tau")


def _load():
    return os.getloadavg()


def describe(name):
    """The first comment sentence of a scenario file (or the preset's description)."""
    if name == "paper":
        return "the paper's own scenario (THEORY.md section 5), 20 s"
    lines = []
    for line in Path(name).read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("# ").strip())
    text = " ".join(lines)
    for prefix in ("Held-out: ", "Training (tune) scenario, "):
        text = text.removeprefix(prefix)
    return text.split(". ")[0].rstrip(".")


def rel(path):
    """A path relative to the repository (for the report)."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def _p(triple):
    p, lo, hi = triple
    return f"{p:.2f} [{lo:.2f}, {hi:.2f}]"


def _share(triple):
    p, lo, hi = triple
    return f"{p:.0%} [{lo:.0%}, {hi:.0%}]"


def gains_section(cfg, best, best_yaml):
    """The tuned gains: multipliers, objective values, absolute gains on each arm."""
    from afsnc_drake.studies.evaluate_suite import load_gains
    from afsnc_drake.studies.tune_best import tuned_scenario

    multipliers, _ = load_gains(best_yaml)
    paper = load_scenario("paper")
    three = load_scenario(ROOT / "scenarios" / "three_link.yaml")
    tuned_paper = tuned_scenario(paper, multipliers)
    tuned_three = tuned_scenario(three, multipliers)
    bound = math.log(cfg.relative_range)
    lines = [
        "| controller | objective at its given gains (trial 0) | best objective (trial) | "
        "multipliers | tuned gains, 2-link arm | tuned gains, 3-link arm | within 10 % of the "
        "range's end (log scale) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind in PAPER_KINDS:
        b = best["controllers"][kind]
        mult = ", ".join(f"{g} x{m:.2f}" for g, m in b["params"].items())

        def gains(sc, kind=kind, b=b):
            p = getattr(sc.controllers, kind)
            return ", ".join(f"{g} = {_vec(getattr(p, g))}" for g in b["params"])

        near = [g for g, m in b["params"].items() if abs(math.log(m)) > 0.9 * bound]
        lines.append(
            f"| {LABELS[kind]} | {b['first_value']:.3f} | {b['value']:.3f} ({b['number']}) | "
            f"{mult} | {gains(tuned_paper)} | {gains(tuned_three)} | "
            f"{', '.join(near) if near else '-'} |"
        )
    return lines


def _vec(x):
    import numpy as np

    a = np.atleast_1d(np.asarray(x, dtype=float))
    if np.all(a == a[0]):
        return f"{a[0]:.3g}"
    return "(" + ", ".join(f"{v:.3g}" for v in a) + ")"


def metric_section(table, metric):
    """Rows scenario x controller: paper gains and tuned gains side by side."""
    lines = [
        "| scenario | controller | paper gains: IQM [95 % CI] | failed | tuned gains: IQM "
        "[95 % CI] | failed | worst (paper / tuned) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, by_set in table["results"].items():
        for kind in table["meta"]["controllers"]:
            if metric not in by_set["paper"][kind]:
                continue
            p, t = by_set["paper"][kind][metric], by_set["tuned"][kind][metric]
            lines.append(
                f"| {label} | {LABELS[kind]} | {cell(p, metric)} | {failures(p)} | "
                f"{cell(t, metric)} | {failures(t)} | {fmt(p['worst'], metric)} / "
                f"{fmt(t['worst'], metric)} |"
            )
    return lines


def _count(claims, claim, gs, verdict):
    return sum(c[gs][claim]["verdict"] == verdict for c in claims.values())


def claims_sections(table):
    """The verdict on each of the paper's claims, with the per-scenario evidence.

    Returns:
        (lines, summary rows for the short table).
    """
    claims = table["claims"]
    labels = list(claims)
    n = len(labels)
    # The claims were made for the paper scenario: it is the reference when in the suite.
    ref = "paper" if "paper" in claims else labels[0]
    kinds = table["meta"]["controllers"]
    order = " > ".join(LABELS[k] for k in PAPER_ORDER)
    lines, summary = [], []

    def share_summary(title, claim):
        """The short table's row of a claim about AFSNC's share of runs."""
        verdicts = {
            gs: [share_verdict(claims[lb][gs][claim]["afsnc"]) for lb in labels]
            for gs in ("paper", "tuned")
        }
        on_ref = {gs: _share(claims[ref][gs][claim]["afsnc"]) for gs in verdicts}
        summary.append(
            (
                title,
                f"most runs: {tally(verdicts['paper'])}; {ref} scenario {on_ref['paper']}",
                f"most runs: {tally(verdicts['tuned'])}; {ref} scenario {on_ref['tuned']}",
                overall(verdicts["tuned"], on_ref["tuned"] + " of runs", ref),
            )
        )

    # 1. Ranking.
    lines += [
        f"### 1. The RMS ranking {order}",
        "",
        "Observed order of the IQMs of the RMS error (failed runs ranked last), and the "
        "paired sign tests of the paper's three steps: P(the next controller of the paper's "
        "order has the lower RMS on a seed), with its 95 % Wilson interval. *holds*: every "
        "step's interval is above 1/2; *contradicted*: one is below; else *unresolved*.",
        "",
        "| scenario | paper gains: order | steps P | verdict | tuned gains: order | steps P | "
        "verdict |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label in labels:
        row = [label]
        for gs in ("paper", "tuned"):
            r = claims[label][gs]["ranking"]
            row += [
                " > ".join(LABELS[k] for k in r["observed"]),
                "; ".join(_p(v) for v in r["pairs"].values()),
                f"**{r['verdict']}**",
            ]
        lines.append("| " + " | ".join(row) + " |")
    counts = {
        gs: {v: _count(claims, "ranking", gs, v) for v in ("holds", "contradicted", "unresolved")}
        for gs in ("paper", "tuned")
    }
    best = {
        gs: {
            v: _count(claims, "afsnc_best", gs, v) for v in ("holds", "contradicted", "unresolved")
        }
        for gs in ("paper", "tuned")
    }
    lines += [
        "",
        f"With the paper's gains the full order holds on {counts['paper']['holds']} of {n} "
        f"scenarios and is contradicted on {counts['paper']['contradicted']}; with equal-budget "
        f"tuned gains it holds on {counts['tuned']['holds']} and is contradicted on "
        f"{counts['tuned']['contradicted']} ({counts['tuned']['unresolved']} unresolved). "
        f"AFSNC has a significantly lower RMS than each other controller on "
        f"{best['paper']['holds']} of {n} scenarios with the paper's gains and on "
        f"{best['tuned']['holds']} with tuned gains (significantly not the best on "
        f"{best['paper']['contradicted']} and {best['tuned']['contradicted']}).",
        "",
    ]
    on_paper = " > ".join(LABELS[k] for k in claims[ref]["tuned"]["ranking"]["observed"])
    rank_v = {
        gs: [claims[lb][gs]["ranking"]["verdict"] for lb in labels] for gs in ("paper", "tuned")
    }
    best_v = {
        gs: [claims[lb][gs]["afsnc_best"]["verdict"] for lb in labels] for gs in ("paper", "tuned")
    }
    summary.append(
        (
            f"RMS ranking {order}",
            f"order: {tally(rank_v['paper'])}; AFSNC best: {tally(best_v['paper'])}",
            f"order: {tally(rank_v['tuned'])}; AFSNC best: {tally(best_v['tuned'])}",
            "full order "
            + overall(
                rank_v["tuned"], f"{claims[ref]['tuned']['ranking']['verdict']} ({on_paper})", ref
            )
            + "; AFSNC lowest RMS "
            + overall(best_v["tuned"], claims[ref]["tuned"]["afsnc_best"]["verdict"], ref),
        )
    )

    # 2. Convergence by 1.6 s.
    lines += [
        f"### 2. AFSNC's error converges by {CONVERGE_BY:g} s",
        "",
        f"Share of runs with t_c <= {CONVERGE_BY:g} s on every joint (t_c: |e_i| <= 2 mrad "
        "from then on; a failed run counts as not converged), with its Wilson interval, for "
        "AFSNC and the best other controller.",
        "",
        "| scenario | paper gains: AFSNC | best other | tuned gains: AFSNC | best other |",
        "| --- | --- | --- | --- | --- |",
    ]
    all_ok = {"paper": 0, "tuned": 0}
    for label in labels:
        row = [label]
        for gs in ("paper", "tuned"):
            conv = claims[label][gs]["converges"]
            others = max((k for k in kinds if k != "afsnc"), key=lambda k: conv[k][0])
            row += [_share(conv["afsnc"]), f"{LABELS[others]} {_share(conv[others])}"]
            all_ok[gs] += conv["afsnc"][0] == 1.0
        lines.append("| " + " | ".join(row) + " |")
    pc = claims[ref]
    late = [lb for lb in labels if changes_late(table["meta"]["scenarios"][lb])]
    steady = [lb for lb in labels if lb not in late]
    lines += [
        "",
        f"On {len(late)} scenarios ({', '.join(late)}) the reference or the plant changes "
        f"after {CONVERGE_BY:g} s (a minimum-jerk move that ends at 2 s, a step or a payload "
        f"change at 5 s): where that change takes the error out of the 2 mrad band, t_c "
        f"measures the recovery from it, not the start-up transient the claim is about. On "
        f"the other {len(steady)} the median share of AFSNC's "
        f"runs converged by {CONVERGE_BY:g} s is "
        f"{_median([claims[lb]['paper']['converges']['afsnc'][0] for lb in steady]):.0%} with "
        f"the paper's gains and "
        f"{_median([claims[lb]['tuned']['converges']['afsnc'][0] for lb in steady]):.0%} with "
        "tuned gains; each run starts from a q(0) perturbed by the seed, so its initial error "
        "differs from the paper's single run.",
        "",
        f"AFSNC converges by {CONVERGE_BY:g} s in every run on {all_ok['paper']} of {n} "
        f"scenarios with the paper's gains and on {all_ok['tuned']} with tuned gains. On the "
        f"{ref} scenario (q(0) perturbed per seed) the share is "
        f"{_share(pc['paper']['converges']['afsnc'])} with the paper's gains and "
        f"{_share(pc['tuned']['converges']['afsnc'])} with tuned gains.",
        "",
    ]
    share_summary(f"AFSNC converges by {CONVERGE_BY:g} s", "converges")

    # 3. f_hat within 2 s.
    net = [k for k in kinds if k != "smc"]
    lines += [
        f"### 3. The estimate f_hat converges to f within {F_CONVERGE_BY:g} s",
        "",
        f"Share of runs whose f_hat settles within {F_CONVERGE_BY:g} s on every joint: the "
        "first time after which |f_i - f_hat_i| stays within 10 % of the RMS of f_i (against "
        "the 0.1 s moving average of f, as in docs/REPRODUCTION.md) for the rest of the run.",
        "",
        "| scenario | "
        + " | ".join(f"paper gains: {LABELS[k]}" for k in net)
        + " | "
        + " | ".join(f"tuned gains: {LABELS[k]}" for k in net)
        + " |",
        "| --- |" + " --- |" * (2 * len(net)),
    ]
    f_ok = {"paper": 0, "tuned": 0}
    for label in labels:
        row = [label]
        for gs in ("paper", "tuned"):
            fh = claims[label][gs]["f_hat"]
            row += [_share(fh[k]) for k in net]
            f_ok[gs] += fh["afsnc"][0] == 1.0
        lines.append("| " + " | ".join(row) + " |")
    lines += [
        "",
        f"AFSNC's estimate settles within {F_CONVERGE_BY:g} s in every run on {f_ok['paper']} "
        f"of {n} scenarios with the paper's gains and on {f_ok['tuned']} with tuned gains.",
        "",
    ]
    share_summary(f"f_hat converges within {F_CONVERGE_BY:g} s", "f_hat")

    # 4. Chattering.
    others = [k for k in kinds if k != "afsnc"]
    lines += [
        "### 4. AFSNC chatters least",
        "",
        "Paired sign tests of tv_per_s (total variation of the torque per second over "
        "t >= 2 s, mean over joints): P(AFSNC's is lower than the other's on a seed), with "
        "its Wilson interval; *holds* when all three intervals are above 1/2.",
        "",
        "| scenario | "
        + " | ".join(f"paper gains: vs {LABELS[k]}" for k in others)
        + " | verdict | "
        + " | ".join(f"tuned gains: vs {LABELS[k]}" for k in others)
        + " | verdict |",
        "| --- |" + " --- |" * (2 * len(others) + 2),
    ]
    for label in labels:
        row = [label]
        for gs in ("paper", "tuned"):
            ch = claims[label][gs]["chattering"]
            row += [_p(ch["pairs"][k]) for k in others] + [f"**{ch['verdict']}**"]
        lines.append("| " + " | ".join(row) + " |")
    chat = {
        gs: {
            v: _count(claims, "chattering", gs, v) for v in ("holds", "contradicted", "unresolved")
        }
        for gs in ("paper", "tuned")
    }
    lines += [
        "",
        f"AFSNC chatters significantly least on {chat['paper']['holds']} of {n} scenarios "
        f"with the paper's gains and on {chat['tuned']['holds']} with tuned gains "
        f"(significantly not least on {chat['paper']['contradicted']} and "
        f"{chat['tuned']['contradicted']}).",
        "",
    ]
    chat_v = {
        gs: [claims[lb][gs]["chattering"]["verdict"] for lb in labels] for gs in ("paper", "tuned")
    }
    summary.append(
        (
            "AFSNC chatters least",
            tally(chat_v["paper"]),
            tally(chat_v["tuned"]),
            overall(chat_v["tuned"], claims[ref]["tuned"]["chattering"]["verdict"], ref),
        )
    )
    return lines, summary


def changes_late(name):
    """Whether a scenario's reference or plant changes after the start (a minimum-jerk
    move, a step disturbance, a payload change)."""
    sc = load_scenario(name)
    return (
        type(sc.reference).__name__ == "MinimumJerk"
        or type(sc.disturbance).__name__ == "Step"
        or sc.plant.payload_change is not None
    )


def _median(values):
    import numpy as np

    return float(np.median(values)) if values else math.nan


def share_verdict(share):
    """A share's verdict: *holds* when its Wilson interval is above 1/2 (most runs),
    *contradicted* when below, else *unresolved*."""
    _, low, high = share
    return "holds" if low > 0.5 else "contradicted" if high < 0.5 else "unresolved"


def tally(verdicts):
    """``holds h, contradicted c, unresolved u (of n)`` over scenarios."""
    n = len(verdicts)
    parts = [
        f"{sum(v == w for v in verdicts)} {w}" for w in ("holds", "contradicted", "unresolved")
    ]
    return f"{', '.join(p for p in parts if not p.startswith('0 '))} (of {n})"


def overall(verdicts, on_paper, ref):
    """The verdict column: the suite's tally, then the reference scenario's verdict."""
    h = sum(v == "holds" for v in verdicts)
    c = sum(v == "contradicted" for v in verdicts)
    if h == len(verdicts):
        word = "**holds** on every scenario"
    elif c == len(verdicts):
        word = "**does not hold** on any scenario"
    elif h == 0:
        word = "**not supported**: holds on no scenario"
    else:
        word = f"**holds on {h} of {len(verdicts)} scenarios**"
    return f"{word}; on {ref}: {on_paper}"


def render(cfg, best, best_yaml, table, timing):
    """The Markdown of docs/FAIR_COMPARISON.md."""
    meta = table["meta"]
    n_seeds = len(meta["seeds"])
    claim_lines, summary = claims_sections(table)
    obj = cfg.objective
    lines = [
        "# A fair comparison: equal tuning budgets, held-out scenarios, confidence intervals",
        "",
        "The paper compares its controller at its own gains against baselines at fixed gains, in "
        "single runs; docs/REPRODUCTION.md does the same. Here every controller gets the same "
        "tuning budget on the same training scenarios and seeds, and all of them are then "
        "evaluated, at their given gains and at their tuned gains, on held-out scenarios and "
        "seeds nobody tuned on, with 95 % intervals (THEORY.md section 13).",
        "",
        f"**Generated** by `python docs/make_fair_comparison.py` (the study ran for "
        f"{timing['tune_s'] / 60:.1f} min of tuning and {timing['eval_s'] / 60:.1f} min of "
        f"evaluation, {timing['total_s'] / 60:.1f} min in all, on {os.cpu_count()} CPUs with "
        f"{timing['workers']} worker processes; 1-minute load average {timing['load_start']:.1f} "
        f"at the start and {timing['load_end']:.1f} at the end, the machine being shared). "
        "Every number below comes from those runs; rerun the script rather than editing "
        "this file.",
        "",
        "## In short",
        "",
        "| claim of the paper | paper's gains (held-out suite) | equal-budget tuned gains "
        "| verdict under a fair comparison |",
        "| --- | --- | --- | --- |",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in summary]
    lines += [
        "",
        f"{len(meta['scenarios'])} held-out scenarios x 4 controllers x 2 gain sets x "
        f"{n_seeds} seeds = {table['meta']['runs']} runs.",
        "",
        "## The protocol",
        "",
        "### Tuning (`afsnc-drake tune scenarios/fair/tune.yaml --out DIR`)",
        "",
        f"- **Budget**: {cfg.budget} trials per controller, the same for all four, in rounds "
        f"of {cfg.batch} per controller; Optuna's TPE sampler (multivariate, constant liar, "
        f"{cfg.startup_trials} random start-up trials, seed {cfg.seed}). The first trial of "
        "every controller is its given gains, so no tuned controller is worse than its "
        "given gains on the training objective.",
        f"- **Search space, the same rule for every controller**: each gain of the law it "
        f"uses (THEORY.md section 4) times a multiplier drawn log-uniformly from "
        f"[1/{cfg.relative_range:g}, {cfg.relative_range:g}], applied to the gain's value in "
        "each scenario (so one trial fits both arms, per-joint gains keep their ratios): "
        + "; ".join(f"{LABELS[k]}: {', '.join(v)}" for k, v in cfg.space.items())
        + ". Not tuned: the exponent r = 3/5 (the theory fixes it), the network's structure "
        "(b = 12, sigma, c_span: the same for the three network controllers), and xi0 = 10: "
        "with xi constant, as in the paper's simulation, (K1 + xi) is the only place xi "
        "enters, so NNSMAC is NNSMC with K1 + xi0, and tuning K1 covers it.",
        "- **Training**: "
        + ", ".join(f"`{rel(s)}` ({describe(s)})" for s in cfg.training.scenarios)
        + f"; seeds {cfg.training.seeds}, each perturbing q(0) by N(0, "
        f"{cfg.training.initial_q_std:g}^2) rad per joint and redrawing random sources; "
        + (
            f"{cfg.training.duration:g} s per run."
            if cfg.training.duration is not None
            else "each scenario's own duration."
        ),
        f"- **Objective** (the same for all; lower is better), per run: "
        f"J = rms / {obj.rms_scale:g} rad + {obj.torque_weight:g} tau_rms / "
        f"{obj.torque_scale:g} N m + {obj.chattering_weight:g} tv_per_s / "
        f"{obj.chattering_scale:g} N m/s, capped at {obj.failure_cost:g}; a run that diverges "
        f"costs {obj.failure_cost:g}. rms: RMS tracking error over all joints and samples; "
        "tau_rms: RMS torque; tv_per_s: total variation of the torque per second over "
        "t >= 2 s (chattering). A trial's value is the mean over its runs. The weights were "
        "fixed before any run: 10 mrad of RMS error costs as much as 100 N m of RMS torque "
        "or 10^4 N m/s of torque variation.",
        "",
        "### Evaluation (`afsnc-drake evaluate scenarios/fair/suite.yaml --gains DIR/best.yaml "
        f"--seeds {n_seeds}`)",
        "",
        f"- **Seeds** {meta['seeds'][0]} to {meta['seeds'][-1]}, none a training seed; each "
        f"perturbs q(0) by N(0, {meta['initial_q_std']:g}^2) rad per joint and redraws the "
        "random sources (sensor noise).",
        "- **Gain sets**: *paper* = each scenario's own gains (the paper's on the 2-link arm; "
        "on the 3-link arm the hand-set gains of docs/ARMS.md, the only gains it had); "
        "*tuned* = those gains times the tuned multipliers.",
        "- **Statistics** (`afsnc_drake/core/stats.py`): per metric the interquartile mean (IQM) "
        "of the runs that finished, with a 95 % percentile-bootstrap interval over the seeds "
        "(4000 resamples); the failure (divergence) count; the worst finished run. Claims "
        "about orderings use paired sign tests over the seeds (a failed run ranks last) with "
        "Wilson intervals.",
        "- **The suite**, held out (checked: no file or content shared with training, no "
        "seed shared):",
        "",
        "| scenario | arm | what | duration |",
        "| --- | --- | --- | --- |",
    ]
    for label, name in meta["scenarios"].items():
        sc = load_scenario(name)
        lines.append(f"| {label} | {meta['arms'][label]} | {describe(name)} | {sc.duration:g} s |")
    lines += [
        "",
        "## The tuned gains",
        "",
        f"Best trial per controller after {cfg.budget} trials (`docs/fair/best.yaml`, the "
        "paper scenario with the tuned gains, is what `afsnc-drake compare` or `run` read; "
        "`docs/fair/trials.jsonl` holds every trial):",
        "",
    ]
    lines += gains_section(cfg, best, best_yaml)
    lines += [
        "",
        "![Tuning history: each trial's objective and the best so far, per controller.]"
        "(figures/fair/tuning.png)",
        "",
        "## The suite, with intervals",
        "",
        "IQM over the finished runs [95 % bootstrap interval], failed runs out of "
        f"{n_seeds}, and the worst finished run. All metrics are in `docs/fair/table.md`.",
        "",
    ]
    for metric in SHOWN:
        unit, what = DESCRIPTIONS[metric]
        lines += [f"### {metric}{f' ({unit})' if unit else ''}: {what}", ""]
        lines += [
            f"![{metric}: IQM and 95 % interval per scenario and controller, paper gains "
            f"open, tuned gains filled.](figures/fair/{metric}.png)",
            "",
        ]
        if metric in ("rms", "t_c", "tv_per_s"):
            lines += metric_section(table, metric) + [""]
    lines += ["## The paper's claims under a fair comparison", ""] + claim_lines
    lines += notes(table, best) + [
        "## How to regenerate",
        "",
        "```bash",
        'pip install -e ".[tune]"',
        "python docs/make_fair_comparison.py            # resumes or re-renders out/fair",
        "python docs/make_fair_comparison.py --fresh    # discards out/fair first",
        "```",
        "",
    ]
    return "\n".join(lines)


def notes(table, best):
    """Observations the tables support, each computed."""
    res = table["results"]
    lines = ["## Notes", ""]
    # NNSMAC at constant xi is NNSMC with K1 + xi0: their tuned objectives should be close.
    b = best["controllers"]
    lines.append(
        f"- With xi constant NNSMAC is NNSMC with K1 + xi0 (THEORY.md section 4): a check of "
        f"the tuner is that the two reach similar training objectives, "
        f"{b['nnsmc']['value']:.3f} (NNSMC) and {b['nnsmac']['value']:.3f} (NNSMAC), from "
        f"{b['nnsmc']['first_value']:.3f} and {b['nnsmac']['first_value']:.3f} at their given "
        "gains (which differ by xi0 = 10 in K1 + xi)."
    )
    fails = {
        gs: sum(
            res[lab][gs][k]["rms"]["failures"] for lab in res for k in table["meta"]["controllers"]
        )
        for gs in ("paper", "tuned")
    }
    worst = []
    for gs in ("paper", "tuned"):
        for lab in res:
            for k in table["meta"]["controllers"]:
                if res[lab][gs][k]["rms"]["failures"]:
                    worst.append(f"{LABELS[k]} on {lab} ({gs}: {failures(res[lab][gs][k]['rms'])})")
    lines.append(
        f"- Failed (diverged) runs: {fails['paper']} with the paper's gains, {fails['tuned']} "
        "with tuned gains" + (f": {'; '.join(worst)}." if worst else ".")
    )
    near = {
        k: [
            g
            for g, m in v["params"].items()
            if abs(math.log(m)) > 0.9 * math.log(best["relative_range"])
        ]
        for k, v in b.items()
    }
    if any(near.values()):
        lines.append(
            "- Gains whose best multiplier is within 10 % (log scale) of the range's end: "
            + "; ".join(f"{LABELS[k]} {', '.join(v)}" for k, v in near.items() if v)
            + ". For those the range, the same for all, may have limited the tuning; a wider "
            "range costs more unstable trials (see below)."
        )
    lines.append(
        "- Cost: on the 3-link arm, whose given gains already sit near the sampled loop's "
        "stability limit (docs/ARMS.md), trials with larger K1 or surface gains make the loop "
        "oscillate with torques of 10^3 to 10^4 N m without tripping the divergence guard; "
        "such runs cost the objective's cap but take the error-controlled integrator 10 to "
        "100 times longer, which is why the training runs are short."
    )
    lines.append("")
    return lines


def _finished_runs(out):
    from afsnc_drake.studies.sweep.results import read_results

    return sum(
        len({r["id"] for r in read_results(f)[0]}) for f in Path(out).glob("*/results.jsonl")
    )


def main(argv=None):
    """Runs (or resumes) the study and writes docs/FAIR_COMPARISON.md.

    Args:
        argv: command-line arguments (default: sys.argv[1:]).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="out/fair", help="folder for the runs")
    parser.add_argument("--seeds", type=int, default=10, help="evaluation seeds per scenario")
    parser.add_argument("--workers", type=int, default=None, help="worker processes")
    parser.add_argument("--fresh", action="store_true", help="delete --out first")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.fresh and out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    workers = args.workers or os.cpu_count() or 1
    # The wall times and loads of the calls that did the work (a later call that finds
    # the study finished only re-renders, and keeps them).
    timing_file = out / "timing.json"
    timing = json.loads(timing_file.read_text()) if timing_file.exists() else {}
    timing["workers"] = workers

    cfg = load_tune(TUNE)
    print(f"tune: {cfg.budget} trials per controller -> {out / 'tune'}", flush=True)
    load0, t0 = _load()[0], time.perf_counter()
    info = run_tune(cfg, out / "tune", resume=True, workers=workers)
    if info["rounds_now"]:
        timing.update(tune_s=timing.get("tune_s", 0.0) + time.perf_counter() - t0)
        timing.setdefault("load_start", load0)
        timing["load_end"] = _load()[0]
    suite = load_suite(SUITE)
    print(f"evaluate: {len(suite.scenarios)} scenarios x {args.seeds} seeds", flush=True)
    before = _finished_runs(out / "eval" / "runs")
    load0, t0 = _load()[0], time.perf_counter()
    table = run_evaluate(
        suite,
        out / "eval",
        gains=out / "tune" / "best.yaml",
        num_seeds=args.seeds,
        resume=True,
        workers=workers,
    )
    if _finished_runs(out / "eval" / "runs") > before:
        timing.update(eval_s=timing.get("eval_s", 0.0) + time.perf_counter() - t0)
        timing.setdefault("load_start", load0)
        timing["load_end"] = _load()[0]
    timing["total_s"] = timing.get("tune_s", 0.0) + timing.get("eval_s", 0.0)
    timing_file.write_text(json.dumps(timing, indent=2) + "\n")

    FIGURES.mkdir(parents=True, exist_ok=True)
    DATA.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / "tune" / "tuning.png", FIGURES / "tuning.png")
    for metric in SHOWN:
        shutil.copyfile(out / "eval" / f"{metric}.png", FIGURES / f"{metric}.png")
    for name in ("best.yaml", "best.json", "trials.jsonl"):
        shutil.copyfile(out / "tune" / name, DATA / name)
    shutil.copyfile(out / "eval" / "table.md", DATA / "table.md")
    # One line, no indentation: the per-seed values make the indented file 1 MB.
    compact = json.dumps(json.loads((out / "eval" / "table.json").read_text()))
    write_text(DATA / "table.json", compact + "\n")
    best = json.loads((out / "tune" / "best.json").read_text())
    text = render(cfg, best, out / "tune" / "best.yaml", table, timing)
    write_text(DOC, text)
    print(f"wrote {rel(DOC)}, docs/figures/fair/ and docs/fair/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
