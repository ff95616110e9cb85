"""The safety supervisor of the real-robot path (docs/HARDWARE.md, "Safety supervisor"):
the arm's position, velocity and effort limits from its URDF, checked on every sample;
beyond them the command is zero torque, for good (latched), and what tripped it (joint,
quantity, value, limit, time) is kept in the Context and reported.

:class:`JointLimits` and :func:`limit_violation` are the method (plain numpy, also used by
``drive`` before its diagram starts); :class:`SafetySupervisor` is the Drake system that
sits between the controller's torque and the command sender.
"""

import dataclasses
import math
import typing

import numpy as np
import numpy.typing as npt
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import (
    BasicVector,
    Context,
    EventStatus,
    LeafSystem,
)

from afsnc_drake.config import checks
from afsnc_drake.errors import ConfigError

#: The quantities checked, in the order of the report's ``quantity`` code.
QUANTITIES = ("position", "velocity", "effort")


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Per-joint limits (n each; +-inf where the model has none).

    Attributes:
        lower: lowest position (rad).
        upper: highest position (rad).
        velocity: largest |v| (rad/s).
        effort: largest |tau| (N m).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    @staticmethod
    def from_plant(plant: MultibodyPlant) -> "JointLimits":
        """The limits a finalized MultibodyPlant read from its URDF (position and
        velocity per generalized coordinate, effort per actuator)."""
        effort = np.array(
            [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()],
            dtype=float,
        )
        return JointLimits(
            np.asarray(plant.GetPositionLowerLimits(), dtype=float),
            np.asarray(plant.GetPositionUpperLimits(), dtype=float),
            np.asarray(plant.GetVelocityUpperLimits(), dtype=float),
            effort,
        )

    def with_margin(self, margin: float) -> "JointLimits":
        """The limits the supervisor enforces: the position range shrunk by ``margin``
        times its width at each end, the velocity and effort limits times (1 - margin).

        Args:
            margin: a fraction in [0, 0.5) (``interface.safety_margin``).
        """
        m = checks.number(margin, "interface.safety_margin", low=0.0, high=0.5, high_open=True)
        width = self.upper - self.lower
        # (an infinite range stays infinite: inf - m inf is nan, so shrink only finite ones)
        shrink = np.where(np.isfinite(width), m * width, 0.0)
        return JointLimits(
            self.lower + shrink,
            self.upper - shrink,
            self.velocity * (1.0 - m),
            self.effort * (1.0 - m),
        )


@dataclasses.dataclass(frozen=True)
class Violation:
    """What stopped the arm.

    Attributes:
        joint: the joint, counted from 1 (as the iiwa's A1 ... A7).
        quantity: ``position``, ``velocity`` or ``effort``.
        value: the value found (rad, rad/s, N m).
        limit: the limit it broke (the bound it passed, with its sign for a position).
        time: when (s, the diagram's time), or None.
    """

    joint: int
    quantity: str
    value: float
    limit: float
    time: typing.Optional[float] = None

    def describe(self) -> str:
        """One line: ``joint 4 velocity 1.52 rad/s beyond its limit 1.309 rad/s``."""
        unit = {"position": "rad", "velocity": "rad/s", "effort": "N m"}[self.quantity]
        when = "" if self.time is None else f" at t = {self.time:.3f} s"
        return (
            f"joint {self.joint} {self.quantity} {self.value:.6g} {unit} beyond its limit "
            f"{self.limit:.6g} {unit}{when}"
        )

    def as_dict(self) -> dict[str, typing.Any]:
        """For metrics.json."""
        return dataclasses.asdict(self)


def limit_violation(
    limits: JointLimits,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    tau: typing.Optional[npt.ArrayLike] = None,
) -> typing.Optional[Violation]:
    """The first limit broken (positions, then velocities, then efforts; the lowest joint
    first), or None. A non-finite value breaks every limit.

    Args:
        limits: the enforced :class:`JointLimits`.
        q: positions (n).
        v: velocities (n).
        tau: torques (n), or None not to check efforts.
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    for j in range(q.size):
        x = q[j]
        if not (limits.lower[j] <= x <= limits.upper[j]):  # (NaN fails both)
            bound = limits.lower[j] if not x > limits.lower[j] else limits.upper[j]
            return Violation(j + 1, "position", float(x), float(bound))
    for j in range(v.size):
        if not abs(v[j]) <= limits.velocity[j]:
            return Violation(j + 1, "velocity", float(v[j]), float(limits.velocity[j]))
    if tau is not None:
        t = np.asarray(tau, dtype=float)
        for j in range(t.size):
            if not abs(t[j]) <= limits.effort[j]:
                return Violation(j + 1, "effort", float(t[j]), float(limits.effort[j]))
    return None


class SafetySupervisor(LeafSystem):
    """Zero torque, for good, once the measured state or the controller's torque leaves
    the enforced limits (:func:`limit_violation`).

    The check runs at every control instant (an initialization update and a periodic
    one) on the state and torque on its inputs; ``torque`` is computed when read (direct
    feedthrough), so the sample that sees a violation already commands zero. The first
    violation is latched in the Context (state: [tripped, joint, quantity code, value,
    limit, time]); ``drive`` and ``run`` report it.

    Ports:
        inputs: ``estimated_state`` [q, v] (2n), the measured state;
            ``requested_torque`` (n), the controller's torque.
        outputs: ``torque`` (n): the requested torque, or zeros once tripped;
            ``report`` (6): the latched state.

    Args:
        limits: the enforced limits (:meth:`JointLimits.with_margin`).
        control_period: T (s).
    """

    TRIPPED, JOINT, QUANTITY, VALUE, LIMIT, TIME = range(6)

    def __init__(self, limits: JointLimits, control_period: float) -> None:
        LeafSystem.__init__(self)
        n = limits.effort.size
        for name in ("lower", "upper", "velocity"):
            if getattr(limits, name).size != n:
                raise ConfigError(
                    "limits", f"{name} has {getattr(limits, name).size} values, not {n}"
                )
        self._limits = limits
        self._n = n
        self._T = checks.period(control_period, "control_period")
        initial: typing.Any = [0.0, 0.0, 0.0, math.nan, math.nan, math.nan]
        self._group: typing.Any = self.DeclareDiscreteState(BasicVector(initial))
        self._state_in = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._tau_in = self.DeclareVectorInputPort("requested_torque", n)
        self.DeclareVectorOutputPort("torque", n, self._calc_torque)
        self.DeclareVectorOutputPort("report", 6, self._calc_report)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, self._update)
        self.set_name("safety_supervisor")

    @property
    def limits(self) -> JointLimits:
        """The enforced limits."""
        return self._limits

    def _current(self, context: Context) -> np.ndarray:
        x: typing.Any = context.get_discrete_state(self._group).value().copy()
        if x[self.TRIPPED]:
            return x
        s: typing.Any = self._state_in.Eval(context)
        tau: typing.Any = self._tau_in.Eval(context)
        found = limit_violation(self._limits, s[: self._n], s[self._n :], tau)
        if found is not None:
            x[:] = (
                1.0,
                found.joint,
                QUANTITIES.index(found.quantity),
                found.value,
                found.limit,
                context.get_time(),
            )
        return x

    # (Any: pydrake's stubs spell the arrays as ndarray[float64[m, 1]])
    def _calc_torque(self, context: Context, output: typing.Any) -> None:
        if self._current(context)[self.TRIPPED]:
            output.SetFromVector(np.zeros(self._n))
        else:
            tau: typing.Any = self._tau_in.Eval(context)
            output.SetFromVector(tau)

    def _calc_report(self, context: Context, output: typing.Any) -> None:
        output.SetFromVector(self._current(context))

    def _update(self, context: Context, discrete_state: typing.Any) -> EventStatus:
        discrete_state.get_mutable_vector(self._group).SetFromVector(self._current(context))
        return EventStatus.Succeeded()

    def violation(self, context: Context) -> typing.Optional[Violation]:
        """The latched violation (or the one the inputs show now), or None.

        Args:
            context: this system's context.
        """
        x = self._current(context)
        if not x[self.TRIPPED]:
            return None
        return Violation(
            int(x[self.JOINT]),
            QUANTITIES[int(x[self.QUANTITY])],
            float(x[self.VALUE]),
            float(x[self.LIMIT]),
            float(x[self.TIME]),
        )
