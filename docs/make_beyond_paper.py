"""The tables of THEORY.md sections 14 and 15: the paper scenario with each switching
function and the model-based kinds, and the model-based kinds against a model error.

Usage (from the repository root, with the package installed)::

    python docs/make_beyond_paper.py [--out out/beyond_paper]

For each switching function (``sign``, the paper's; ``saturation`` with the default
boundary 0.05; ``implicit`` with each joint's nominal inertia m_i = 1 / (M^-1)_ii of the
URDF at q = 0, the effective inertia of docs/ARMS.md) it runs ``compare`` on the paper
scenario with the four sliding-mode kinds, then ``compare --controllers ctc pd`` once (they
have no switching term), and prints the Markdown table of RMS, rms_late, tv_per_s,
hf_fraction and peak torque per kind and joint. Then the paper scenario with the real arm's
masses (``plant.masses``) 0, 20 and 50 % above the URDF's, which stays the model-based
kinds' nominal model, for ctc, pd and AFSNC. About 30 s on one core.
"""

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.core.kinds import get_kind, paper_kinds
from afsnc_drake.model.gains import effective_inertia, mass_matrix
from afsnc_drake.studies.compare import format_pair, run_comparison, write_comparison

MODES = ("sign", "saturation", "implicit")
#: The real arm's masses above the model's (the URDF's: 1 kg at each link's tip).
MODEL_ERRORS = (0.0, 0.2, 0.5)
MASSES = (1.0, 1.0)


def scenario_with(mode):
    """The paper scenario with every sliding-mode kind on switching ``mode``."""
    sc = load_scenario("paper")
    inertia = effective_inertia(mass_matrix(sc.plant, [0.0, 0.0]))
    for kind in paper_kinds():
        params = getattr(sc.controllers, kind)
        setattr(sc.controllers, kind, dataclasses.replace(params, switching=mode, inertia=inertia))
    return sc


def row(label, mode, m):
    return (
        f"| {label} | {mode} | {format_pair(m['rms'])} | {format_pair(m['rms_late'], '{:.2e}')} "
        f"| {format_pair(m['tv_per_s'], '{:.1f}')} | {format_pair(m['hf_fraction'], '{:.3f}')} "
        f"| {format_pair(m['peak_tau'], '{:.1f}')} |"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="out/beyond_paper", help="output folder")
    args = parser.parse_args(argv)
    out = Path(args.out)
    rows = {}
    for mode in MODES:
        comparison = run_comparison(scenario_with(mode))
        write_comparison(comparison, out / mode, figures=False)
        for kind, result in comparison.results.items():
            rows[kind, mode] = result.metrics
        for kind in comparison.diverged:
            rows[kind, mode] = None
    model_based = run_comparison(load_scenario("paper"), ("ctc", "pd"))
    write_comparison(model_based, out / "model_based", figures=False)
    lines = [
        "| controller | switching | RMS (rad) | rms_late (rad) | tv_per_s (N m/s) | "
        "hf_fraction | peak_tau (N m) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind in paper_kinds():
        for mode in MODES:
            m = rows[kind, mode]
            label = get_kind(kind).label
            lines.append(row(label, mode, m) if m else f"| {label} | {mode} | diverged |||||")
    for kind, result in model_based.results.items():
        lines.append(row(get_kind(kind).label, "(none)", result.metrics))
    print("\n".join(lines))
    print()
    lines = [
        "| controller | real arm's masses | RMS (rad) | rms_late (rad) | tv_per_s (N m/s) | "
        "hf_fraction | peak_tau (N m) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    heavier = {}
    for extra in MODEL_ERRORS:
        sc = load_scenario("paper")
        sc.plant.masses = (1.0 + extra) * np.asarray(MASSES)
        comparison = run_comparison(sc, ("ctc", "pd", "afsnc"))
        write_comparison(comparison, out / f"heavier_{round(100 * extra)}", figures=False)
        heavier[extra] = comparison.results
    for kind in ("ctc", "pd", "afsnc"):
        for extra in MODEL_ERRORS:
            m = heavier[extra][kind].metrics
            lines.append(row(get_kind(kind).label, f"URDF + {100 * extra:.0f} %", m))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
