"""What the fair comparison (THEORY.md section 13) records of each run, and how its
per-joint metrics reduce to one number per run. Used by ``tune`` (the objective) and
``evaluate`` (the statistics), so both read a run the same way.

:func:`run_metrics` is the sweep's ``extra_metrics`` hook
(``afsnc_drake.studies.runs:run_metrics``): it runs in the worker with the run's
SimulationResult and adds, to the metrics every sweep records (``rms``, ``rms_late``,
``peak_tau``, and ``f_error_rms`` with ``true_f``), the convergence time ``t_c``, the
chattering measures ``tv_per_s`` and ``hf_fraction``, the RMS torque ``tau_rms`` and, for
the network controllers when f was computed, ``f_settle``
(:func:`~afsnc_drake.core.metrics.estimate_settling_time` against the averaged f).
"""

import math
import typing
from collections.abc import Sequence

import numpy as np

from afsnc_drake.core.metrics import estimate_settling_time, rms

if typing.TYPE_CHECKING:
    from afsnc_drake.loop.simulation import SimulationResult

#: The ``extra_metrics`` hook of the sweeps that tune and evaluate run.
HOOK: str = "afsnc_drake.studies.runs:run_metrics"

#: How each metric's per-joint values reduce to one number per run: ``rms`` is the RMS
#: over the joints (so the RMS over all joints and samples), ``max`` the worst joint,
#: ``mean`` the mean over joints. A None entry (never converged) reduces to infinity.
REDUCTIONS: dict[str, str] = {
    "rms": "rms",
    "rms_late": "rms",
    "t_c": "max",
    "tv_per_s": "mean",
    "hf_fraction": "mean",
    "peak_tau": "max",
    "tau_rms": "rms",
    "f_error_rms": "rms",
    "f_settle": "max",
}

#: Unit and one-line meaning of each reduced metric (tables and figures).
DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "rms": ("rad", "RMS tracking error over all joints and samples"),
    "rms_late": ("rad", "RMS tracking error over t >= 2 s"),
    "t_c": ("s", "convergence time: |e_i| <= 2 mrad from then on, on every joint"),
    "tv_per_s": (
        "N m/s",
        "chattering: total variation of tau per second over t >= 2 s, mean over joints",
    ),
    "hf_fraction": ("", "share of the torque's energy above 5 Hz over t >= 2 s, mean over joints"),
    "peak_tau": ("N m", "peak |tau| over the joints"),
    "tau_rms": ("N m", "RMS torque over all joints and samples"),
    "f_error_rms": ("N m", "RMS of f - f_hat over t >= 2 s (network controllers)"),
    "f_settle": ("s", "when f_hat settles within 10 % of the averaged f, on every joint"),
}


def run_metrics(result: "SimulationResult") -> dict[str, typing.Any]:
    """The sweep hook: the extra per-joint metrics of one finished run.

    Args:
        result: the run's :class:`~afsnc_drake.loop.simulation.SimulationResult`.

    Returns:
        A dict of per-joint lists (see the module docstring).
    """
    m = result.metrics
    out = {k: m[k] for k in ("t_c", "tv_per_s", "hf_fraction")}
    out["tau_rms"] = rms(result.tau).tolist()
    network = m.get("f_error_rms") and m["f_error_rms"][0] is not None
    if result.f is not None and network:
        out["f_settle"] = estimate_settling_time(result.t, result.f, result.f_hat)
    return out


def reduce_metric(name: str, values: Sequence[float | None] | None) -> float:
    """One number for a run from a metric's per-joint values (:data:`REDUCTIONS`).

    Args:
        name: the metric.
        values: its per-joint list (None entries: never, i.e. infinity), or None.

    Returns:
        A float (``inf`` for never; NaN when the metric is absent).
    """
    if values is None:
        return math.nan
    how = REDUCTIONS[name]
    missing = math.inf if how == "max" else math.nan
    x = np.array([missing if v is None else float(v) for v in values], dtype=float)
    if how == "rms":
        return float(np.sqrt(np.mean(x * x)))
    if how == "max":
        return float(np.max(x))
    return float(np.mean(x))
