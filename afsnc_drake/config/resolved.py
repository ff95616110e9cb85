"""The resolved scenario (THEORY.md section 6): frozen dataclasses of read-only numpy
arrays per joint, ints and the facts of the parsed model, which the builders consume.

:func:`afsnc_drake.model.resolve.resolve_scenario` makes a :class:`ResolvedScenario`; the
field checks of each section are in :mod:`afsnc_drake.config.resolve`. This module also
holds :func:`resolve_initial_state`, which :meth:`ResolvedScenario.with_initial_state` uses.
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt

from afsnc_drake.config import checks
from afsnc_drake.config.params import ResolvedParams
from afsnc_drake.config.scenario import InitialState, MinimumJerk, Scenario
from afsnc_drake.core.limits import ANGLE_LIMIT, VELOCITY_LIMIT
from afsnc_drake.errors import ConfigError

_T = typing.TypeVar("_T")


# dataclass_transform: so that type checkers see the frozen dataclasses this makes.
@typing.dataclass_transform(frozen_default=True)
def _frozen_dataclass(cls: typing.Type[_T]) -> typing.Type[_T]:
    return dataclasses.dataclass(frozen=True)(cls)


@_frozen_dataclass
class ResolvedPlant:
    """The ``plant`` section, checked.

    Attributes:
        model: the model file (absolute path).
        gravity: m/s^2.
        masses: the mass overrides per moving body, or None.
        viscous_friction: Fv per joint (n,).
        coulomb_friction: Fc per joint (n,).
        time_step: 0 (continuous) or the discrete plant's period (s).
    """

    model: str
    gravity: float
    masses: typing.Optional[np.ndarray]
    viscous_friction: np.ndarray
    coulomb_friction: np.ndarray
    time_step: float


@_frozen_dataclass
class ResolvedInitialState:
    """q(0) and v(0), one value per joint."""

    q: np.ndarray
    v: np.ndarray


@_frozen_dataclass
class ResolvedReference:
    """``qd = offset + amplitude sin(frequency t + phase)``, one value per joint."""

    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    offset: np.ndarray


@_frozen_dataclass
class ResolvedSinusoidal:
    """A sinusoidal disturbance, one value per joint."""

    offset: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray


@_frozen_dataclass
class ResolvedUniform:
    """A uniform disturbance in [low, high), redrawn every ``period`` s from ``seed``."""

    low: np.ndarray
    high: np.ndarray
    period: float
    seed: int


@_frozen_dataclass
class ResolvedNoDisturbance:
    """No disturbance."""


@_frozen_dataclass
class ResolvedFaults:
    """The ``faults`` section, checked (arrays per joint; ``sensor_noise_std`` per
    coordinate of [q, v])."""

    effectiveness: np.ndarray
    fault_time: float
    torque_limit: typing.Optional[np.ndarray]
    sensor_noise_std: typing.Optional[np.ndarray]
    seed: int
    actuation_delay: int


@_frozen_dataclass
class ResolvedInterface:
    """The ``interface`` section, checked."""

    kind: str
    lcm_url: str
    watchdog: float
    safety_margin: float = 0.0
    supervisor: bool = False
    settle_time: float = 0.5


@_frozen_dataclass
class ResolvedScenario:
    """A scenario checked against its model: what the builders consume.

    Attributes:
        name: the label written into metrics.json.
        duration: simulated time (s), a whole number of control periods.
        control_period: T (s).
        num_samples: N = duration / T.
        plant: :class:`ResolvedPlant`.
        initial_state: :class:`ResolvedInitialState`.
        reference: :class:`ResolvedReference`, or the checked
            :class:`~afsnc_drake.config.scenario.MinimumJerk` itself.
        disturbance: :class:`ResolvedSinusoidal`, :class:`ResolvedUniform` or
            :class:`ResolvedNoDisturbance`.
        faults: :class:`ResolvedFaults`.
        controllers: kind -> :class:`~afsnc_drake.config.params.ResolvedParams` for all four
            kinds (with the actuator's torque limit for a controller without one of its
            own, THEORY.md section 10).
        interface: :class:`ResolvedInterface`.
        model: :class:`~afsnc_drake.model.plant.ModelFacts` of the parsed model.
        source: the :class:`~afsnc_drake.config.scenario.Scenario` it was resolved from.
    """

    name: str
    duration: float
    control_period: float
    num_samples: int
    plant: ResolvedPlant
    initial_state: ResolvedInitialState
    reference: typing.Union[ResolvedReference, MinimumJerk]
    disturbance: object
    faults: ResolvedFaults
    controllers: typing.Mapping[str, ResolvedParams]
    interface: ResolvedInterface
    model: typing.Any  # a ModelFacts (afsnc_drake.model.plant: a layer above this one)
    source: Scenario

    @property
    def num_joints(self) -> int:
        """n, the number of joints of the model."""
        return self.model.num_joints

    def with_initial_state(
        self, q: typing.Optional[npt.ArrayLike] = None, v: typing.Optional[npt.ArrayLike] = None
    ) -> "ResolvedScenario":
        """A copy with another q(0) and/or v(0) (checked as the scenario's are).

        Args:
            q: positions (n) or None to keep them.
            v: velocities (n) or None to keep them.
        """
        # (the fields take any array-like here: resolve_initial_state checks and converts it)
        init = InitialState(
            q=self.initial_state.q if q is None else typing.cast(np.ndarray, q),
            v=self.initial_state.v if v is None else typing.cast(np.ndarray, v),
        )
        resolved = resolve_initial_state(init, self.model)
        return dataclasses.replace(self, initial_state=resolved)


def resolve_initial_state(init: InitialState, facts: typing.Any) -> ResolvedInitialState:
    """The ``initial_state`` section, checked: finite, within the divergence limits and
    the model's position and velocity limits.

    Args:
        init: :class:`~afsnc_drake.config.scenario.InitialState`.
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`.

    Returns:
        A :class:`ResolvedInitialState`.
    """
    checks.instance(init, InitialState, "initial_state")
    n = facts.num_joints
    q = checks.per_joint(init.q, n, "initial_state.q", low=-ANGLE_LIMIT, high=ANGLE_LIMIT)
    v = checks.per_joint(init.v, n, "initial_state.v", low=-VELOCITY_LIMIT, high=VELOCITY_LIMIT)
    for k in range(n):
        if not facts.position_lower[k] <= q[k] <= facts.position_upper[k]:
            raise ConfigError(
                "initial_state.q",
                f"{q[k]:g} rad for {facts.joint_names[k]} is outside its limits "
                f"[{facts.position_lower[k]:g}, {facts.position_upper[k]:g}] rad in {facts.name}",
            )
        if abs(v[k]) > facts.velocity_limit[k]:
            raise ConfigError(
                "initial_state.v",
                f"{v[k]:g} rad/s for {facts.joint_names[k]} is beyond its velocity limit "
                f"{facts.velocity_limit[k]:g} rad/s in {facts.name}",
            )
    return ResolvedInitialState(q, v)
