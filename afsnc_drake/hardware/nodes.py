"""The two sides of the real-robot path, each alone in its own diagram and stepped one
sample at a time: :class:`ControllerNode` (the controller behind the iiwa LCM interface,
run by ``drive``) and :class:`SimRobotNode` (the simulated iiwa, run by ``sim-robot``);
docs/HARDWARE.md.
"""

import typing

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import (
    Context,
    DiagramBuilder,
)
from pydrake.systems.primitives import (
    LogVectorOutput,
    VectorLogSink,
)

from afsnc_drake.config import checks
from afsnc_drake.config.params import check_kind, per_joint
from afsnc_drake.config.resolve import check_unmodelled
from afsnc_drake.config.scenario import Scenario
from afsnc_drake.errors import SimulationDiverged
from afsnc_drake.loop.lcm_loop import add_controller_side, add_robot_side
from afsnc_drake.loop.parts import add_resolved_arm
from afsnc_drake.model.plant import apply_masses, make_plant
from afsnc_drake.model.resolve import resolve_against
from afsnc_drake.systems.controller_state import parse_divergence
from afsnc_drake.systems.iiwa_command import DEFAULT_COMMAND_EXPIRE, IiwaCommandCheck
from afsnc_drake.systems.safety import JointLimits, SafetySupervisor, Violation
from afsnc_drake.systems.sources import seed_random_sources


def collect_samples(
    loggers: typing.Mapping[str, VectorLogSink], context: Context, num_samples: int, num_joints: int
) -> dict[str, np.ndarray]:
    """Log arrays in the layout of run_loop: row k is t_k; the controller's values at t_k
    are the ones its logger recorded at t_(k+1) (a logger at t_k records the values from
    before the update at t_k)."""
    n = num_joints
    logs = {k: lg.FindLog(context) for k, lg in loggers.items()}
    data = {k: log.data().T for k, log in logs.items()}
    N = num_samples
    out = {"t": logs["state"].sample_times()[: N + 1].copy()}
    state = data["state"][: N + 1]
    out["q"], out["v"] = state[:, :n].copy(), state[:, n:].copy()
    if "desired_state" in data:
        desired = data["desired_state"][: N + 1]
        out["qd"], out["vd"] = desired[:, :n].copy(), desired[:, n:].copy()
    for key in ("tau", "tau_applied"):
        if key in data:
            out[key] = data[key][1 : N + 2].copy()
    if "diagnostics" in data:  # [s, f_hat, xi, weight norms, qr_ddot]
        diag = data["diagnostics"][1 : N + 2]
        out["s"], out["f_hat"] = diag[:, :n].copy(), diag[:, n : 2 * n].copy()
        out["xi"], out["w_norm"] = diag[:, 2 * n].copy(), diag[:, 2 * n + 1 : 3 * n + 1].copy()
    return out


class ControllerNode:
    """The controller side alone, in its own diagram: the scenario's reference and
    controller behind the iiwa LCM interface
    (:func:`~afsnc_drake.loop.lcm_loop.add_controller_side`), on a DrakeLcm whose messages
    the caller handles (``lcm.HandleSubscriptions``).

    Each :meth:`sample` takes one control sample at t_k = k T with the status handled so
    far and then publishes the command (``ForcedPublish``): the command answers the
    status at once, so a robot that applies it at its next tick sees one sample of delay.
    Every command is clipped to the controller's ``torque_limit`` (or
    ``faults.torque_limit``), else to the URDF's effort limits.
    Nothing is published until the gate has opened once (so a drake-iiwa-driver, which
    aborts on a command in the first 0.25 s after its first status, gets none before it
    sends valid status); from then on every sample publishes, zero torque while the gate
    is closed. The safety supervisor
    (:class:`~afsnc_drake.systems.safety.SafetySupervisor`, the URDF's limits with
    ``interface.safety_margin``) is always in front of the command.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` (validated here); its
            ``interface.watchdog`` is the watchdog time.
        controller: controller kind.
        lcm: the DrakeLcm of the bus.
        step: the controller's control step.
        start_delay: seconds of valid status before the gate opens.
        on_trip: see :class:`~afsnc_drake.systems.watchdog.StatusWatchdog`.
        status_lcm: the bus the status subscribers listen on, if not ``lcm`` (see
            :func:`~afsnc_drake.loop.lcm_link.add_controller_io`).
        soft_start: start the reference from the measured state when the gate opens,
            blending into the trajectory over ``interface.settle_time``
            (:class:`~afsnc_drake.systems.soft_start.SoftStart`).
    """

    def __init__(
        self,
        scenario: Scenario,
        controller: str,
        lcm: object,
        step: str = "auto",
        start_delay: float = 0.0,
        on_trip: typing.Optional[typing.Callable[[float, float], object]] = None,
        status_lcm: typing.Optional[object] = None,
        soft_start: bool = False,
    ) -> None:
        check_kind(controller)
        # The checks of validate_scenario, on the one parse of the model (the effort limits
        # are read from it too).
        check_unmodelled(scenario)
        model = make_plant(scenario.plant)
        resolve_against(scenario, model)
        self.scenario = scenario
        self.kind = controller
        self.T = T = checks.period(scenario.control_period, "control_period")
        n = self.num_joints = model.num_velocities()
        builder = DiagramBuilder()
        # Without a torque limit, never command more than the model's effort limits.
        effort = [
            model.get_joint_actuator(i).effort_limit() for i in model.GetJointActuatorIndices()
        ]
        side = add_controller_side(
            builder,
            lcm,
            scenario,
            controller,
            n,
            T,
            step,
            command_period=None,
            start_delay=start_delay,
            on_trip=on_trip,
            effort_limit=effort,
            safety_limits=JointLimits.from_plant(model).with_margin(
                scenario.interface.safety_margin
            ),
            status_lcm=status_lcm,
            settle_time=scenario.interface.settle_time if soft_start else None,
        )
        self.controller = ctrl = side.controller
        #: The per-joint limit of every command sent.
        self.command_limit = side.command_limit
        self.io = side.io
        self.compensator = side.compensator
        self.loggers = {
            "state": LogVectorOutput(self.io.measured_state, builder, T),
            "desired_state": LogVectorOutput(side.desired_state, builder, T),
            "tau": LogVectorOutput(ctrl.GetOutputPort("generalized_force"), builder, T),
            "diagnostics": LogVectorOutput(ctrl.GetOutputPort("diagnostics"), builder, T),
        }
        self.diagram = builder.Build()
        self.diagram.set_name(f"drive_{controller}")
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self._gate_context = self.io.watchdog.GetMyContextFromRoot(self.context)
        self._publisher_context = self.io.command_publisher.GetMyContextFromRoot(self.context)
        self.supervisor = typing.cast(SafetySupervisor, self.io.supervisor)
        self._supervisor_context = self.supervisor.GetMyContextFromRoot(self.context)
        self.k = -1
        self.armed = False
        #: The SimulationDiverged that ended a sample, if any.
        self.divergence: typing.Optional[SimulationDiverged] = None

    @property
    def time(self) -> typing.Optional[float]:
        """The diagram time of the last sample, k T (None before the first)."""
        return None if self.k < 0 else self.k * self.T

    def enabled(self) -> bool:
        """Whether the gate is open now."""
        # (Any: the stubs' Eval returns object)
        enabled: typing.Any = self.io.watchdog.GetOutputPort("enabled").Eval(self._gate_context)
        return enabled[0] >= 0.5

    def sample(self, k: typing.Optional[int] = None, publish: bool = True) -> bool:
        """Takes the control samples up to t_k = k T (the next one by default; samples
        skipped on the way reuse the status at hand) and publishes the command of the
        last (once armed).

        Args:
            k: the sample to take (> the last one), or None for the next.
            publish: False takes the sample without publishing its command (``drive``
                catching up on statuses it received late: only the newest is answered).

        Returns:
            True when a command was published.

        Raises:
            SimulationDiverged: the controller's divergence check ended the sample.
        """
        status = None
        if self.k < 0:
            self.simulator.Initialize()
            self.k = 0 if k is None else max(int(k), 0)
        else:
            self.k = self.k + 1 if k is None else max(int(k), self.k + 1)
        # Just past t_k: the controller's update at t_k is processed at the start of the
        # step that leaves t_k.
        status = self.simulator.AdvanceTo((self.k + 1e-6) * self.T)
        if status.reason() == status.ReturnReason.kReachedTerminationCondition:
            found = parse_divergence(status.return_time(), status.message())
            if found is not None:
                self.divergence = found
                raise found
        if not self.armed and self.enabled():
            self.armed = True
        if self.armed and publish:
            self.io.command_publisher.ForcedPublish(self._publisher_context)
        return self.armed and publish

    def torque(self) -> np.ndarray:
        """The torque the controller holds now (the last command)."""
        ctx = self.controller.GetMyContextFromRoot(self.context)
        return self.controller.GetOutputPort("generalized_force").Eval(ctx).copy()

    @property
    def compensated_delay(self) -> int:
        """d, the samples the delay compensator predicts over (0 without one)."""
        comp: typing.Any = self.compensator  # (Any: ControllerSide keeps it as an object)
        return 0 if comp is None else int(comp.delay)

    def set_applied_torque(self, rows: np.ndarray) -> None:
        """Tells the delay compensator which torques the robot felt and will feel
        ((d + 1, n) rows, over [t_(k-1+m), t_(k+m)) for the next sample k; its
        ``applied_torque`` input, fixed in the Context). No-op without a compensator."""
        comp: typing.Any = self.compensator
        if comp is None:
            return
        port = comp.GetInputPort("applied_torque")
        # (Any: the stubs' FixValue takes their ndarray spelling)
        value: typing.Any = np.asarray(rows, dtype=float).ravel()
        port.FixValue(comp.GetMyMutableContextFromRoot(self.context), value)

    def violation(self) -> typing.Optional[Violation]:
        """The safety supervisor's latched stop, or None."""
        return self.supervisor.violation(self._supervisor_context)

    def command(self) -> np.ndarray:
        """The torque of the last command published (after the supervisor and the
        command limit)."""
        sender = self.io.command_sender
        port: typing.Any = sender.get_torque_input_port().Eval(
            sender.GetMyContextFromRoot(self.context)
        )
        return np.array(port, dtype=float)

    def watchdog_report(self) -> dict[str, typing.Any]:
        """:meth:`~afsnc_drake.systems.watchdog.StatusWatchdog.report` now."""
        return self.io.watchdog.report(self._gate_context)

    def logs(self) -> dict[str, np.ndarray]:
        """The logged arrays (``t``, ``q``, ``v`` as received, ``qd``, ``vd``, ``tau``,
        ``s``, ``f_hat``, ``xi``; row k is t_k) of the samples taken, but the last."""
        N = max(self.k - 1, 0)
        return collect_samples(self.loggers, self.context, N, self.num_joints)


class SimRobotNode:
    """The simulated iiwa alone, in its own diagram (Drake's hardware_sim pattern): the
    scenario's plant, disturbance and faults behind the simulated iiwa
    (:func:`~afsnc_drake.loop.lcm_loop.add_robot_side`), on a DrakeLcm whose messages the
    caller handles.

    Each :meth:`sample` publishes the status at t_k (``ForcedPublish``) and simulates
    [t_k, t_(k+1)) with the command handled so far: called once per period in real time
    with the messages handled just before, the robot applies the command answering the
    status of t_(k-1) over [t_k, t_(k+1)), as a real arm applies the last command at its
    next tick. Zero torque until the first command (plus gravity compensation).

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` (validated here).
        lcm: the DrakeLcm of the bus.
        gravity_compensation: see :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`.
        command_expire: the commands' lifetime (s; drake-iiwa-driver's ``--command_expire``).
        expire_action: ``hold`` (the driver's PD hold) or ``zero``, before the first
            command and once the last has expired (every command is checked, a bad one
            dropped and counted: :class:`~afsnc_drake.systems.iiwa_command.IiwaCommandCheck`).
    """

    def __init__(
        self,
        scenario: Scenario,
        lcm: object,
        gravity_compensation: bool = True,
        command_expire: float = DEFAULT_COMMAND_EXPIRE,
        expire_action: str = "hold",
    ) -> None:
        check_unmodelled(scenario)  # (then the model is parsed once, into the plant)
        self.scenario = scenario
        self.T = T = checks.period(scenario.control_period, "control_period")
        builder = DiagramBuilder()
        plant, self.scene_graph, _ = add_resolved_arm(builder, scenario)
        self.plant = plant
        n = self.num_joints = plant.num_velocities()
        side = add_robot_side(
            builder,
            lcm,
            scenario,
            plant,
            T,
            gravity_compensation=gravity_compensation,
            checked=True,
            command_expire=command_expire,
            expire_action=expire_action,
        )
        self.robot = side.robot
        self.command_check = typing.cast(IiwaCommandCheck, side.robot.command_check)
        builder.ExportInput(self.command_check.GetInputPort("clock"), "command_clock")
        self.random_sources = side.random_sources
        self.loggers = {
            "state": LogVectorOutput(plant.get_state_output_port(), builder, T),
            "tau": LogVectorOutput(self.robot.commanded_torque, builder, T),
            "tau_applied": LogVectorOutput(
                self.robot.driver.GetOutputPort("actuation"), builder, T
            ),
        }
        self.diagram = builder.Build()
        self.diagram.set_name("sim_iiwa")
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        init = scenario.initial_state
        plant_context = plant.GetMyMutableContextFromRoot(self.context)
        # (Any: pydrake's stubs spell arrays as ndarray[float64[m, 1]], which numpy's do not match)
        q0: typing.Any = per_joint(init.q, n, "initial_state.q", low=-np.inf)
        plant.SetPositions(plant_context, q0)
        v0: typing.Any = per_joint(init.v, n, "initial_state.v", low=-np.inf)
        plant.SetVelocities(plant_context, v0)
        apply_masses(plant, plant_context, scenario.plant.masses)
        seed_random_sources(self.diagram, self.context, self.random_sources)
        self._publisher_context = self.robot.status_publisher.GetMyContextFromRoot(self.context)
        self.k = -1

    def sample(self, publish: bool = True, clock: typing.Optional[float] = None) -> None:
        """Publishes the status at t_k (:meth:`publish_status`) and simulates one period
        (:meth:`advance`).

        Args:
            publish: False simulates the period without publishing (a status link that
                has gone silent).
            clock: the time (s) by which the commands handled now are received and
                expire (``sim-robot``: its wall clock since its start), or None for the
                simulated time.
        """
        if clock is not None:
            self.diagram.get_input_port(0).FixValue(self.context, [float(clock)])
        if publish:
            self.publish_status()
        self.advance()

    def publish_status(self) -> None:
        """Publishes the status of the current time t_k (initializing at the start)."""
        if self.k < 0:
            self.simulator.Initialize()
            self.k = 0
        self.robot.status_publisher.ForcedPublish(self._publisher_context)

    def advance(self) -> None:
        """Simulates [t_k, t_(k+1)) with the newest command handled so far."""
        if self.k < 0:
            self.simulator.Initialize()
            self.k = 0
        self.k += 1
        self.simulator.AdvanceTo(self.k * self.T)

    def command_report(self) -> dict[str, typing.Any]:
        """:meth:`~afsnc_drake.systems.iiwa_command.IiwaCommandCheck.report` now: the
        commands checked, accepted, dropped by reason, expired."""
        return self.command_check.report(self.command_check.GetMyContextFromRoot(self.context))

    def state(self) -> np.ndarray:
        """The plant's state [q, v] now."""
        # (Any: the stubs' Eval returns object)
        state: typing.Any = self.plant.get_state_output_port().Eval(
            self.plant.GetMyContextFromRoot(self.context)
        )
        return state.copy()

    def logs(self) -> dict[str, np.ndarray]:
        """The logged arrays (``t``, ``q``, ``v``, ``tau`` = the received command,
        ``tau_applied`` = the driver's actuation, gravity compensation included)."""
        N = max(self.k - 1, 0)
        return collect_samples(self.loggers, self.context, N, self.num_joints)
