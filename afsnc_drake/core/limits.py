"""Divergence limits of the closed loop (THEORY.md section 6): a run stops as soon as the
state or the commanded torque is non-finite or absurd, and the time and the joint are
reported as :class:`~afsnc_drake.errors.SimulationDiverged`.

``run_loop``'s default guard checks at every control sample, inside the controller's
update (the measured state it reads and the torque it computes, with
:func:`first_violation`), and sets the integrator's minimum step to
:data:`MINIMUM_STEP` so that a state blowing up between samples makes the integrator
throw. :class:`~afsnc_drake.systems.monitor.DivergenceMonitor` is the optional per-step
guard (``run_loop(monitor="step")``).

Thresholds (per joint):

=================  ==========  ==============================================
signal             limit       why
=================  ==========  ==============================================
q (rad)            1e3         ~160 turns: no tracking task winds up that far
v (rad/s)          1e3         ~10^4 rpm: far beyond any arm's joint speed
tau (N m)          1e6         the commanded torque; ~10^4 x the paper's peak
=================  ==========  ==============================================

Any NaN or infinity in q, v or tau stops the run too. Without any guard a diverging
run does not fail: the error-controlled integrator shrinks its steps as the state blows
up and the run crawls (the paper-printed gains at T = 5 ms ran for minutes).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

#: |q| limit (rad).
ANGLE_LIMIT = 1e3
#: |v| limit (rad/s).
VELOCITY_LIMIT = 1e3
#: |tau| limit (N m) on the commanded torque.
TORQUE_LIMIT = 1e6
#: The integrator's minimum step (s) in ``run_loop``'s default guard: error control that
#: wants a smaller step makes the integrator throw, which is reported as a divergence
#: (:meth:`DivergenceMonitor.raise_integrator_failure`). Every scenario in scenarios/
#: keeps its error-controlled steps >= 5.9e-6 s (the smallest, in the diverging
#: paper-printed run; 1e-4 s in the others), so this is 590 times below any step a
#: converging run takes; steps that events truncate (colliding periods, such as a 1/32 s
#: visualizer beside the 5 ms controller, Drake issue #15021) are not error control and
#: are not limited by it.
MINIMUM_STEP = 1e-8


def first_violation(
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    tau: npt.ArrayLike,
    angle_limit: float = ANGLE_LIMIT,
    velocity_limit: float = VELOCITY_LIMIT,
    torque_limit: float = TORQUE_LIMIT,
) -> tuple[int, str] | None:
    """The first non-finite or out-of-limit value among q, v and tau.

    Args:
        q: joint positions (n).
        v: joint velocities (n).
        tau: commanded torques (n).
        angle_limit: |q| limit (rad).
        velocity_limit: |v| limit (rad/s).
        torque_limit: |tau| limit (N m).

    Returns:
        None if all are fine, else (joint index, message).
    """
    signals = (
        ("q", np.asarray(q), angle_limit, "rad"),
        ("v", np.asarray(v), velocity_limit, "rad/s"),
        ("tau", np.asarray(tau), torque_limit, "N m"),
    )
    for name, x, _, _ in signals:
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            return int(bad[0]), f"{name} is not finite ({x[bad[0]]})"
    for name, x, limit, unit in signals:
        bad = np.flatnonzero(np.abs(x) > limit)
        if bad.size:
            return int(bad[0]), (
                f"|{name}| = {abs(x[bad[0]]):.6g} {unit} exceeds the "
                f"divergence limit {limit:g} {unit}"
            )
    return None
