"""The resolved scenario (THEORY.md section 6), which the builders consume: a frozen
dataclass holding the run's timing, each section of the scenario checked (a copy of the
section's own dataclass of :mod:`afsnc_drake.config.scenario`, holding floats, ints and
read-only numpy arrays of one value per joint), the controllers' resolved parameters and
the facts of the parsed model.

:func:`afsnc_drake.model.resolve.resolve_scenario` makes a :class:`ResolvedScenario`; the
checks of each section are in :mod:`afsnc_drake.config.resolve`. This module also holds
:func:`resolve_initial_state`, which :meth:`ResolvedScenario.with_initial_state` uses.
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt

from afsnc_drake.config import checks
from afsnc_drake.config.constraints import check_fields
from afsnc_drake.config.params import ResolvedParams
from afsnc_drake.config.scenario import (
    Disturbance,
    FaultsConfig,
    InitialState,
    PlantConfig,
    Reference,
    Scenario,
)
from afsnc_drake.errors import ConfigError

_T = typing.TypeVar("_T")


# dataclass_transform: so that type checkers see the frozen dataclasses this makes.
@typing.dataclass_transform(frozen_default=True)
def _frozen_dataclass(cls: typing.Type[_T]) -> typing.Type[_T]:
    return dataclasses.dataclass(frozen=True)(cls)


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
        plant: the ``plant`` section checked (``masses`` one per moving body or None;
            ``payload_change`` checked against the model, or None).
        initial_state: the ``initial_state`` section checked.
        reference: the reference checked (a ``ReferenceConfig`` or a ``MinimumJerk``).
        disturbance: the disturbance checked (``Sinusoidal``, ``Uniform``,
            ``NoDisturbance`` or ``Step``).
        faults: the ``faults`` section checked.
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
    plant: PlantConfig
    initial_state: InitialState
    reference: Reference
    disturbance: Disturbance
    faults: FaultsConfig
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


def resolve_initial_state(init: InitialState, facts: typing.Any) -> InitialState:
    """The ``initial_state`` section, checked: finite, within the divergence limits and
    the model's position and velocity limits.

    Args:
        init: :class:`~afsnc_drake.config.scenario.InitialState`.
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`.

    Returns:
        A copy of the section holding the checked values.
    """
    checks.instance(init, InitialState, "initial_state")
    n = facts.num_joints
    fields = check_fields(init, "initial_state", n)  # finite, within the divergence limits
    q, v = fields["q"], fields["v"]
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
    return InitialState(q, v)
