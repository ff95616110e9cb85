"""The closed loop through the iiwa LCM link (:mod:`afsnc_drake.loop.lcm_link`): the
controller side and the simulated-robot side of a scenario (:func:`add_controller_side`,
:func:`add_robot_side`, THEORY.md section 11, docs/HARDWARE.md), run two ways:

- :func:`add_lcm_closed_loop`: both sides in one diagram on one bus (``run`` with
  ``interface: {kind: lcm}``); returns a :class:`~afsnc_drake.loop.parts.ClosedLoop`, so
  ``run_loop`` runs it. The robot publishes its status :data:`STATUS_LEAD` before each
  control instant and the controller's command is published at the next one, so the
  round trip costs one sample, as on a real arm.
- :class:`~afsnc_drake.hardware.nodes.ControllerNode` /
  :class:`~afsnc_drake.hardware.nodes.SimRobotNode`: each side alone in its own diagram,
  stepped one sample at a time by the ``drive`` and ``sim-robot`` programs
  (:mod:`afsnc_drake.hardware.drive`, :mod:`afsnc_drake.hardware.sim_robot`, in real
  time), or alternately in one process by tests.

Both build the sides with the same functions (the robot's on the plant of
:func:`~afsnc_drake.loop.parts.add_resolved_arm`).
"""

import dataclasses
import typing
import warnings
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, DiagramBuilder, System
from pydrake.systems.lcm import LcmInterfaceSystem

from afsnc_drake.config import checks
from afsnc_drake.config.params import check_kind
from afsnc_drake.config.resolve import check_unmodelled
from afsnc_drake.config.scenario import INTERFACE_DELAY, Scenario
from afsnc_drake.core.kernel import resolve_step
from afsnc_drake.core.kinds import DEFAULT_KIND
from afsnc_drake.loop.lcm_link import ControllerIo, SimIiwa, add_controller_io, add_sim_iiwa
from afsnc_drake.loop.parts import ClosedLoop, add_controller, add_loop_loggers, add_resolved_arm
from afsnc_drake.model.plant import add_external_force
from afsnc_drake.systems.controller_state import split_controller_state
from afsnc_drake.systems.delay import add_compensation, delayed_gain_warning
from afsnc_drake.systems.safety import JointLimits
from afsnc_drake.systems.soft_start import SoftStart
from afsnc_drake.systems.sources import make_disturbance, make_reference

#: In one diagram, the simulated robot publishes its status this long (s) before each
#: control instant t_k, so that the message is delivered before the controller samples
#: at t_k (a message published at t_k itself reaches the subscriber only after the
#: discrete updates at t_k: the status would be a whole period old).
STATUS_LEAD = 1e-6


# --- the two sides of a scenario (the LCM loop and the nodes) -------------------------------
@dataclasses.dataclass
class ControllerSide:
    """The controller side of a scenario behind the iiwa LCM interface
    (:func:`add_controller_side`).

    Attributes:
        reference: the reference Diagram (``desired_state``, ``desired_acceleration``).
        controller: the controller LeafSystem.
        io: its LCM systems (:class:`~afsnc_drake.loop.lcm_link.ControllerIo`).
        compensator: the DelayCompensator in front of the controller, or None.
        command_limit: the per-joint limit of every command sent (an array), or None.
        desired_state: the reference the controller is given (the soft start's, with
            one), an output port.
    """

    reference: System
    controller: typing.Any  # (Any: as ClosedLoop.controller)
    io: ControllerIo
    compensator: object
    command_limit: object
    desired_state: typing.Any = None


def add_controller_side(
    builder: DiagramBuilder,
    lcm: object,
    scenario: Scenario,
    kind: str,
    num_joints: int,
    control_period: float,
    step: str = "auto",
    command_period: float | None = None,
    gate: bool = True,
    start_delay: float = 0.0,
    on_trip: Callable | None = None,
    effort_limit: Sequence[float] | None = None,
    robot_gravity_compensation: bool = True,
    safety_limits: JointLimits | None = None,
    status_lcm: object | None = None,
    settle_time: float | None = None,
) -> ControllerSide:
    """Adds the controller side of ``scenario`` to ``builder``: its reference, the
    controller (:func:`~afsnc_drake.loop.parts.add_controller`, with the actuator's torque
    limit), the iiwa LCM systems around it
    (:func:`~afsnc_drake.loop.lcm_link.add_controller_io`) and the delay compensation
    (``controllers.<kind>.delay_compensation`` > 0). Every command is clipped to the
    controller's ``torque_limit``, else to ``effort_limit`` (if given).

    Args:
        builder: a DiagramBuilder.
        lcm: the bus (LcmInterfaceSystem or DrakeLcm).
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`, already checked.
        kind: controller kind.
        num_joints: n.
        control_period: T (s).
        step: the controller's control step.
        command_period: see :func:`~afsnc_drake.loop.lcm_link.add_controller_io`.
        gate: see :func:`~afsnc_drake.loop.lcm_link.add_controller_io`.
        start_delay: see :class:`~afsnc_drake.systems.watchdog.StatusWatchdog`.
        on_trip: see :class:`~afsnc_drake.systems.watchdog.StatusWatchdog`.
        effort_limit: the per-joint limit of the commands when the controller has no
            torque limit (the model's effort limits), or None for none.
        robot_gravity_compensation: the robot adds gravity compensation to each command
            (True, as a real iiwa in torque mode and the simulated iiwa by default): the
            model-based kinds' nominal model then leaves gravity out (THEORY.md section 15).
        safety_limits: see :func:`~afsnc_drake.loop.lcm_link.add_controller_io`.
        status_lcm: see :func:`~afsnc_drake.loop.lcm_link.add_controller_io`.
        settle_time: a soft start (:class:`~afsnc_drake.systems.soft_start.SoftStart`)
            between the reference and the controller with this settle time (s), or None
            for the reference itself.

    Returns:
        A :class:`ControllerSide`.
    """
    n, T = num_joints, control_period
    reference = builder.AddSystem(make_reference(scenario.reference, n))
    ctrl = add_controller(
        builder,
        kind,
        scenario.controllers,
        scenario.faults.torque_limit,
        n,
        T,
        step,
        # The robot adds gravity compensation to every command (a real iiwa in torque mode,
        # SimIiwaDriver), so a model-based kind's nominal model then has no gravity of its own.
        dataclasses.replace(scenario.plant, gravity=0.0)
        if robot_gravity_compensation
        else scenario.plant,
        known_delay=INTERFACE_DELAY["lcm"],
    )
    limit = ctrl.params.torque_limit
    if limit is None:
        limit = effort_limit
    command_limit = None if limit is None else np.asarray(limit, dtype=float)
    io = add_controller_io(
        builder,
        lcm,
        ctrl,
        scenario.interface.watchdog,
        command_period=command_period,
        start_delay=start_delay,
        on_trip=on_trip,
        gate=gate,
        command_limit=command_limit,
        safety_limits=safety_limits,
        status_lcm=status_lcm,
    )
    desired = reference
    if settle_time is not None:
        desired = builder.AddNamedSystem("soft_start", SoftStart(n, T, settle_time))
        for port in ("desired_state", "desired_acceleration"):
            builder.Connect(reference.GetOutputPort(port), desired.GetInputPort(port))
        builder.Connect(io.measured_state, desired.GetInputPort("estimated_state"))
        if gate:
            builder.Connect(io.watchdog.GetOutputPort("enabled"), desired.GetInputPort("enabled"))
    builder.Connect(desired.GetOutputPort("desired_state"), ctrl.GetInputPort("desired_state"))
    builder.Connect(
        desired.GetOutputPort("desired_acceleration"), ctrl.GetInputPort("desired_acceleration")
    )
    compensator = add_compensation(builder, ctrl, scenario)
    warning = delayed_gain_warning(
        ctrl,
        scenario,
        INTERFACE_DELAY["lcm"] + int(scenario.faults.actuation_delay),
        "the LCM round trip's one sample"
        + (" and faults.actuation_delay" if scenario.faults.actuation_delay else ""),
    )
    if warning is not None:
        warnings.warn(warning, stacklevel=2)
    return ControllerSide(
        reference, ctrl, io, compensator, command_limit, desired.GetOutputPort("desired_state")
    )


@dataclasses.dataclass
class RobotSide:
    """The simulated robot of a scenario on its plant (:func:`add_robot_side`).

    Attributes:
        disturbance: the disturbance Diagram (``disturbance``).
        robot: the simulated iiwa (:class:`~afsnc_drake.loop.lcm_link.SimIiwa`).
        random_sources: (RandomSource, seed) pairs of the disturbance and the sensor noise.
    """

    disturbance: object
    robot: SimIiwa
    random_sources: list


def add_robot_side(
    builder: DiagramBuilder,
    lcm: object,
    scenario: Scenario,
    plant: MultibodyPlant,
    control_period: float,
    gravity_compensation: bool = True,
    status_period: float | None = None,
    status_offset: float = 0.0,
    **command_options: typing.Any,
) -> RobotSide:
    """Adds the simulated robot of ``scenario`` on ``plant`` (in ``builder``, from
    :func:`~afsnc_drake.loop.parts.add_resolved_arm`): the disturbance and friction force
    on the plant, and the simulated iiwa behind the LCM messages
    (:func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`, with the scenario's faults).

    Args:
        builder: a DiagramBuilder holding ``plant``.
        lcm: the bus (LcmInterfaceSystem or DrakeLcm).
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`, already checked.
        plant: the simulated MultibodyPlant.
        control_period: T (s).
        gravity_compensation: see :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`.
        status_period: see :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`.
        status_offset: see :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`.
        **command_options: ``checked``, ``command_expire``, ``expire_action`` of
            :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`.

    Returns:
        A :class:`RobotSide`.
    """
    n = plant.num_velocities()
    dist_diagram, random_sources = make_disturbance(scenario.disturbance, n)
    disturbance = builder.AddSystem(dist_diagram)
    add_external_force(builder, plant, disturbance.get_output_port(), scenario.plant)
    robot = add_sim_iiwa(
        builder,
        lcm,
        plant,
        scenario.plant,
        control_period,
        faults=scenario.faults,
        gravity_compensation=gravity_compensation,
        status_period=status_period,
        status_offset=status_offset,
        **command_options,
    )
    return RobotSide(disturbance, robot, random_sources + robot.random_sources)


# --- both sides in one diagram (run / compare with interface.kind: lcm) --------------------
@dataclasses.dataclass
class LcmClosedLoop(ClosedLoop):
    """A :class:`~afsnc_drake.loop.parts.ClosedLoop` whose controller reaches the simulated
    robot only through LCM messages (:func:`add_lcm_closed_loop`).

    Attributes:
        lcm: the LcmInterfaceSystem of the bus.
        io: the controller side (:class:`~afsnc_drake.loop.lcm_link.ControllerIo`).
        robot: the simulated robot (:class:`~afsnc_drake.loop.lcm_link.SimIiwa`).
        compensator: the DelayCompensator in front of the controller, or None.
    """

    lcm: object = None
    io: typing.Any = None  # a ControllerIo (None only in a loop made by hand)
    robot: object = None
    compensator: object = None

    def watchdog_report(self, context: Context) -> dict[str, typing.Any]:
        """The watchdog's report
        (:meth:`~afsnc_drake.systems.watchdog.StatusWatchdog.report`) in the root
        ``context``."""
        gate = self.io.watchdog
        return gate.report(gate.GetMyContextFromRoot(context))

    def safety_report(self, context: Context) -> dict[str, typing.Any] | None:
        """The safety supervisor's stop (``{"tripped": bool, "violation": ...}``) in
        the root ``context``, or None without a supervisor (``interface.supervisor``)."""
        sup = self.io.supervisor
        if sup is None:
            return None
        found = sup.violation(sup.GetMyContextFromRoot(context))
        return {
            "tripped": found is not None,
            "violation": None if found is None else found.as_dict(),
        }


def add_lcm_closed_loop(
    builder: DiagramBuilder,
    scenario: Scenario,
    controller: str = DEFAULT_KIND,
    step: str = "auto",
    lcm: typing.Optional[DrakeLcm] = None,
    gravity_compensation: bool = True,
    gate: bool = True,
    status_lead: float = STATUS_LEAD,
) -> LcmClosedLoop:
    """Adds the closed loop of ``scenario`` with the controller and a simulated iiwa on the
    two sides of one LCM bus (``scenario.interface.lcm_url``, in one process for
    ``memq://``): the controller sees only IIWA_STATUS and sends only IIWA_COMMAND.

    The same loggers as :func:`~afsnc_drake.loop.assembly.add_closed_loop` (``state`` is
    the simulated plant's true state), so :func:`~afsnc_drake.loop.simulation.run_loop` runs it and
    writes the same files. The controller gets the status :data:`STATUS_LEAD` before each
    control instant and its command is published at the next instant: the torque
    computed at t_k acts from t_(k+1) (one sample, as ``faults.actuation_delay: 1``);
    before the first status (published at T - STATUS_LEAD) it commands zero torque.
    ``controllers.<kind>.delay_compensation`` > 0 puts a
    :class:`~afsnc_drake.systems.delay.DelayCompensator` in front of the controller.

    Args:
        builder: a DiagramBuilder.
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` (validated here).
        controller: controller kind.
        step: the controller's control step.
        lcm: optionally the DrakeLcm to use (default: a new one on
            ``scenario.interface.lcm_url``).
        gravity_compensation: the simulated robot compensates gravity, as a real iiwa
            in torque mode does (see :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`).
        gate: see :func:`~afsnc_drake.loop.lcm_link.add_controller_io` (False only for
            demonstrations).
        status_lead: how long before each control instant the robot publishes its status
            (s, in [0, T)); 0 publishes at the instant itself, so the controller gets it
            one period late (the round trip then costs two samples, docs/HARDWARE.md).

    Returns:
        An :class:`LcmClosedLoop` whose ``diagram`` is None until built.
    """
    check_kind(controller)
    resolve_step(step)
    check_unmodelled(scenario)  # before anything is added to the builder
    T = checks.period(scenario.control_period, "control_period")
    interface = scenario.interface
    # Compensation against a simulated discrete plant diverged in this loop (measured; the
    # direct loop does not): refused before anything is built.
    given = getattr(scenario.controllers, controller).delay_compensation
    checks.compensation_fits_plant(
        INTERFACE_DELAY["lcm"] if given is None else int(given),
        float(scenario.plant.time_step),
        f"controllers.{controller}.delay_compensation",
        " (the default through LCM: the interface's one sample)" if given is None else "",
    )
    # The robot side (the model parsed once, into its plant, and the scenario resolved
    # against it before anything else is added).
    plant, scene_graph, resolved = add_resolved_arm(builder, scenario)
    lcm_system = builder.AddNamedSystem(
        "lcm", LcmInterfaceSystem(lcm if lcm is not None else DrakeLcm(interface.lcm_url))
    )
    n = plant.num_velocities()
    arm = add_robot_side(
        builder,
        lcm_system,
        scenario,
        plant,
        T,
        gravity_compensation=gravity_compensation,
        status_period=T,
        status_offset=(T - status_lead) if status_lead > 0 else 0.0,
    )
    # The controller side (with the safety supervisor when interface.supervisor asks).
    safety = None
    if interface.supervisor:
        safety = JointLimits.from_plant(plant).with_margin(interface.safety_margin)
    side = add_controller_side(
        builder,
        lcm_system,
        scenario,
        controller,
        n,
        T,
        step,
        command_period=T,
        gate=gate,
        robot_gravity_compensation=gravity_compensation,
        safety_limits=safety,
    )
    ctrl_state = split_controller_state(builder, side.controller)
    loggers = add_loop_loggers(builder, plant, side.reference, ctrl_state, T)
    return LcmClosedLoop(
        None,
        plant,
        scene_graph,
        side.controller,
        side.reference,
        arm.disturbance,
        loggers,
        arm.random_sources,
        scenario,
        controller,
        resolved=resolved,
        lcm=lcm_system,
        io=side.io,
        robot=arm.robot,
        compensator=side.compensator,
    )
