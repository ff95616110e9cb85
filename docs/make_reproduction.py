"""Regenerates docs/REPRODUCTION.md and docs/figures/*.png: every number of the
reproduction report comes from the runs this script makes.

Usage (from the repository root, with the package installed: pip install . or -e .)::

    python docs/make_reproduction.py [--out out/reproduction] [--timeout 120]

It runs ``compare`` on the paper scenario (logs, table.md and figures under
``OUT/paper``; the figures are copied to ``docs/figures``), on each sensitivity scenario of
``scenarios/`` and on the ``paper-printed`` preset (``OUT/<name>``, no figures), and
``afsnc-drake run scenarios/paper_printed_5ms.yaml --controller afsnc`` in a subprocess
with a time limit, then writes ``docs/REPRODUCTION.md``. About two minutes on one core.
"""

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# The installed package (pip install . or pip install -e .): it holds the compiled step.

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.core.kinds import get_kind, paper_kinds
from afsnc_drake.core.metrics import (
    AVERAGE_S,
    LATE_START,
    estimate_settling_time,
    moving_average,
    rms_after,
)
from afsnc_drake.files.outputs import write_text
from afsnc_drake.studies.compare import format_table, run_comparison, write_comparison
from afsnc_drake.views.plots import FIGURES

#: The paper's four kinds, in its order (the registry's other kinds are not in these studies).
PAPER_KINDS = paper_kinds()

#: Sensitivity scenarios (files in scenarios/) and what each changes.
SENSITIVITY = [
    (
        "literal_initial_state",
        "the literal six-entry x(0) read as [q1, q1dot, q2, q2dot]: "
        "q(0) = (0.9, 0.5) rad, v(0) = (0.4, 3.0) rad/s",
    ),
    ("boundary_layer", "boundary-layer switching sat(s / 0.05) in all four controllers"),
    ("uniform_disturbance", "disturbance uniform in [0, 1) N m, redrawn every 5 ms"),
    ("adaptive_xi", "xi adapting: gamma_xi = 200, sigma_xi = 0.5, xi_max = 100"),
    ("heavy_payload", "m2 = 1.5 kg instead of 1 kg (the controllers are not told)"),
    (
        "fast_reference",
        "reference 0.3/0.2 rad at 1.5/1.0 rad/s with offsets, K1 = 25, "
        "Lambda = phi1 = 15, T = 2 ms",
    ),
]
#: Tolerance of the estimate's settling time in the Fig. 6 claim, relative to RMS(f_i).
F_REL_TOL = 0.1
PAPER_ORDER = paper_kinds()  # the paper: RMS decreasing
#: Table labels and the paper's Table, from the kind registry.
LABELS = {k: get_kind(k).label for k in PAPER_KINDS}
PAPER_RMS = {k: get_kind(k).paper_rms for k in PAPER_ORDER}


def _f(x, fmt="{:.4f}"):
    return "-" if x is None or x != x else fmt.format(x)


def _pair(values, fmt="{:.4f}"):
    return " / ".join(_f(v, fmt) for v in values)


def _order(values_by_kind):
    """Kinds sorted by decreasing value, as 'A > B > C'."""
    kinds = sorted(values_by_kind, key=lambda k: -values_by_kind[k])
    return " > ".join(LABELS[k] for k in kinds)


def dominant_frequency(t, x, t0=0.0, t1=10.0):
    """Frequency (Hz) of the largest peak of the spectrum of x - mean over [t0, t1].

    Args:
        t: (N,) uniformly spaced times.
        x: (N,) signal.
        t0: start of the window (s).
        t1: end of the window (s).
    """
    keep = (t >= t0) & (t <= t1)
    xw = x[keep] - x[keep].mean()
    spectrum = np.abs(np.fft.rfft(xw)) ** 2
    freqs = np.fft.rfftfreq(len(xw), t[1] - t[0])
    return float(freqs[1:][np.argmax(spectrum[1:])])


#: Length (s) of the in-process look at the first instants of the printed gains at 5 ms.
PROBE_S = 0.035


def probe_printed_5ms():
    """The first PROBE_S seconds of AFSNC with the printed gains at 5 ms (short enough to
    finish before the blow-up stalls the integrator): peak |q|, |tau| and |v| per joint,
    or None when the divergence monitor stops even this short run."""
    from afsnc_drake.errors import SimulationDiverged
    from afsnc_drake.loop.simulation import simulate

    sc = load_scenario(ROOT / "scenarios" / "paper_printed_5ms.yaml")
    sc.duration = PROBE_S
    try:
        r = simulate(sc, "afsnc")
    except SimulationDiverged:
        return None
    return np.abs(r.q).max(axis=0), np.abs(r.tau).max(axis=0), np.abs(r.v).max(axis=0)


def run_printed_5ms(out_dir, timeout):
    """``afsnc-drake run scenarios/paper_printed_5ms.yaml --controller afsnc`` with a time
    limit; returns (command, exit status or None on timeout, last stderr line, seconds).

    Args:
        out_dir: folder for the run's output.
        timeout: time limit (s).
    """
    cmd = [
        sys.executable,
        "-m",
        "afsnc_drake",
        "run",
        "scenarios/paper_printed_5ms.yaml",
        "--controller",
        "afsnc",
        "--out",
        str(out_dir / "paper_printed_5ms"),
    ]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
        status, err = proc.returncode, (proc.stderr.strip().splitlines() or [""])[-1]
    except subprocess.TimeoutExpired:
        status, err = None, ""
    shown = "afsnc-drake run scenarios/paper_printed_5ms.yaml --controller afsnc"
    return shown, status, err, time.perf_counter() - t0


def claims(paper, boundary):
    """The paper's four claims against the paper-scenario comparison (and the
    boundary-layer run, for the chattering claim).

    Args:
        paper: the Comparison of the paper scenario.
        boundary: the Comparison of ``scenarios/boundary_layer.yaml``.

    Returns:
        (lines of the claims section, lines of the summary table).
    """
    res = paper.results
    n = len(res["afsnc"].metrics["rms"])
    lines = []

    # 1. Ranking.
    ours = [_order({k: res[k].metrics["rms"][i] for k in res}) for i in range(n)]
    paper_rank = " > ".join(LABELS[k] for k in PAPER_ORDER)
    holds = all(o == paper_rank for o in ours)
    nn_freq = dominant_frequency(res["nnsmc"].t, res["nnsmc"].qd[:, 0] - res["nnsmc"].q[:, 0])
    ratio = {k: [res[k].metrics["rms"][i] / PAPER_RMS[k][i] for i in range(n)] for k in PAPER_ORDER}
    afsnc_best = all(min(res, key=lambda k: res[k].metrics["rms"][i]) == "afsnc" for i in range(n))
    lines += [
        "### 1. The ranking of the Table (RMS: SMC > NNSMC > NNSMAC > AFSNC)",
        "",
        f"Ours, joint 1: {ours[0]}; joint 2: {ours[1]}. "
        + (
            "The paper's order holds on both joints."
            if holds
            else "The paper's full order does **not** hold. "
            + (
                "AFSNC is the best on both joints, as the paper says, and NNSMAC second; "
                if afsnc_best
                else ""
            )
            + f"but NNSMC is the *worst* controller here, not the second worst: with the "
            f"paper's gains (K1 = 15, Q = 20, no xi) its weights and the arm oscillate at "
            f"{nn_freq:.2f} Hz (the largest peak of its joint-1 error spectrum over the "
            f"first 10 s) until t_c = {_pair(res['nnsmc'].metrics['t_c'], '{:.1f}')} s "
            f"(Fig. 2, 5 and 6)."
        ),
        "",
        "Ours divided by the paper's, joint 1 / joint 2: "
        + "; ".join(f"{LABELS[k]} {_pair(ratio[k], '{:.2f}')}" for k in PAPER_ORDER)
        + ". The paper's values cannot be reproduced exactly: it does not give K1, K2, the "
        "horizon, the disturbance or an initial state that fits a 2-link arm (THEORY.md "
        "section 8).",
        "",
    ]

    # 2. Convergence by 1.6 s.
    tc = {k: res[k].metrics["t_c"] for k in res}
    a_tc = tc["afsnc"]
    within = all(v is not None and v <= 1.6 for v in a_tc)
    others = {k: v for k, v in tc.items() if k != "afsnc"}
    fastest = all(
        all(o[i] is None or a_tc[i] is not None and a_tc[i] <= o[i] for o in others.values())
        for i in range(n)
    )
    smc_late = res["smc"].t >= LATE_START
    smc_err = (res["smc"].q - res["smc"].qd)[smc_late]
    smc_bias, smc_std = smc_err.mean(axis=0), smc_err.std(axis=0)
    lines += (
        [
            "### 2. AFSNC's tracking error converges by 1.6 s",
            "",
            "Measured as t_c, the first time after which |e_i| <= 0.002 rad for the rest of the "
            "run (THEORY.md section 5):",
            "",
            "| controller | t_c joint 1 (s) | t_c joint 2 (s) |",
            "| --- | --- | --- |",
        ]
        + [f"| {LABELS[k]} | {_f(v[0], '{:.3f}')} | {_f(v[1], '{:.3f}')} |" for k, v in tc.items()]
        + [
            "",
            (
                "AFSNC converges by 1.6 s on both joints"
                if within
                else "AFSNC does not converge by 1.6 s on both joints"
            )
            + (
                " and before every other controller (- means never within the band): the "
                "claim holds."
                if fastest
                else "; it is not the fastest on every joint."
            ),
            "",
            "The paper also says the errors of *all* methods converge to zero (Fig. 5). SMC's "
            f"does not: after {LATE_START:g} s its error q - qd has a mean of "
            f"{_pair(smc_bias, '{:.4f}')} rad and a standard deviation of "
            f"{_pair(smc_std, '{:.4f}')} rad: with K2 = 35 N m switched by sgn(s) only every "
            "5 ms the loop settles into a sampled relay limit cycle (Fig. 3 and 4) with an "
            "offset. The independent numpy implementation (`tests/helpers/independent_spec.py`) "
            "agrees with SMC's RMS in the scenarios `tests/integration/test_independent.py` "
            "checks; we have not analysed the limit cycle further.",
            "",
        ]
    )

    # 3. The estimate converges within 2 s.
    rows = []
    for k in ("nnsmc", "nnsmac", "afsnc"):
        r = res[k]
        f_avg = np.column_stack([moving_average(r.f[:, i], r.t) for i in range(n)])
        rel = np.asarray(r.metrics["f_error_rms"]) / rms_after(r.t, r.f)
        t_raw = estimate_settling_time(r.t, r.f, r.f_hat, F_REL_TOL, window_s=None)
        t_avg = estimate_settling_time(r.t, r.f, r.f_hat, F_REL_TOL)
        err_avg = rms_after(r.t, f_avg - r.f_hat)
        rows.append((k, r.metrics["f_error_rms"], rel, err_avg, t_raw, t_avg))

    def settled(times):
        return all(v is not None and v <= 2.0 for v in times)

    a_ok, m_ok = settled(rows[2][5]), settled(rows[1][5])
    if a_ok:
        f_verdict = "holds (averaged f)"
        f_verdict_text = (
            "So the claim holds for the averaged f: AFSNC's estimate "
            "settles within 10 % by 2 s"
            + (", as NNSMAC's does." if m_ok else ", NNSMAC's does not.")
        )
    else:
        f_verdict = "does not hold" + ("; NNSMAC's does" if m_ok else "")
        f_verdict_text = (
            "So the claim does **not** hold: AFSNC's estimate does not "
            "settle within 10 % of the averaged f by 2 s on both joints"
            + (", while NNSMAC's does." if m_ok else ".")
        )
    lines += (
        [
            "### 3. The estimate f_hat converges to f(x) within 2 s (Fig. 6)",
            "",
            "f(x) is eq. (15) computed from a separate model of the plant "
            "(`afsnc_drake/model/true_dynamics.py`) with each controller's own surface. "
            f"f_error_rms is the RMS of f - f_hat over t >= {LATE_START:g} s; 'relative' divides "
            f"it by the RMS of f; the last columns use the {AVERAGE_S:g} s moving average of f "
            f"drawn in Fig. 6. Settling time: the first time after which |f_i - f_hat_i| stays "
            f"within {F_REL_TOL:.0%} of the RMS of f_i (over t >= {LATE_START:g} s) for the rest "
            "of the run (- if never).",
            "",
            "| controller | f_error_rms (N m) | relative | error vs averaged f (N m) | "
            "settles, raw f (s) | settles, averaged f (s) |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        + [
            f"| {LABELS[k]} | {_pair(e, '{:.3f}')} | {_pair(rel, '{:.1%}')} | "
            f"{_pair(ea, '{:.3f}')} | {_pair(tr, '{:.2f}')} | {_pair(ta, '{:.2f}')} |"
            for k, e, rel, ea, tr, ta in rows
        ]
        + [
            "",
            f"Against the averaged f, the estimates of NNSMAC and AFSNC settle within "
            f"{F_REL_TOL:.0%} at {_pair(rows[1][5], '{:.2f}')} s and "
            f"{_pair(rows[2][5], '{:.2f}')} s (last column; Fig. 6): "
            + (
                "both within the paper's 2 s. "
                if all(v is not None and v <= 2.0 for v in rows[1][5] + rows[2][5])
                else "not all within the paper's 2 s. "
            )
            + "But they do not *converge to* f: after 2 s they stay off by the RMS of the "
            "fourth column (a 12-node network whose centres have identical coordinates "
            "cannot represent f exactly). For AFSNC "
            "the true f of eq. (15) itself chatters: it contains D phi2 r |e|^(r-1) e_dot, "
            "which grows without bound as e -> 0 for r = 3/5 (AFSNC's rms_late is "
            f"{_pair(res['afsnc'].metrics['rms_late'], '{:.1e}')} rad), so against the raw f "
            "AFSNC's f_error_rms is far larger than NNSMAC's. NNSMC's estimate reaches f "
            "only when its oscillation has died out. " + f_verdict_text,
            "",
        ]
    )

    # 4. Least chattering.
    tv = {k: res[k].metrics["tv_per_s"] for k in res}
    hf = {k: res[k].metrics["hf_fraction"] for k in res}
    least_tv = [min(tv, key=lambda k: tv[k][i]) for i in range(n)]
    smc = res["smc"]
    late = smc.t >= LATE_START
    smc_swing = np.ptp(smc.tau[late], axis=0)
    btv = {k: boundary.results[k].metrics["tv_per_s"] for k in boundary.results}
    bline = "; ".join(f"{LABELS[k]} {_pair(v, '{:.0f}')}" for k, v in btv.items())
    lines += (
        [
            "### 4. AFSNC chatters least (Fig. 4)",
            "",
            f"Measured over t >= {LATE_START:g} s: tv_per_s, the total variation of tau per "
            "second, and hf_fraction, the share of the energy of tau - mean above 5 Hz.",
            "",
            "| controller | tv_per_s (N m/s) | hf_fraction |",
            "| --- | --- | --- |",
        ]
        + [f"| {LABELS[k]} | {_pair(tv[k], '{:.1f}')} | {_pair(hf[k], '{:.3f}')} |" for k in res]
        + [
            "",
            f"Least total variation: joint 1 {LABELS[least_tv[0]]}, joint 2 "
            f"{LABELS[least_tv[1]]}. "
            + (
                "The claim holds."
                if all(k == "afsnc" for k in least_tv)
                else "The claim does **not** hold as stated: SMC chatters by far the most (after "
                f"2 s its torque swings over {_pair(smc_swing, '{:.0f}')} N m), as the paper "
                "says, but AFSNC and NNSMAC chatter about the same (their switching term "
                "K2 sgn(s) is +-1 N m and their (K1 + xi) s terms are alike once s is near 0), "
                "and NNSMC, whose error stays larger so that sgn(s) switches less often, has "
                "the smoothest torque after 2 s."
            ),
            "",
            f"With the boundary layer sat(s / 0.05) (`boundary_layer`) tv_per_s becomes: "
            f"{bline} N m/s"
            + (
                "; the three network controllers nearly stop chattering, SMC does not "
                "(with K2 = 35 the layer's slope K2 / 0.05 is far too steep for T = 5 ms)."
                if all(
                    btv[k][i] < 0.5 * tv[k][i]
                    for k in ("nnsmc", "nnsmac", "afsnc")
                    for i in range(n)
                )
                and all(btv["smc"][i] > 0.5 * tv["smc"][i] for i in range(n))
                else "."
            ),
            "",
        ]
    )
    ranking = (
        "holds"
        if holds
        else "AFSNC best holds; full order does not"
        if afsnc_best
        else "does not hold"
    )
    chatter = (
        "holds" if all(k == "afsnc" for k in least_tv) else "does not hold (less than SMC: yes)"
    )
    summary = [
        "| claim of the paper | what we measured | verdict |",
        "| --- | --- | --- |",
        f"| RMS ranking SMC > NNSMC > NNSMAC > AFSNC | {ours[0]} (joint 1), {ours[1]} "
        f"(joint 2) | {ranking} |",
        f"| AFSNC's error converges by 1.6 s | t_c {_pair(a_tc, '{:.2f}')} s (|e| <= 2 mrad) "
        f"| {'holds' if within and fastest else 'does not hold'} |",
        f"| f_hat converges to f within 2 s | within {F_REL_TOL:.0%} of the averaged f from "
        f"t = {_pair(rows[1][5], '{:.2f}')} s (NNSMAC), {_pair(rows[2][5], '{:.2f}')} s "
        f"(AFSNC); then off by {_pair(rows[1][3], '{:.2f}')} and "
        f"{_pair(rows[2][3], '{:.2f}')} N m RMS; the raw f of AFSNC chatters "
        f"(f_error_rms {_pair(rows[2][1], '{:.1f}')} N m) | {f_verdict} |",
        f"| AFSNC chatters least | least tv_per_s: {LABELS[least_tv[0]]} / "
        f"{LABELS[least_tv[1]]}; AFSNC {_pair(tv['afsnc'], '{:.0f}')} vs NNSMAC "
        f"{_pair(tv['nnsmac'], '{:.0f}')} vs SMC {_pair(tv['smc'], '{:.0f}')} N m/s | "
        f"{chatter} |",
    ]
    return lines, summary


def sensitivity_tables(runs):
    """RMS and tv_per_s per scenario and controller, as Markdown lines.

    Args:
        runs: dict scenario name -> Comparison.
    """
    head = "| scenario | " + " | ".join(LABELS[k] for k in PAPER_KINDS) + " |"
    sep = "| --- |" + " --- |" * len(PAPER_KINDS)

    def cell(cmp, kind, key, fmt):
        if kind in cmp.diverged:
            exc = cmp.diverged[kind]
            return f"diverged at {exc.time:.3f} s (joint {exc.joint + 1})"
        return _pair(cmp.results[kind].metrics[key], fmt)

    rms_rows = [
        f"| `{name}` | " + " | ".join(cell(c, k, "rms", "{:.4f}") for k in PAPER_KINDS) + " |"
        for name, c in runs.items()
    ]
    tv_rows = [
        f"| `{name}` | " + " | ".join(cell(c, k, "tv_per_s", "{:.0f}") for k in PAPER_KINDS) + " |"
        for name, c in runs.items()
    ]
    return [
        "RMS of e (rad), joint 1 / joint 2:",
        "",
        head,
        sep,
        *rms_rows,
        "",
        "Chattering, tv_per_s (N m/s), joint 1 / joint 2:",
        "",
        head,
        sep,
        *tv_rows,
        "",
    ]


def render(paper, runs, printed, printed_5ms, probe, wall):
    """The text of REPRODUCTION.md.

    Args:
        paper: Comparison of the paper scenario.
        runs: dict sensitivity scenario name -> Comparison.
        printed: Comparison of the ``paper-printed`` preset (T = 0.5 ms).
        printed_5ms: what :func:`run_printed_5ms` returned.
        probe: what :func:`probe_printed_5ms` returned.
        wall: seconds the script has run.
    """
    cmd5, status5, err5, secs5 = printed_5ms

    if status5 is None:
        outcome5 = (
            f"**not caught**: the run did not finish within {secs5:.0f} s (the "
            "time limit of this script) and was stopped. The state blows up, the "
            "error-controlled integrator takes ever smaller steps and the "
            "simulation never reaches its end: without a divergence monitor "
            "(`SimulationDiverged`, issue 5) this run hangs instead of reporting."
        )
    elif status5 == 3:
        outcome5 = f"caught and reported in {secs5:.1f} s, exit status 3: `{err5}`"
    else:
        outcome5 = f"exit status {status5} after {secs5:.1f} s: `{err5}`"
    pr = printed.results.get("afsnc")
    printed_line = (
        f"AFSNC with the printed gains at T = 0.5 ms: RMS {_pair(pr.metrics['rms'])} rad, "
        f"t_c {_pair(pr.metrics['t_c'], '{:.3f}')} s, peak torque "
        f"{_pair(pr.metrics['peak_tau'], '{:.0f}')} N m, tv_per_s "
        f"{_pair(pr.metrics['tv_per_s'], '{:.0f}')} N m/s (wall time "
        f"{pr.metrics['wall_time_s']:.1f} s)."
        if pr is not None
        else f"AFSNC with the printed gains at T = 0.5 ms diverged: {printed.diverged['afsnc']}."
    )
    # Drop the title line and nest the table's sections under this document's heading.
    table = format_table(paper).split("\n", 2)[2].replace("\n## ", "\n### ")
    claim_lines, summary = claims(paper, runs["boundary_layer"])
    out = [
        "# Reproducing the paper",
        "",
        '"Adaptive fast sliding neural control for robot manipulator": its Table and '
        "Figures 2-6 against this implementation of [THEORY.md](THEORY.md).",
        "",
        "**Generated** by `python docs/make_reproduction.py` (it ran for "
        f"{wall:.0f} s); every number below comes from the runs it makes, so rerun it "
        "rather than editing this file. The main comparison is what "
        "`afsnc-drake compare --out out/compare` writes (`table.md` and the figures).",
        "",
        "## In short",
        "",
        *summary,
        "",
        "## The Table: ours beside the paper's",
        "",
        "Paper scenario (THEORY.md section 5): the appendix arm, qd = 0.1 (cos 0.5t, sin 0.5t), "
        "the sinusoidal disturbance, q(0) = (0.09, -0.09), 20 s, T = 5 ms.",
        "",
        table,
        "## The figures",
        "",
        "Left: the whole run; right: the first 3 s. Made by `afsnc-drake compare` "
        "(`afsnc_drake/views/plots.py`); copies in `docs/figures/`.",
        "",
    ]
    captions = {
        "fig2_position.png": "Fig. 2: joint positions and the reference.",
        "fig3_velocity.png": "Fig. 3: joint velocities and the reference velocities.",
        "fig4_torque.png": "Fig. 4: control torques (SMC drawn light, underneath).",
        "fig5_error.png": "Fig. 5: tracking error q - qd (the paper's sign).",
        "fig6_f_estimate.png": "Fig. 6: true f(x) of eq. (15) (grey, and its "
        f"{AVERAGE_S:g} s moving average in black) and each "
        "network's estimate.",
    }
    for name in FIGURES:
        out += [f"![{captions[name]}](figures/{name})", "", f"*{captions[name]}*", ""]
    out += ["## The paper's claims, one by one", ""] + claim_lines
    out += (
        [
            "## Where the paper contradicts itself (THEORY.md section 8), and what we did",
            "",
            "| # | the paper | what we implement | what we measured |",
            "| --- | --- | --- | --- |",
            "| a | kappa1 = 2.5, kappa2 = 1.5, r = kappa1/kappa2 = 5/3, yet 'kappa2 > kappa1, "
            "odd integers' and finite-time convergence | r = kappa2/kappa1 = 3/5 (the fast "
            "terminal surface the text describes) | the printed r = 5/3 with phi2 = 3000 runs "
            "at T = 0.5 ms, not at 5 ms (next section) |",
            "| b | phi2 = 3000 | phi2 = 3 | as (a) |",
            "| c | e = qd - q with the torque sign -k1 s - k2 sgn(s) | tau = +K1 s + K2 sw(s) "
            "| not rerun here (no option flips the sign); THEORY.md section 8 c measures "
            "every controller diverging with the printed sign |",
            "| d | RBF centres with 'zero mean' | centres spread over [-1.5, 1.5] | - |",
            "| e | an unbounded xi law, yet 'xi is selected as 10' | constant xi = 10; "
            "optional bounded adaptation | `adaptive_xi` below |",
            "| f | x(0) with six entries for a 2-link arm | q(0) = (0.09, -0.09), v(0) = 0 | "
            "`literal_initial_state` below |",
            "| g | k1, k2 never given, 'C = diag{15, 15}' | K1 = 15; K2 = 35 (SMC), 1 (others) "
            "| - |",
            "| h | disturbance '0 < lambda_d < 1', friction and horizon unspecified | a "
            "sinusoid in (0.1, 0.9) N m, F = 0, 20 s | `uniform_disturbance` below |",
            "",
            "## The printed gains: diverging at 5 ms, running at 0.5 ms",
            "",
            "The preset `paper-printed` (r = 5/3, phi2 = 3000, T = 0.5 ms):",
            "",
            printed_line,
            "",
            "| controller | RMS joint 1 | RMS joint 2 |",
            "| --- | --- | --- |",
        ]
        + [
            f"| {LABELS[k]} | " + (" | ".join(_f(v) for v in r.metrics["rms"])) + " |"
            for k, r in printed.results.items()
        ]
        + [
            "",
            f"The same gains at the paper's 5 ms (`{cmd5}`): {outcome5}",
            "",
        ]
        + (
            []
            if probe is None
            else [
                f"Its first {PROBE_S:g} s ({int(round(PROBE_S / 0.005))} control samples, run "
                f"in-process): peak |q| {_pair(probe[0], '{:.3g}')} rad, peak |v| "
                f"{_pair(probe[2], '{:.3g}')} rad/s, peak |tau| {_pair(probe[1], '{:.3g}')} N m: "
                "the loop grows from the first samples on (with phi2 = 3000 the surface's "
                "slope phi1 + phi2 r |e|^(r-1) is about 10^3 rad/s per rad at |e| = 0.1 rad, too "
                "stiff for a 5 ms sampler).",
                "",
            ]
        )
        + [
            "## Sensitivity runs",
            "",
            "Each is `afsnc-drake compare scenarios/<name>.yaml`, 20 s unless the file says "
            "otherwise; the paper row is the baseline.",
            "",
        ]
        + [f"- `{name}`: {what}" for name, what in SENSITIVITY]
        + [""]
    )
    out += sensitivity_tables({"paper": paper, **runs})
    xi_rows = []
    for kind in ("nnsmac", "afsnc"):
        r = runs["adaptive_xi"].results.get(kind)
        if r is not None:
            xi_rows.append(
                f"{LABELS[kind]}: xi from {r.xi[0]:g} to max {r.xi.max():.2f}, final {r.xi[-1]:.2f}"
            )
    out += [
        "With xi adapting (`adaptive_xi`): " + "; ".join(xi_rows) + ".",
        "",
        "## How to regenerate",
        "",
        "```bash",
        "afsnc-drake compare --out out/compare        # the Table and the figures",
        "python docs/make_reproduction.py             # this whole document",
        "```",
        "",
    ]
    return "\n".join(out)


def main(argv=None):
    """Runs everything and writes docs/REPRODUCTION.md and docs/figures/.

    Args:
        argv: command-line arguments (default: sys.argv[1:]).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="out/reproduction", help="folder for the runs")
    parser.add_argument(
        "--timeout",
        type=float,
        default=60.0,
        help="time limit (s) of the printed-gains run at 5 ms",
    )
    args = parser.parse_args(argv)
    out = Path(args.out)
    wall0 = time.perf_counter()

    print("paper scenario", flush=True)
    paper = run_comparison(load_scenario("paper"), progress=print)
    write_comparison(paper, out / "paper")
    figures = ROOT / "docs" / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    for name in FIGURES:
        shutil.copyfile(out / "paper" / name, figures / name)

    runs = {}
    for name, _ in SENSITIVITY:
        print(f"scenarios/{name}.yaml", flush=True)
        runs[name] = run_comparison(
            load_scenario(ROOT / "scenarios" / f"{name}.yaml"), progress=print
        )
        write_comparison(runs[name], out / name, figures=False)

    print("paper-printed (T = 0.5 ms)", flush=True)
    printed = run_comparison(load_scenario("paper-printed"), progress=print)
    write_comparison(printed, out / "paper-printed", figures=False)

    print(f"printed gains at 5 ms (time limit {args.timeout:g} s)", flush=True)
    printed_5ms = run_printed_5ms(out, args.timeout)
    print(f"  exit status {printed_5ms[1]}, {printed_5ms[3]:.1f} s: {printed_5ms[2]}")

    probe = probe_printed_5ms()
    text = render(paper, runs, printed, printed_5ms, probe, time.perf_counter() - wall0)
    write_text(ROOT / "docs" / "REPRODUCTION.md", text)
    print(f"wrote docs/REPRODUCTION.md and docs/figures/ ({time.perf_counter() - wall0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
