"""What a finished or failed run is checked for afterwards: a Drake error during the run
mapped to the scenario field that causes it (:func:`map_run_error`), and the URDF's limits
that the run went beyond, which Drake's plant does not report (:func:`limit_warnings`)."""

from __future__ import annotations

import typing

import numpy as np

from afsnc_drake.config import checks
from afsnc_drake.errors import ConfigError

#: Drake's messages during a run and the field that causes them (a check up front should
#: have caught each; this maps what slips through to the field rather than a traceback).
_DRAKE_RUN_ERRORS = (
    ("articulated body", "plant.model"),
    ("mass matrix", "plant.model"),
    ("positive definite", "plant.model"),
    ("coupler", "plant.model"),
    ("constraint", "plant.model"),
    ("joint limit", "plant.model"),
    ("RandomSource", "disturbance"),
)


def map_run_error(exc: BaseException, loop: typing.Any = None) -> ConfigError | None:
    """The :class:`~afsnc_drake.errors.ConfigError` for a Drake error raised during a
    run that a scenario field causes, or None if it is not one of those.

    Args:
        exc: the exception (a RuntimeError from ``Simulator.AdvanceTo``).
        loop: the ClosedLoop that ran (for the model's name), or None.
    """
    text = str(exc)
    first = next((line.strip() for line in text.splitlines() if line.strip()), "")[:200]
    for needle, field in _DRAKE_RUN_ERRORS:
        if needle.lower() in text.lower():
            model = ""
            if loop is not None and getattr(loop, "resolved", None) is not None:
                model = f"{loop.resolved.model.name}: "
            return ConfigError(field, f"{model}Drake stopped the run: {first}")
    return None


def limit_warnings(
    facts: typing.Any, result: typing.Any, kind: str | None = None
) -> list[checks.InputWarning]:
    """What a finished run did beyond the URDF's limits, which Drake's plant does not
    report: the commanded torque above an effort limit (Drake clamps the actuation there
    silently, so the torque in the logs is not the one applied), and positions or
    velocities beyond the joint limits (a continuous plant does not enforce them).

    Args:
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`.
        result: the run's SimulationResult (tau, q, v are read).
        kind: the controller kind, named in the messages.

    Returns:
        A list of :class:`~afsnc_drake.config.checks.InputWarning` (empty when within limits).
    """
    out: list[checks.InputWarning] = []
    who = f"{kind}: " if kind else ""
    pairs = (
        ("commanded torque", np.abs(result.tau), facts.effort_limit, "Drake clamped it"),
        ("position", result.q, None, "the plant does not enforce joint limits"),
        ("velocity", np.abs(result.v), facts.velocity_limit, "not enforced"),
    )
    for what, values, limit, consequence in pairs:
        if what == "position":
            outside = (values < facts.position_lower) | (values > facts.position_upper)
        else:
            outside = values > limit
        joints: np.ndarray | list[int] = np.flatnonzero(outside.any(axis=0)) if outside.size else []
        if len(joints) == 0:
            continue
        share = 100.0 * outside.any(axis=1).mean()
        names = ", ".join(facts.joint_names[j] for j in joints)
        out.append(
            checks.InputWarning(
                "plant.model",
                f"{who}the {what} of {names} went beyond the limits in {facts.name} "
                f"in {share:.1f}% of the samples ({consequence})",
            )
        )
    return out
