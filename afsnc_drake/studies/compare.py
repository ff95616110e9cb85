"""``afsnc-drake compare``: the four controllers on one scenario, the paper's Table beside
ours, and its Figures 2-6 (THEORY.md section 9).

Writes into the output folder::

    <kind>/log.npz, <kind>/metrics.json    for kind in smc, nnsmc, nnsmac, afsnc
    table.md                               our metrics beside the paper's Table
    fig2_position.png ... fig6_f_estimate.png
"""

import dataclasses
import time
import typing
from pathlib import Path

from afsnc_drake.config.params import CONTROLLER_KINDS, check_kind
from afsnc_drake.core.kinds import get_kind, paper_kinds
from afsnc_drake.errors import ConfigError, SimulationDiverged
from afsnc_drake.files.outputs import staged_folder, write_json, write_text
from afsnc_drake.views.plots import FIGURES


@dataclasses.dataclass
class Comparison:
    """What one ``compare`` run produced.

    Attributes:
        scenario: the Scenario.
        results: kind -> SimulationResult, for the controllers that finished.
        diverged: kind -> SimulationDiverged, for those that diverged.
        out_dir: the output folder (None if nothing was written).
        order: the kinds in the order they were asked for (the table's rows; empty: the
            registry's order).
    """

    scenario: object
    results: dict
    diverged: dict
    out_dir: Path = None
    order: tuple = ()


def compared_kinds(kinds=None):
    """The kinds a comparison runs, checked: ``kinds`` (registered, each once, in the given
    order), or the paper's four (:func:`~afsnc_drake.core.kinds.paper_kinds`) for None.

    Raises:
        ConfigError: naming ``--controllers``, an unknown or repeated kind, or none.
    """
    if kinds is None:
        return paper_kinds()
    kinds = tuple(kinds)
    if not kinds:
        raise ConfigError("--controllers", "must name at least one controller kind")
    for kind in kinds:
        check_kind(kind, "--controllers")
    repeated = [k for i, k in enumerate(kinds) if k in kinds[:i]]
    if repeated:
        raise ConfigError("--controllers", f"names {repeated[0]} twice: give each kind once")
    return kinds


def run_comparison(scenario, kinds=None, progress=None, started=None):
    """Simulates each controller kind on ``scenario``.

    The first controller's loop is built (and so the whole scenario, all four
    controllers' fields included, checked against the model) before anything runs; each
    run parses the model once, into its own diagram. A controller that diverges
    (:class:`~afsnc_drake.errors.SimulationDiverged`) is recorded in ``diverged`` and the
    others still run.

    Args:
        scenario: a Scenario.
        kinds: the controller kinds, in order (None: the paper's four).
        progress: optional callable receiving one line of text per controller.
        started: optional callable receiving the
            :class:`~afsnc_drake.config.resolved.ResolvedScenario` once it is checked, before
            the first run.

    Returns:
        A :class:`Comparison`.
    """
    from afsnc_drake.loop.assembly import build_closed_loop
    from afsnc_drake.loop.simulation import run_checked

    kinds = list(compared_kinds(kinds))
    results, diverged = {}, {}
    loop = build_closed_loop(scenario, kinds[0]) if kinds else None
    if started is not None and loop is not None:
        started(loop.resolved)
    for kind in kinds:
        wall0 = time.perf_counter()
        if loop is None:
            loop = build_closed_loop(scenario, kind)
        try:
            results[kind] = run_checked(loop)
        except SimulationDiverged as exc:
            diverged[kind] = exc
            if progress:
                progress(f"  {kind:7s} DIVERGED: {exc} ({time.perf_counter() - wall0:.1f} s)")
            continue
        finally:
            loop = None
        if progress:
            m = results[kind].metrics
            progress(
                f"  {kind:7s} rms {format_pair(m['rms'])} rad   "
                f"({time.perf_counter() - wall0:.1f} s, {m['control_step']} step)"
            )
    return Comparison(scenario, results, diverged, order=tuple(kinds))


def _num(x, fmt="{:.4f}"):
    return "-" if x is None or x != x else fmt.format(x)


def format_pair(values: typing.Iterable, fmt: str = "{:.4f}") -> str:
    """Per-joint values as ``a / b / ...`` in ``fmt`` (``-`` for a missing or NaN one)."""
    return " / ".join(_num(v, fmt) for v in values)


def format_table(comparison):
    """The Markdown of ``table.md``: our RMS beside the paper's Table, then the other
    metrics of THEORY.md section 5.

    Args:
        comparison: a :class:`Comparison`.
    """
    sc = comparison.scenario
    lines = [
        f"# Comparison on scenario '{sc.name}'",
        "",
        f"{sc.duration:g} s, control period T = {sc.control_period * 1e3:g} ms. "
        "Error e = qd - q sampled at the control instants; per joint, joint 1 / joint 2.",
        "",
        "## RMS of the tracking error (rad): ours beside the paper's Table",
        "",
        "| controller | ours joint 1 | paper joint 1 | ours joint 2 | paper joint 2 |",
        "| --- | --- | --- | --- | --- |",
    ]
    kinds = [
        k
        for k in comparison.order or CONTROLLER_KINDS
        if k in comparison.results or k in comparison.diverged
    ]
    for kind in kinds:
        paper = get_kind(kind).paper_rms or (None, None)
        if kind in comparison.results:
            ours = comparison.results[kind].metrics["rms"]
            cells = [
                _num(ours[0]),
                _num(paper[0]),
                _num(ours[1]) if len(ours) > 1 else "-",
                _num(paper[1]),
            ]
        else:
            cells = ["diverged", _num(paper[0]), "diverged", _num(paper[1])]
        lines.append(f"| {get_kind(kind).label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Other metrics (THEORY.md section 5)",
        "",
        "rms_late: RMS over t >= 2 s; t_c: first time after which |e_i| <= 0.002 rad for "
        "the rest of the run (- if never); tv_per_s: total variation of tau per second "
        "over t >= 2 s (chattering); hf_fraction: share of the energy of tau - mean above "
        "5 Hz over t >= 2 s; f_error_rms: RMS of f - f_hat over t >= 2 s (network "
        "controllers).",
        "",
        "| controller | rms_late (rad) | t_c (s) | tv_per_s (N m/s) | hf_fraction | "
        "peak_tau (N m) | f_error_rms (N m) | wall time (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind in kinds:
        if kind not in comparison.results:
            exc = comparison.diverged[kind]
            lines.append(
                f"| {get_kind(kind).label} | diverged at t = {exc.time:.4f} s, "
                f"joint {exc.joint + 1} | | | | | | |"
            )
            continue
        m = comparison.results[kind].metrics
        lines.append(
            f"| {get_kind(kind).label} | {format_pair(m['rms_late'], '{:.2e}')} | "
            f"{format_pair(m['t_c'], '{:.3f}')} | {format_pair(m['tv_per_s'], '{:.1f}')} | "
            f"{format_pair(m['hf_fraction'], '{:.3f}')} | {format_pair(m['peak_tau'], '{:.1f}')} | "
            f"{format_pair(m['f_error_rms'], '{:.3f}')} | {m['wall_time_s']:.2f} |"
        )
    lines.append("")
    return "\n".join(lines)


def comparison_files(kinds=None):
    """The paths (relative to the output folder) that ``compare`` writes for ``kinds``
    (None: the paper's four)."""
    kinds = compared_kinds(kinds)
    return (
        *(f"{kind}/{name}" for kind in kinds for name in ("log.npz", "metrics.json")),
        "table.md",
        *FIGURES,
    )


def write_comparison(comparison, out_dir, figures=True):
    """Writes the per-controller logs and metrics, ``table.md`` and the figures, all or
    nothing: the new results replace those of an earlier comparison in ``out_dir``
    together (:func:`~afsnc_drake.files.outputs.staged_folder`), its figures included when
    none are drawn this time; other files there are kept.

    Args:
        comparison: a :class:`Comparison`.
        out_dir: the output folder.
        figures: whether to draw Figures 2-6.

    Returns:
        The list of paths written.
    """
    out_dir = Path(out_dir)
    managed = (*CONTROLLER_KINDS, "table.md", *FIGURES)
    with staged_folder(out_dir, managed) as stage:
        written = []
        for kind, result in comparison.results.items():
            result.save(stage / kind)
            written += [stage / kind / "log.npz", stage / kind / "metrics.json"]
        for kind, exc in comparison.diverged.items():
            write_json(
                stage / kind / "metrics.json",
                {
                    "controller": kind,
                    "scenario": comparison.scenario.name,
                    "diverged": {"time": exc.time, "joint": exc.joint, "message": exc.message},
                },
            )
            written.append(stage / kind / "metrics.json")
        write_text(stage / "table.md", format_table(comparison))
        written.append(stage / "table.md")
        if figures and comparison.results:
            from afsnc_drake.views.plots import make_figures

            logs = {k: r.arrays() for k, r in comparison.results.items()}
            written += make_figures(logs, stage)
        written = [out_dir / Path(p).relative_to(stage) for p in written]
    comparison.out_dir = out_dir
    return written
