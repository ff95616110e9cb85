"""The iiwa LCM link of the closed loop: a controller behind Drake's iiwa LCM interface,
a simulated iiwa behind the same messages, with the start-up gate and the watchdog of
:mod:`afsnc_drake.systems.watchdog` (THEORY.md section 11, docs/HARDWARE.md).

Controller side (:func:`add_controller_io`)::

    IIWA_STATUS -> LcmSubscriberSystem -> IiwaStatusReceiver -> [q, v] -> controller
    IIWA_STATUS -> LcmSubscriberSystem (Python) -> StatusWatchdog -> controller.enabled
    controller.generalized_force -> IiwaCommandSender (torque only) -> LcmPublisherSystem
        -> IIWA_COMMAND

Simulated robot (:func:`add_sim_iiwa`), Drake's SimIiwaDriver in torque-only mode (the
commanded torque plus gravity compensation, clipped to the URDF's effort limits)::

    IIWA_COMMAND -> LcmSubscriberSystem -> IiwaCommandReceiver -> [actuator faults]
        -> SimIiwaDriver -> plant.actuation
    plant.state -> SimIiwaDriver -> IiwaStatusSender -> LcmPublisherSystem -> IIWA_STATUS

Three ways to run them:

- :func:`add_lcm_closed_loop`: both sides in one diagram on one bus (``run`` with
  ``interface: {kind: lcm}``); returns a :class:`~afsnc_drake.loop.parts.ClosedLoop`, so
  ``run_loop`` runs it. The robot publishes its status :data:`STATUS_LEAD` before each
  control instant and the controller's command is published at the next one, so the
  round trip costs one sample, as on a real arm.
- :class:`~afsnc_drake.hardware.nodes.ControllerNode` /
  :class:`~afsnc_drake.hardware.nodes.SimRobotNode`: each side alone in its own diagram,
  stepped one sample at a time by the ``drive`` and ``sim-robot`` programs
  (:mod:`afsnc_drake.hardware.programs`, in real time), or alternately in one process by tests.

Both build the two sides of a scenario with the same functions: :func:`add_controller_side`
and :func:`add_robot_side` (on the plant of :func:`~afsnc_drake.loop.parts.add_resolved_arm`).
"""

import dataclasses

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import (
    IiwaCommandReceiver,
    IiwaCommandSender,
    IiwaControlMode,
    IiwaDriver,
    IiwaStatusReceiver,
    IiwaStatusSender,
    SimIiwaDriver,
)
from pydrake.multibody.tree import JointIndex
from pydrake.systems.framework import (
    TriggerType,
)
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import (
    Demultiplexer,
    Gain,
    Multiplexer,
    Saturation,
)

from afsnc_drake.config import checks
from afsnc_drake.config.params import check_kind
from afsnc_drake.config.scenario import Scenario
from afsnc_drake.core.kernel import resolve_step
from afsnc_drake.loop.parts import ClosedLoop, add_controller, add_loop_loggers, add_resolved_arm
from afsnc_drake.model.plant import add_external_force, make_plant
from afsnc_drake.model.validation import check_unmodelled
from afsnc_drake.systems.controllers import split_controller_state
from afsnc_drake.systems.delay import add_compensation
from afsnc_drake.systems.faults import add_actuator_faults, add_sensor_noise
from afsnc_drake.systems.sources import make_disturbance, make_reference
from afsnc_drake.systems.watchdog import StatusWatchdog

#: LCM channels, as drake-iiwa-driver and Drake's hardware_sim name them.
STATUS_CHANNEL = "IIWA_STATUS"
COMMAND_CHANNEL = "IIWA_COMMAND"
#: In one diagram, the simulated robot publishes its status this long (s) before each
#: control instant t_k, so that the message is delivered before the controller samples
#: at t_k (a message published at t_k itself reaches the subscriber only after the
#: discrete updates at t_k: the status would be a whole period old).
STATUS_LEAD = 1e-6


# --- the controller side -------------------------------------------------------------------
@dataclasses.dataclass
class ControllerIo:
    """The LCM systems around a controller (:func:`add_controller_io`).

    Attributes:
        status_subscriber: LcmSubscriberSystem of IIWA_STATUS (C++ message).
        status_receiver: IiwaStatusReceiver.
        measured_state: the [q, v] output port the controller reads.
        gate_subscriber: LcmSubscriberSystem of IIWA_STATUS (Python message).
        watchdog: the StatusWatchdog.
        command_sender: IiwaCommandSender (torque only).
        command_publisher: LcmPublisherSystem of IIWA_COMMAND.
    """

    status_subscriber: object
    status_receiver: object
    measured_state: object
    gate_subscriber: object
    watchdog: object
    command_sender: object
    command_publisher: object


def add_controller_io(
    builder,
    lcm,
    controller,
    watchdog,
    command_period=None,
    start_delay=0.0,
    on_trip=None,
    gate=True,
    command_limit=None,
):
    """Adds the controller side of the iiwa LCM interface around ``controller``: status in
    (``estimated_state``), the start-up gate and watchdog (``enabled``), torque-only
    command out (``generalized_force``). The controller's ``desired_state`` (and
    ``desired_acceleration``) are left for the caller.

    Args:
        builder: a DiagramBuilder holding ``controller``.
        lcm: the LcmInterfaceSystem (messages handled by the simulator) or DrakeLcm
            (handled by the caller) of the bus.
        controller: a controller LeafSystem (n joints, period T) in ``builder``.
        watchdog: the watchdog time (s).
        command_period: publish the command periodically at this period (s, > 0: the
            control period; never 0, which publishes at every integrator step), or None
            to publish only when forced (``ForcedPublish``, as :class:`ControllerNode`
            does right after each sample).
        start_delay: see :class:`StatusWatchdog`.
        on_trip: see :class:`StatusWatchdog`.
        gate: False leaves the controller's ``enabled`` input unconnected (the watchdog
            is still added, as a monitor): the unguarded set-up of docs/HARDWARE.md,
            whose first sample sees the receiver's zeros. Only for demonstrations.
        command_limit: optional per-joint |tau| limit (n values, N m): a Saturation
            between the controller and the command sender, so that no command beyond it
            leaves (the controller's logs keep its own torque).

    Returns:
        A :class:`ControllerIo`.
    """
    n = controller.num_joints
    T = controller.control_period
    status_sub = builder.AddNamedSystem(
        "iiwa_status_subscriber",
        LcmSubscriberSystem.Make(STATUS_CHANNEL, lcmt_iiwa_status, lcm, use_cpp_serializer=True),
    )
    receiver = builder.AddNamedSystem("iiwa_status_receiver", IiwaStatusReceiver(n))
    builder.Connect(status_sub.get_output_port(), receiver.get_input_port())
    mux = builder.AddNamedSystem("measured_state", Multiplexer([n, n]))
    builder.Connect(receiver.get_position_measured_output_port(), mux.get_input_port(0))
    builder.Connect(receiver.get_velocity_estimated_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), controller.GetInputPort("estimated_state"))

    gate_sub = builder.AddNamedSystem(
        "iiwa_status_gate_subscriber",
        LcmSubscriberSystem.Make(STATUS_CHANNEL, lcmt_iiwa_status, lcm),
    )
    watchdog_system = builder.AddNamedSystem(
        "status_watchdog", StatusWatchdog(n, T, watchdog, start_delay, on_trip)
    )
    builder.Connect(gate_sub.get_output_port(), watchdog_system.get_input_port())
    if gate:
        builder.Connect(
            watchdog_system.GetOutputPort("enabled"), controller.GetInputPort("enabled")
        )

    sender = builder.AddNamedSystem(
        "iiwa_command_sender", IiwaCommandSender(n, IiwaControlMode.kTorqueOnly)
    )
    torque = controller.GetOutputPort("generalized_force")
    if command_limit is not None:
        limit = np.broadcast_to(np.asarray(command_limit, dtype=float), (n,)).copy()
        sat = builder.AddNamedSystem("command_limit", Saturation(-limit, limit))
        builder.Connect(torque, sat.get_input_port())
        torque = sat.get_output_port()
    builder.Connect(torque, sender.get_torque_input_port())
    publisher = builder.AddNamedSystem(
        "iiwa_command_publisher",
        _publisher(COMMAND_CHANNEL, lcmt_iiwa_command, lcm, command_period),
    )
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    return ControllerIo(
        status_sub, receiver, mux.get_output_port(), gate_sub, watchdog_system, sender, publisher
    )


def _publisher(channel, lcm_type, lcm, period, offset=0.0):
    """A C++-serializer LcmPublisherSystem: periodic at ``period`` (> 0) or forced only
    (None). Period 0 (publish at every step) is refused: it hung a simulation."""
    if period is None:
        return LcmPublisherSystem.Make(
            channel,
            lcm_type,
            lcm,
            use_cpp_serializer=True,
            publish_triggers={TriggerType.kForced},
        )
    period = checks.period(period, "publish period")
    return LcmPublisherSystem.Make(
        channel,
        lcm_type,
        lcm,
        publish_period=period,
        use_cpp_serializer=True,
        publish_offset=offset,
    )


# --- the simulated iiwa --------------------------------------------------------------------
@dataclasses.dataclass
class SimIiwa:
    """The systems of the simulated robot (:func:`add_sim_iiwa`).

    Attributes:
        command_subscriber: LcmSubscriberSystem of IIWA_COMMAND.
        command_receiver: IiwaCommandReceiver (torque only).
        commanded_torque: the received torque's output port (before faults).
        driver: Drake's SimIiwaDriver (torque only).
        status_sender: IiwaStatusSender.
        status_publisher: LcmPublisherSystem of IIWA_STATUS.
        controller_plant: the driver's model of the arm (it must outlive the diagram).
        random_sources: (RandomSource, seed) pairs of the sensor noise.
    """

    command_subscriber: object
    command_receiver: object
    commanded_torque: object
    driver: object
    status_sender: object
    status_publisher: object
    controller_plant: object
    random_sources: list


def arm_instance(plant):
    """The model instance holding the arm's joints (the first joint's)."""
    return plant.get_joint(JointIndex(0)).model_instance()


def add_sim_iiwa(
    builder,
    lcm,
    plant,
    plant_config,
    control_period,
    faults=None,
    gravity_compensation=True,
    status_period=None,
    status_offset=0.0,
):
    """Adds a simulated iiwa behind the iiwa LCM messages to ``builder``, on ``plant``
    (already in ``builder``, finalized): IIWA_COMMAND (torque only) in, IIWA_STATUS out.

    The robot is Drake's SimIiwaDriver in ``torque_only`` mode, as BuildIiwaControl
    wires it: the applied torque is the commanded one plus gravity compensation from
    the driver's model of the arm (``gravity_compensation``; a real iiwa in the
    drake-iiwa-driver's torque mode compensates gravity itself), clipped to the model's
    effort limits. The scenario's actuator faults act on the received torque before the
    driver; its sensor noise on the state the status reports. As in BuildIiwaControl the
    status reports the negated commanded and measured torques (the iiwa's convention).

    Args:
        builder: a DiagramBuilder holding ``plant``.
        lcm: the bus (LcmInterfaceSystem or DrakeLcm).
        plant: the simulated MultibodyPlant.
        plant_config: its :class:`~afsnc_drake.config.scenario.PlantConfig` (the driver's model
            is built from it: the URDF, without ``masses`` overrides).
        control_period: T (s): the status period.
        faults: :class:`~afsnc_drake.config.scenario.FaultsConfig` or None.
        gravity_compensation: True (the default, as the real arm) adds the model's
            gravity torque to the command; False applies the command alone (the
            driver's model then has no gravity).
        status_period: publish the status periodically at this period (s), or None to
            publish only when forced (:class:`SimRobotNode`).
        status_offset: the periodic publisher's offset (s).

    Returns:
        A :class:`SimIiwa`.
    """
    n = plant.num_velocities()
    T = checks.period(control_period, "control_period")
    model_config = dataclasses.replace(
        plant_config,
        masses=None,
        gravity=plant_config.gravity if gravity_compensation else 0.0,
    )
    controller_plant = make_plant(model_config)
    instance = arm_instance(plant)
    driver = builder.AddNamedSystem(
        "sim_iiwa_driver",
        SimIiwaDriver(
            IiwaDriver(control_mode="torque_only", lcm_status_period=T), controller_plant
        ),
    )
    builder.Connect(plant.get_state_output_port(instance), driver.GetInputPort("state"))
    builder.Connect(
        plant.get_generalized_contact_forces_output_port(instance),
        driver.GetInputPort("generalized_contact_forces"),
    )
    builder.Connect(driver.GetOutputPort("actuation"), plant.get_actuation_input_port(instance))

    cmd_sub = builder.AddNamedSystem(
        "iiwa_command_subscriber",
        LcmSubscriberSystem.Make(COMMAND_CHANNEL, lcmt_iiwa_command, lcm, use_cpp_serializer=True),
    )
    receiver = builder.AddNamedSystem(
        "iiwa_command_receiver", IiwaCommandReceiver(n, IiwaControlMode.kTorqueOnly)
    )
    builder.Connect(cmd_sub.get_output_port(), receiver.get_message_input_port())
    demux = builder.AddNamedSystem("iiwa_state_demultiplexer", Demultiplexer([n, n]))
    builder.Connect(plant.get_state_output_port(instance), demux.get_input_port())
    builder.Connect(demux.get_output_port(0), receiver.get_position_measured_input_port())
    torque = receiver.get_commanded_torque_output_port()
    applied = torque if faults is None else add_actuator_faults(builder, torque, faults, n, T)
    builder.Connect(applied, driver.GetInputPort("torque"))

    random_sources = []
    sender = builder.AddNamedSystem("iiwa_status_sender", IiwaStatusSender(n))
    if faults is not None and faults.sensor_noise_std is not None:
        measured, random_sources = add_sensor_noise(
            builder, plant.get_state_output_port(instance), faults, n, T
        )
        noisy = builder.AddNamedSystem("measured_state_demultiplexer", Demultiplexer([n, n]))
        builder.Connect(measured, noisy.get_input_port())
        position, velocity = noisy.get_output_port(0), noisy.get_output_port(1)
    else:
        position, velocity = (
            driver.GetOutputPort("position_measured"),
            driver.GetOutputPort("velocity_estimated"),
        )
    builder.Connect(
        driver.GetOutputPort("position_commanded"), sender.get_position_commanded_input_port()
    )
    builder.Connect(position, sender.get_position_measured_input_port())
    builder.Connect(velocity, sender.get_velocity_estimated_input_port())
    for name, port in (
        ("torque_commanded", sender.get_torque_commanded_input_port()),
        ("torque_measured", sender.get_torque_measured_input_port()),
    ):
        # Negative w.r.t. manipulation/README's conventions, as the real iiwa reports.
        neg = builder.AddNamedSystem(f"negated_{name}", Gain(-1.0, n))
        builder.Connect(driver.GetOutputPort(name), neg.get_input_port())
        builder.Connect(neg.get_output_port(), port)
    builder.Connect(
        driver.GetOutputPort("torque_external"), sender.get_torque_external_input_port()
    )
    publisher = builder.AddNamedSystem(
        "iiwa_status_publisher",
        _publisher(STATUS_CHANNEL, lcmt_iiwa_status, lcm, status_period, status_offset),
    )
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    return SimIiwa(
        cmd_sub, receiver, torque, driver, sender, publisher, controller_plant, random_sources
    )


# --- the two sides of a scenario (the LCM loop and the nodes) -------------------------------
@dataclasses.dataclass
class ControllerSide:
    """The controller side of a scenario behind the iiwa LCM interface
    (:func:`add_controller_side`).

    Attributes:
        reference: the reference Diagram (``desired_state``, ``desired_acceleration``).
        controller: the controller LeafSystem.
        io: its LCM systems (:class:`ControllerIo`).
        compensator: the DelayCompensator in front of the controller, or None.
        command_limit: the per-joint limit of every command sent (an array), or None.
    """

    reference: object
    controller: object
    io: ControllerIo
    compensator: object
    command_limit: object


def add_controller_side(
    builder,
    lcm,
    scenario: Scenario,
    kind: str,
    num_joints: int,
    control_period: float,
    step: str = "auto",
    command_period=None,
    gate: bool = True,
    start_delay: float = 0.0,
    on_trip=None,
    effort_limit=None,
) -> ControllerSide:
    """Adds the controller side of ``scenario`` to ``builder``: its reference, the
    controller (:func:`~afsnc_drake.loop.parts.add_controller`, with the actuator's torque
    limit), the iiwa LCM systems around it (:func:`add_controller_io`) and the delay
    compensation (``controllers.<kind>.delay_compensation`` > 0). Every command is clipped
    to the controller's ``torque_limit``, else to ``effort_limit`` (if given).

    Args:
        builder: a DiagramBuilder.
        lcm: the bus (LcmInterfaceSystem or DrakeLcm).
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`, already checked.
        kind: controller kind.
        num_joints: n.
        control_period: T (s).
        step: the controller's control step.
        command_period: see :func:`add_controller_io`.
        gate: see :func:`add_controller_io`.
        start_delay: see :class:`~afsnc_drake.systems.watchdog.StatusWatchdog`.
        on_trip: see :class:`~afsnc_drake.systems.watchdog.StatusWatchdog`.
        effort_limit: the per-joint limit of the commands when the controller has no
            torque limit (the model's effort limits), or None for none.

    Returns:
        A :class:`ControllerSide`.
    """
    n, T = num_joints, control_period
    reference = builder.AddSystem(make_reference(scenario.reference, n))
    ctrl = add_controller(
        builder, kind, scenario.controllers, scenario.faults.torque_limit, n, T, step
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
    )
    builder.Connect(reference.GetOutputPort("desired_state"), ctrl.GetInputPort("desired_state"))
    builder.Connect(
        reference.GetOutputPort("desired_acceleration"), ctrl.GetInputPort("desired_acceleration")
    )
    compensator = add_compensation(builder, ctrl, scenario)
    return ControllerSide(reference, ctrl, io, compensator, command_limit)


@dataclasses.dataclass
class RobotSide:
    """The simulated robot of a scenario on its plant (:func:`add_robot_side`).

    Attributes:
        disturbance: the disturbance Diagram (``disturbance``).
        robot: the simulated iiwa (:class:`SimIiwa`).
        random_sources: (RandomSource, seed) pairs of the disturbance and the sensor noise.
    """

    disturbance: object
    robot: SimIiwa
    random_sources: list


def add_robot_side(
    builder,
    lcm,
    scenario: Scenario,
    plant,
    control_period: float,
    gravity_compensation: bool = True,
    status_period=None,
    status_offset: float = 0.0,
) -> RobotSide:
    """Adds the simulated robot of ``scenario`` on ``plant`` (in ``builder``, from
    :func:`~afsnc_drake.loop.parts.add_resolved_arm`): the disturbance and friction force
    on the plant, and the simulated iiwa behind the LCM messages (:func:`add_sim_iiwa`,
    with the scenario's faults).

    Args:
        builder: a DiagramBuilder holding ``plant``.
        lcm: the bus (LcmInterfaceSystem or DrakeLcm).
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`, already checked.
        plant: the simulated MultibodyPlant.
        control_period: T (s).
        gravity_compensation: see :func:`add_sim_iiwa`.
        status_period: see :func:`add_sim_iiwa`.
        status_offset: see :func:`add_sim_iiwa`.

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
    )
    return RobotSide(disturbance, robot, random_sources + robot.random_sources)


# --- both sides in one diagram (run / compare with interface.kind: lcm) --------------------
@dataclasses.dataclass
class LcmClosedLoop(ClosedLoop):
    """A :class:`~afsnc_drake.loop.parts.ClosedLoop` whose controller reaches the simulated
    robot only through LCM messages (:func:`add_lcm_closed_loop`).

    Attributes:
        lcm: the LcmInterfaceSystem of the bus.
        io: the controller side (:class:`ControllerIo`).
        robot: the simulated robot (:class:`SimIiwa`).
        compensator: the DelayCompensator in front of the controller, or None.
    """

    lcm: object = None
    io: object = None
    robot: object = None
    compensator: object = None

    def watchdog_report(self, context):
        """The watchdog's report (:meth:`StatusWatchdog.report`) in the root ``context``."""
        gate = self.io.watchdog
        return gate.report(gate.GetMyContextFromRoot(context))


def add_lcm_closed_loop(
    builder,
    scenario,
    controller="afsnc",
    step="auto",
    lcm=None,
    gravity_compensation=True,
    gate=True,
    status_lead=STATUS_LEAD,
):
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
            in torque mode does (see :func:`add_sim_iiwa`).
        gate: see :func:`add_controller_io` (False only for demonstrations).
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
    # The controller side.
    side = add_controller_side(
        builder, lcm_system, scenario, controller, n, T, step, command_period=T, gate=gate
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
