"""Actuator and sensor faults of the scenario's ``faults`` section (THEORY.md section 9).

Wiring added by :func:`afsnc_drake.loop.assembly.add_closed_loop` (each stage only when the
scenario asks for it)::

    controller.generalized_force (commanded tau, what the logs hold)
        -> actuation delay (ZeroOrderHold / DiscreteTimeDelay) tau_k acts from t_(k+d)
        -> Saturation(-torque_limit, torque_limit)          at all times
        -> EffectivenessFault: 1 before fault_time, effectiveness from it on
        -> plant actuation

    plant.state [q, v] -> Adder(+ sensor_noise_std * N(0, 1)) -> controller.estimated_state

The noise is a Drake ``RandomSource`` (``kGaussian``) redrawn every control period,
seeded from ``faults.seed`` through the loop's ``random_sources`` (as the uniform
disturbance is), so runs are reproducible. The payload / mass mismatch
(``plant.masses``) is applied to the plant's context by
:func:`afsnc_drake.model.plant.apply_masses`.
"""

import typing

import numpy as np
import numpy.typing as npt
from pydrake.common import RandomDistribution
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiagramBuilder,
    EventStatus,
    LeafSystem,
    OutputPort,
    System,
)
from pydrake.systems.primitives import (
    Adder,
    DiscreteTimeDelay,
    Gain,
    RandomSource,
    Saturation,
    ZeroOrderHold,
)

from afsnc_drake.config.resolve import resolve_faults


class EffectivenessFault(LeafSystem):
    """Loss of actuator effectiveness: ``applied = eps(t) * commanded`` with eps = 1
    before ``fault_time`` and ``effectiveness`` from it on.

    eps is discrete state switched by one timed event at ``fault_time``, so the output
    (direct feedthrough of the input) is recomputed only when the held torque or eps
    changes, not at every integrator stage.

    Ports:
        input: ``commanded`` (n). output: ``applied`` (n).

    Args:
        effectiveness: per-joint factor in [0, 1] (n values).
        fault_time: when the fault starts (s, >= 0); 0 applies it from the start.
    """

    def __init__(self, effectiveness: npt.ArrayLike, fault_time: float) -> None:
        LeafSystem.__init__(self)
        eff = np.asarray(effectiveness, dtype=float)
        n = eff.size
        self._eff = eff
        self._fault_time = float(fault_time)
        # (Any: the stubs take only their ndarray spelling, and an int for this index)
        start: typing.Any = eff if self._fault_time <= 0.0 else np.ones(n)
        self._group: typing.Any = self.DeclareDiscreteState(BasicVector(start))
        self._in = self.DeclareVectorInputPort("commanded", n)
        self.DeclareVectorOutputPort(
            "applied",
            n,
            self._calc,
            prerequisites_of_calc={
                self.input_port_ticket(self._in.get_index()),
                self.discrete_state_ticket(self._group),
            },
        )
        if self._fault_time > 0.0:
            # A periodic event whose first firing is fault_time; the period is long
            # enough that it never fires again (setting the same value would be harmless).
            self.DeclarePeriodicDiscreteUpdateEvent(1e9, self._fault_time, self._switch)

    # (discrete_state and output Any: pydrake's stubs spell the arrays their methods take as
    # ndarray[float64[m, 1]], which numpy's arrays do not match)
    def _switch(self, context: Context, discrete_state: typing.Any) -> EventStatus:
        discrete_state.get_mutable_vector(self._group).SetFromVector(self._eff)
        return EventStatus.Succeeded()

    def _calc(self, context: Context, output: typing.Any) -> None:
        eps: typing.Any = context.get_discrete_state(self._group).value()
        output.SetFromVector(eps * self._in.Eval(context))


def add_actuation_delay(
    builder: DiagramBuilder, force_port: OutputPort, delay: int, num_joints: int, period: float
) -> OutputPort:
    """Delays the commanded torque by ``delay`` control periods: the torque the
    controller computes at t_k acts on the plant over [t_(k+d), t_(k+d+1)), and zero
    torque acts before the first one arrives (THEORY.md section 11).

    A sampled system at t_k reads the controller's output from *before* the controller's
    own update at t_k (simultaneous discrete updates see the same pre-update state). So a
    ZeroOrderHold of period T already delays by one sample, and Drake's
    ``DiscreteTimeDelay(T, m)`` by m + 1 (measured; tests/unit/systems/test_faults.py checks it).

    Args:
        builder: a DiagramBuilder.
        force_port: the commanded generalized force (n).
        delay: d >= 1, in control periods.
        num_joints: n.
        period: the control period T (s).

    Returns:
        The output port of the delayed torque.
    """
    system: System
    if delay == 1:
        system = ZeroOrderHold(period, num_joints)
    else:
        system = DiscreteTimeDelay(period, delay - 1, num_joints)
    system = builder.AddNamedSystem("actuation_delay", system)
    builder.Connect(force_port, system.get_input_port())
    return system.get_output_port()


def add_actuator_faults(
    builder: DiagramBuilder,
    force_port: OutputPort,
    faults: typing.Any,
    num_joints: int,
    period: float,
) -> OutputPort:
    """Adds the actuation delay, torque saturation and loss of effectiveness after
    ``force_port``.

    Args:
        builder: a DiagramBuilder.
        force_port: the commanded generalized force (n).
        faults: a :class:`~afsnc_drake.config.scenario.FaultsConfig` (checked here by
            its section's one check, which a resolved section passes unchanged).
        num_joints: n.
        period: the control period T (s), the delay's sample period.

    Returns:
        The output port of the applied torque (``force_port`` itself without faults).
    """
    n = num_joints
    faults = resolve_faults(faults, n)
    port = force_port
    if faults.actuation_delay > 0:
        port = add_actuation_delay(builder, port, faults.actuation_delay, n, period)
    if faults.torque_limit is not None:
        limit = faults.torque_limit
        sat = builder.AddNamedSystem("torque_saturation", Saturation(-limit, limit))
        builder.Connect(port, sat.get_input_port())
        port = sat.get_output_port()
    eff = faults.effectiveness
    if np.any(eff != 1.0):
        loe = builder.AddNamedSystem(
            "loss_of_effectiveness", EffectivenessFault(eff, faults.fault_time)
        )
        builder.Connect(port, loe.get_input_port())
        port = loe.get_output_port()
    return port


def add_sensor_noise(
    builder: DiagramBuilder,
    state_port: OutputPort,
    faults: typing.Any,
    num_joints: int,
    period: float,
) -> tuple[OutputPort, list[tuple[System, int]]]:
    """Adds Gaussian noise of std ``faults.sensor_noise_std`` to the fed-back [q, v].

    Args:
        builder: a DiagramBuilder.
        state_port: the true plant state [q, v] (2n).
        faults: a :class:`~afsnc_drake.config.scenario.FaultsConfig` (checked here by
            its section's one check, which a resolved section passes unchanged).
        num_joints: n.
        period: how often the noise is redrawn (s): the control period.

    Returns:
        (port, random_sources): the measured state port (``state_port`` itself without
        noise) and the (RandomSource, seed) pairs to seed in each context.
    """
    faults = resolve_faults(faults, num_joints)
    if faults.sensor_noise_std is None:
        return state_port, []
    m = 2 * num_joints
    std = faults.sensor_noise_std
    if not np.any(std):
        return state_port, []
    rand = builder.AddNamedSystem(
        "sensor_noise", RandomSource(RandomDistribution.kGaussian, m, period)
    )
    scale = builder.AddNamedSystem("sensor_noise_std", Gain(std))
    add = builder.AddNamedSystem("measured_state", Adder(2, m))
    builder.Connect(rand.get_output_port(), scale.get_input_port())
    builder.Connect(state_port, add.get_input_port(0))
    builder.Connect(scale.get_output_port(), add.get_input_port(1))
    return add.get_output_port(), [(rand, faults.seed)]
