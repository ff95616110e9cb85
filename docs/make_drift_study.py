"""The long-horizon weight-drift study of docs/ROBUSTNESS.md (section 3.2): the arm held at
a set point (no persistent excitation) under sensor noise and a random disturbance for an
hour of simulated time, each network controller with the paper's law and with each
modification of THEORY.md section 10 that acts without saturation (leakage, projection,
dead zone); then the paper's tracking task started from the weights the hold left.

Regenerate the figure and the doc's ``drift`` section with::

    python docs/make_drift_study.py --doc docs/ROBUSTNESS.md --jobs 2

(``--duration`` shortens the hold, e.g. 600 s for a quick look). It writes
docs/figures/weight_drift.png and replaces the text between ``<!-- begin:drift -->`` and
``<!-- end:drift -->``.
"""

import argparse
import concurrent.futures
import os
import pickle
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs"))
sys.path.insert(0, str(ROOT / "tests"))

from make_robustness import NETWORK_KINDS, replace_section, robust_settings, variant_settings

#: The set point (rad) the arm is held at; q(0) is the same, so there is no transient.
SET_POINT = (0.2, -0.2)
#: Sensor noise std on [q1, q2, v1, v2] (rad, rad/s): the fault study's.
NOISE_STD = (1e-3, 1e-3, 1e-2, 1e-2)
#: The random disturbance: uniform in [0, 1) N m per joint, redrawn every 5 ms.
DISTURBANCE = {"low": (0.0, 0.0), "high": (1.0, 1.0), "period": 0.005, "seed": 1}
#: Variants of make_robustness.variant_settings. The hold has no torque limit (learning
#: gravity from W = 0 would saturate a 40 / 15 N m actuator in the first second, and
#: NNSMC's weights would wind up as in the fault study, which is not drift), so their
#: anti-windup is left off: "robust" is the preset's leakage and projection.
VARIANTS = (
    "plain",
    "anti-windup + sigma",
    "anti-windup + e",
    "anti-windup + projection",
    "anti-windup + dead zone",
    "robust",
)
#: Short names for the figure and the table.
LABELS = {
    "plain": "plain (paper)",
    "anti-windup + sigma": "sigma-modification",
    "anti-windup + e": "e-modification",
    "anti-windup + projection": "projection",
    "anti-windup + dead zone": "dead zone",
    "robust": "robust preset (sigma + projection)",
}
#: Line styles of the figure (lines that coincide stay visible).
STYLES = {
    "plain": dict(color="C0", lw=2.2),
    "anti-windup + sigma": dict(color="C1", lw=1.4),
    "anti-windup + e": dict(color="C2", lw=1.2),
    "anti-windup + projection": dict(color="C3", lw=1.2, ls="--"),
    "anti-windup + dead zone": dict(color="C4", lw=1.2),
    "robust": dict(color="C5", lw=1.2, ls=":"),
}
#: Times (min) at which the table reports the weight norms.
REPORT_MINUTES = (1, 10, 30, 60)
#: Length (s) of the final window of the accuracy column.
FINAL_WINDOW = 600.0


def drift_scenario(duration):
    """The paper arm held at :data:`SET_POINT` (reference amplitude 0, offset the set
    point) for ``duration`` s with :data:`NOISE_STD` and the uniform disturbance; no
    torque limit.

    Args:
        duration: simulated time (s).
    """
    from afsnc_drake.config.scenario import Uniform, load_scenario

    sc = load_scenario("paper")
    sc.name = "set-point drift"
    sc.duration = float(duration)
    sc.reference.amplitude = np.zeros(2)
    sc.reference.offset = np.array(SET_POINT)
    sc.initial_state.q = np.array(SET_POINT)
    sc.faults.sensor_noise_std = np.array(NOISE_STD)
    sc.disturbance = Uniform(
        low=np.array(DISTURBANCE["low"]),
        high=np.array(DISTURBANCE["high"]),
        period=DISTURBANCE["period"],
        seed=DISTURBANCE["seed"],
    )
    return sc


def _apply(scenario, kind, variant):
    """``scenario`` with ``variant``'s fields set on ``kind`` (anti-windup left off: no
    limit)."""
    params = getattr(scenario.controllers, kind)
    settings = variant_settings(variant, kind)
    settings.pop("anti_windup", None)
    for field, value in settings.items():
        setattr(params, field, np.asarray(value, dtype=float) if isinstance(value, list) else value)
    return scenario


#: The short hold (s) whose weights the warm start compares with the full hold's.
SHORT_HOLD = 60.0


def paper_task_from(result, kind, variant):
    """The paper scenario (20 s) with ``kind`` and ``variant``, its weights starting from
    ``result``'s final weights: the RMS error and peak torque of that run.

    Args:
        result: a SimulationResult of a hold.
        kind: the controller kind.
        variant: the variant name.
    """
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.loop.simulation import simulate

    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "weights.npz")
        np.savez(path, **result.weights_file())
        task = _apply(load_scenario("paper"), kind, variant)
        getattr(task.controllers, kind).initial_weights = path
        m = simulate(task, kind).metrics
    return np.array(m["rms"]), np.array(m["peak_tau"])


def run_hold(job):
    """One controller and variant: the hold, then the paper task warm-started from the
    weights of a :data:`SHORT_HOLD` and of the full hold.

    Args:
        job: (kind, variant, duration).

    Returns:
        A dict: ``t`` (s, one per second), ``w_norm`` ((len(t), 2)), ``rms_final``
        (over the last :data:`FINAL_WINDOW` s, rad), ``peak_tau``, ``f_hat_mean`` (over
        the last minute), ``wall`` (s), and ``task_rms_short``, ``task_rms`` (rad) of the
        paper task from the short and the full hold's weights.
    """
    from afsnc_drake.core.metrics import rms_after
    from afsnc_drake.loop.assembly import build_closed_loop
    from afsnc_drake.loop.simulation import run_loop

    kind, variant, duration = job
    sc = _apply(drift_scenario(duration), kind, variant)
    wall0 = time.perf_counter()
    r = run_loop(build_closed_loop(sc, kind), true_f=False)
    wall = time.perf_counter() - wall0
    every = int(round(1.0 / sc.control_period))
    short = _apply(drift_scenario(min(SHORT_HOLD, duration)), kind, variant)
    r_short = run_loop(build_closed_loop(short, kind), true_f=False)
    return {
        "t": r.t[::every].copy(),
        "w_norm": r.w_norm[::every].copy(),
        "rms_final": rms_after(r.t, r.qd - r.q, duration - min(FINAL_WINDOW, duration / 2)),
        "peak_tau": np.abs(r.tau).max(axis=0),
        "f_hat_mean": r.f_hat[-60 * every :].mean(axis=0),
        "wall": wall,
        "task_rms_short": paper_task_from(r_short, kind, variant)[0],
        "task_rms": paper_task_from(r, kind, variant)[0],
    }


def run_study(duration, jobs=1):
    """Every network controller with every variant.

    Args:
        duration: the hold (s).
        jobs: worker processes.

    Returns:
        A dict (kind, variant) -> the dict of :func:`run_hold`.
    """
    todo = [(k, v, duration) for k in NETWORK_KINDS for v in VARIANTS]
    if jobs <= 1:
        results = list(map(run_hold, todo))
    else:
        with concurrent.futures.ProcessPoolExecutor(jobs) as pool:
            results = list(pool.map(run_hold, todo))
    return {(k, v): r for (k, v, _), r in zip(todo, results)}


def _at(result, minutes):
    i = np.searchsorted(result["t"], 60.0 * minutes - 1e-9)
    return result["w_norm"][min(i, len(result["t"]) - 1)]


def drift_table(runs, duration):
    """The markdown table of the study (weight norms over time, accuracy, the warm start).

    Args:
        runs: results of :func:`run_study`.
        duration: the hold (s).
    """
    minutes = [m for m in REPORT_MINUTES if 60 * m <= duration + 1e-9]
    window = min(FINAL_WINDOW, duration / 2)
    head = " | ".join(f"w_norm j1 / j2 at {m} min" for m in minutes)
    rows = [
        f"| controller | variant | {head} | growth over the last half (per 10 min) j1 / j2 | "
        f"rms last {window / 60:g} min j1 / j2 (mrad) | peak abs tau j1 / j2 (N m) | "
        f"paper task from the weights of a {SHORT_HOLD / 60:g} min hold: rms j1 / j2 (mrad) | "
        "paper task from the weights of the full hold: rms j1 / j2 (mrad) |",
        "| --- | --- | " + " | ".join("---" for _ in minutes) + " | --- | --- | --- | --- | --- |",
    ]
    for (kind, variant), r in runs.items():
        cells = [" / ".join(f"{w:.2f}" for w in _at(r, m)) for m in minutes]
        half = r["t"] >= r["t"][-1] / 2
        slope = [np.polyfit(r["t"][half], r["w_norm"][half, j], 1)[0] * 600 for j in range(2)]
        rows.append(
            f"| {kind} | {LABELS[variant]} | "
            + " | ".join(cells)
            + f" | {slope[0]:+.2f} / {slope[1]:+.2f}"
            + f" | {' / '.join(f'{1e3 * x:.2f}' for x in r['rms_final'])}"
            + f" | {' / '.join(f'{x:.1f}' for x in r['peak_tau'])}"
            + f" | {' / '.join(f'{1e3 * x:.2f}' for x in r['task_rms_short'])}"
            + f" | {' / '.join(f'{1e3 * x:.2f}' for x in r['task_rms'])} |"
        )
    return "\n".join(rows)


def plot(runs, path):
    """docs/figures/weight_drift.png: w_norm per joint over time, one panel per controller
    and joint, one line per variant; the projection bound dashed.

    Args:
        runs: results of :func:`run_study`.
        path: the PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w_max = robust_settings()["afsnc"]["w_max"]
    fig, axes = plt.subplots(len(NETWORK_KINDS), 2, figsize=(11, 9), sharex=True)
    for row, kind in enumerate(NETWORK_KINDS):
        for j in range(2):
            ax = axes[row, j]
            for variant in VARIANTS:
                r = runs[(kind, variant)]
                ax.plot(r["t"] / 60, r["w_norm"][:, j], label=LABELS[variant], **STYLES[variant])
            ax.axhline(w_max[j], color="k", ls="--", lw=0.8, label="w_max (projection)")
            ax.set_title(f"{kind.upper()}, joint {j + 1}")
            ax.set_ylabel("||W_:,i||")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (min)")
    axes[0, 0].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        "Weight norm held at a set point with sensor noise and a random disturbance",
        fontsize=11,
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    """``python docs/make_drift_study.py [--duration S] [--jobs N] [--doc PATH]``.

    Args:
        argv: command-line arguments (None: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(
        prog="python docs/make_drift_study.py", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--duration", type=float, default=3600.0, help="the hold (s)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--doc", help="update the doc's drift section")
    parser.add_argument(
        "--cache",
        help="a pickle of the runs: read if it exists (no simulation), else written after them",
    )
    parser.add_argument(
        "--figure", default=str(ROOT / "docs" / "figures" / "weight_drift.png"), help="PNG"
    )
    args = parser.parse_args(argv)
    wall0 = time.perf_counter()
    if args.cache and os.path.exists(args.cache):
        with open(args.cache, "rb") as f:
            runs, args.duration, wall, args.jobs = pickle.load(f)
    else:
        runs = run_study(args.duration, args.jobs)
        wall = time.perf_counter() - wall0
        if args.cache:
            with open(args.cache, "wb") as f:
                pickle.dump((runs, args.duration, wall, args.jobs), f)
    table = drift_table(runs, args.duration)
    plot(runs, Path(args.figure))
    note = (
        f"\n\n{len(runs)} holds of {args.duration / 60:g} min, {wall / 60:.1f} min of wall "
        f"time on {args.jobs} worker(s)."
    )
    if args.doc is None:
        print(table + note)
        return 0
    from afsnc_drake.files.outputs import write_text

    path = Path(args.doc)
    write_text(path, replace_section(path.read_text(), "drift", table + note))
    print(f"updated {path} and {args.figure} ({wall / 60:.1f} min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
