"""The soft start of ``drive`` (docs/HARDWARE.md, "Soft start"): the reference handed to
the controller starts where the arm is when the gate opens (its measured q and v) and
blends into the scenario's trajectory over a settle time, so that the first commands
answer an error of zero instead of the distance from the arm to a trajectory that has
been running.

The blend (:func:`blend_offset`) is the quintic Hermite polynomial that is ``e0``, ``ė0``
and 0 (position, velocity, acceleration offset) at the start and 0, 0, 0 after the settle
time ``S``: with ``σ = τ / S``::

    δ(τ) = e0 h0(σ) + ė0 S h1(σ)
    h0 = 1 - 10σ³ + 15σ⁴ - 6σ⁵,   h1 = σ - 6σ³ + 8σ⁴ - 3σ⁵

and the reference is ``qd + δ``, ``vd + δ'``, ``ad + δ''`` (``e0 = q - qd``, ``ė0 = v - vd``
at the gate's opening).
"""

import math
import typing

import numpy as np
import numpy.typing as npt
from pydrake.systems.framework import (
    Context,
    EventStatus,
    LeafSystem,
)

from afsnc_drake.config import checks


def blend_offset(
    e0: npt.ArrayLike, ed0: npt.ArrayLike, tau: float, settle: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The offset (δ, δ', δ'') ``tau`` seconds after the start (module docstring).

    Args:
        e0: the position offset at the start (n).
        ed0: the velocity offset at the start (n).
        tau: time since the start (s, >= 0).
        settle: the settle time S (s); 0 gives no offset.

    Returns:
        Three (n,) arrays; zeros from ``tau >= settle`` on.
    """
    e0 = np.asarray(e0, dtype=float)
    ed0 = np.asarray(ed0, dtype=float)
    if settle <= 0 or tau >= settle:
        z = np.zeros_like(e0)
        return z, z.copy(), z.copy()
    S = float(settle)
    s = max(float(tau), 0.0) / S
    h0 = 1 - 10 * s**3 + 15 * s**4 - 6 * s**5
    h0d = (-30 * s**2 + 60 * s**3 - 30 * s**4) / S
    h0dd = (-60 * s + 180 * s**2 - 120 * s**3) / S**2
    h1 = S * (s - 6 * s**3 + 8 * s**4 - 3 * s**5)
    h1d = 1 - 18 * s**2 + 32 * s**3 - 15 * s**4
    h1dd = (-36 * s + 96 * s**2 - 60 * s**3) / S
    return e0 * h0 + ed0 * h1, e0 * h0d + ed0 * h1d, e0 * h0dd + ed0 * h1dd


class SoftStart(LeafSystem):
    """The reference, started from the measured state when the gate opens
    (:func:`blend_offset`).

    Until the gate opens (``enabled`` >= 0.5; an unconnected ``enabled`` counts as open)
    the output is the measured state (zero acceleration): the controller, disabled then,
    sees no error. At the first sample with the gate open the offsets ``e0``, ``ė0`` are
    taken from the inputs (direct feedthrough, so that sample already sees an error of
    zero) and latched in the Context at its update.

    Ports:
        inputs: ``desired_state`` [qd, vd] (2n) and ``desired_acceleration`` (n), the
            scenario's reference; ``estimated_state`` [q, v] (2n), the measured state;
            ``enabled`` (1, optional), the gate.
        outputs: ``desired_state`` (2n), ``desired_acceleration`` (n).

    Args:
        num_joints: n.
        control_period: T (s).
        settle_time: S (s, >= 0).
    """

    def __init__(self, num_joints: int, control_period: float, settle_time: float) -> None:
        LeafSystem.__init__(self)
        n = self._n = int(num_joints)
        self._T = checks.period(control_period, "control_period")
        self._S = checks.number(settle_time, "interface.settle_time", low=0.0)
        # [started, start time, e0 (n), ed0 (n)]
        initial: typing.Any = np.concatenate([[0.0, math.nan], np.zeros(2 * n)])
        self._group: typing.Any = self.DeclareDiscreteState(initial)
        self._ref_in = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._acc_in = self.DeclareVectorInputPort("desired_acceleration", n)
        self._state_in = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._enabled_in = self.DeclareVectorInputPort("enabled", 1)
        self.DeclareVectorOutputPort("desired_state", 2 * n, self._calc_state)
        self.DeclareVectorOutputPort("desired_acceleration", n, self._calc_acc)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, self._update)
        self.set_name("soft_start")

    def _current(self, context: Context) -> np.ndarray:
        x: typing.Any = context.get_discrete_state(self._group).value().copy()
        if x[0]:
            return x
        enabled: typing.Any = (
            self._enabled_in.Eval(context) if self._enabled_in.HasValue(context) else [1.0]
        )
        if enabled[0] >= 0.5:
            n = self._n
            ref: typing.Any = self._ref_in.Eval(context)
            meas: typing.Any = self._state_in.Eval(context)
            x[0], x[1] = 1.0, context.get_time()
            x[2 : 2 + n] = np.asarray(meas[:n]) - np.asarray(ref[:n])
            x[2 + n :] = np.asarray(meas[n:]) - np.asarray(ref[n:])
        return x

    def _offset(self, context: Context) -> typing.Optional[tuple[np.ndarray, ...]]:
        x = self._current(context)
        if not x[0]:
            return None
        n = self._n
        return blend_offset(x[2 : 2 + n], x[2 + n :], context.get_time() - x[1], self._S)

    # (Any: pydrake's stubs spell the arrays as ndarray[float64[m, 1]])
    def _calc_state(self, context: Context, output: typing.Any) -> None:
        off = self._offset(context)
        if off is None:
            meas: typing.Any = self._state_in.Eval(context)
            output.SetFromVector(meas)
            return
        ref: typing.Any = self._ref_in.Eval(context)
        output.SetFromVector(np.asarray(ref) + np.concatenate([off[0], off[1]]))

    def _calc_acc(self, context: Context, output: typing.Any) -> None:
        off = self._offset(context)
        if off is None:
            output.SetFromVector(np.zeros(self._n))
            return
        acc: typing.Any = self._acc_in.Eval(context)
        output.SetFromVector(np.asarray(acc) + off[2])

    def _update(self, context: Context, discrete_state: typing.Any) -> EventStatus:
        discrete_state.get_mutable_vector(self._group).SetFromVector(self._current(context))
        return EventStatus.Succeeded()
