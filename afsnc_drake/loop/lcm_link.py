"""The iiwa LCM link: the Drake systems around a controller behind Drake's iiwa LCM
interface, and a simulated iiwa behind the same messages, with the start-up gate and the
watchdog of :mod:`afsnc_drake.systems.watchdog` (THEORY.md section 11, docs/HARDWARE.md).

Controller side (:func:`add_controller_io`)::

    IIWA_STATUS -> LcmSubscriberSystem -> IiwaStatusReceiver -> [q, v] -> controller
    IIWA_STATUS -> LcmSubscriberSystem (Python) -> StatusWatchdog -> controller.enabled
    controller.generalized_force -> [SafetySupervisor] -> [Saturation] -> IiwaCommandSender
        (torque only) -> LcmPublisherSystem -> IIWA_COMMAND

Simulated robot (:func:`add_sim_iiwa`), Drake's SimIiwaDriver in torque-only mode (the
commanded torque plus gravity compensation, clipped to the URDF's effort limits)::

    IIWA_COMMAND -> LcmSubscriberSystem -> IiwaCommandReceiver -> [actuator faults]
        -> SimIiwaDriver -> plant.actuation
    plant.state -> SimIiwaDriver -> IiwaStatusSender -> LcmPublisherSystem -> IIWA_STATUS

:mod:`afsnc_drake.loop.lcm_loop` builds the two sides of a scenario from these, both in
one diagram or each alone.
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.manipulation import (
    IiwaCommandReceiver,
    IiwaCommandSender,
    IiwaControlMode,
    IiwaDriver,
    IiwaStatusReceiver,
    IiwaStatusSender,
    SimIiwaDriver,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex, ModelInstanceIndex
from pydrake.systems.framework import (
    DiagramBuilder,
    OutputPort,
    System,
    TriggerType,
)
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import (
    Demultiplexer,
    Gain,
    Multiplexer,
    Saturation,
)

from afsnc_drake.config import checks
from afsnc_drake.model.plant import make_plant
from afsnc_drake.systems.faults import add_actuator_faults, add_sensor_noise
from afsnc_drake.systems.iiwa_command import (
    DEFAULT_COMMAND_EXPIRE,
    DRIVER_HOLD_KD,
    DRIVER_HOLD_KP,
    IiwaCommandCheck,
    RawLcmSerializer,
    sampled_hold_gains,
)
from afsnc_drake.systems.safety import JointLimits, SafetySupervisor
from afsnc_drake.systems.watchdog import StatusMessage, StatusWatchdog

#: LCM channels, as drake-iiwa-driver and Drake's hardware_sim name them.
STATUS_CHANNEL = "IIWA_STATUS"
COMMAND_CHANNEL = "IIWA_COMMAND"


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
        supervisor: the SafetySupervisor between the controller and the command, or None.
    """

    status_subscriber: System
    status_receiver: IiwaStatusReceiver
    measured_state: OutputPort
    gate_subscriber: System
    watchdog: StatusWatchdog
    command_sender: IiwaCommandSender
    command_publisher: System
    supervisor: typing.Optional[SafetySupervisor] = None


def add_controller_io(
    builder: DiagramBuilder,
    lcm: object,
    controller: typing.Any,
    watchdog: float,
    command_period: typing.Optional[float] = None,
    start_delay: float = 0.0,
    on_trip: typing.Optional[typing.Callable[[float, float], object]] = None,
    gate: bool = True,
    command_limit: typing.Optional[npt.ArrayLike] = None,
    safety_limits: typing.Optional[JointLimits] = None,
    status_lcm: typing.Optional[object] = None,
) -> "ControllerIo":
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
        safety_limits: optional enforced :class:`~afsnc_drake.systems.safety.JointLimits`:
            a :class:`~afsnc_drake.systems.safety.SafetySupervisor` on the measured state
            and the controller's torque, in front of the command limit (zero torque,
            latched, beyond them).
        status_lcm: the bus the status subscribers listen on, if not ``lcm`` (``drive``
            gives them an in-process bus onto which it forwards only the status messages
            that passed its checks, :mod:`afsnc_drake.hardware.wire`).

    Returns:
        A :class:`ControllerIo`.
    """
    n = controller.num_joints
    T = controller.control_period
    status_bus = lcm if status_lcm is None else status_lcm
    status_sub = builder.AddNamedSystem(
        "iiwa_status_subscriber",
        LcmSubscriberSystem.Make(
            STATUS_CHANNEL, lcmt_iiwa_status, status_bus, use_cpp_serializer=True
        ),
    )
    # (cast: the stubs' AddNamedSystem returns a System, Drake the system added)
    receiver = typing.cast(
        IiwaStatusReceiver,
        builder.AddNamedSystem("iiwa_status_receiver", IiwaStatusReceiver(n)),
    )
    builder.Connect(status_sub.get_output_port(), receiver.get_input_port())
    mux = builder.AddNamedSystem("measured_state", Multiplexer([n, n]))
    builder.Connect(receiver.get_position_measured_output_port(), mux.get_input_port(0))
    builder.Connect(receiver.get_velocity_estimated_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), controller.GetInputPort("estimated_state"))

    gate_sub = builder.AddNamedSystem(
        "iiwa_status_gate_subscriber",
        LcmSubscriberSystem.Make(STATUS_CHANNEL, StatusMessage, status_bus),
    )
    watchdog_system = typing.cast(
        StatusWatchdog,
        builder.AddNamedSystem(
            "status_watchdog", StatusWatchdog(n, T, watchdog, start_delay, on_trip)
        ),
    )
    builder.Connect(gate_sub.get_output_port(), watchdog_system.get_input_port())
    if gate:
        builder.Connect(
            watchdog_system.GetOutputPort("enabled"), controller.GetInputPort("enabled")
        )

    sender = typing.cast(
        IiwaCommandSender,
        builder.AddNamedSystem(
            "iiwa_command_sender", IiwaCommandSender(n, IiwaControlMode.kTorqueOnly)
        ),
    )
    torque = controller.GetOutputPort("generalized_force")
    supervisor = None
    if safety_limits is not None:
        supervisor = typing.cast(
            SafetySupervisor,
            builder.AddNamedSystem("safety_supervisor", SafetySupervisor(safety_limits, T)),
        )
        builder.Connect(mux.get_output_port(), supervisor.GetInputPort("estimated_state"))
        builder.Connect(torque, supervisor.GetInputPort("requested_torque"))
        torque = supervisor.GetOutputPort("torque")
    if command_limit is not None:
        # (Any: pydrake's stubs spell arrays as ndarray[float64[m, 1]], which numpy's do
        # not match)
        limit: typing.Any = np.broadcast_to(np.asarray(command_limit, dtype=float), (n,)).copy()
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
        status_sub,
        receiver,
        mux.get_output_port(),
        gate_sub,
        watchdog_system,
        sender,
        publisher,
        supervisor,
    )


def _publisher(
    channel: str,
    lcm_type: type,
    lcm: object,
    period: typing.Optional[float],
    offset: float = 0.0,
) -> LcmPublisherSystem:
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
        command_receiver: IiwaCommandReceiver (torque only), or None with
            ``command_check``.
        commanded_torque: the torque applied from the commands' output port (before
            faults and gravity compensation).
        driver: Drake's SimIiwaDriver (torque only).
        status_sender: IiwaStatusSender.
        status_publisher: LcmPublisherSystem of IIWA_STATUS.
        controller_plant: the driver's model of the arm (it must outlive the diagram).
        random_sources: (RandomSource, seed) pairs of the sensor noise.
        command_check: the :class:`~afsnc_drake.systems.iiwa_command.IiwaCommandCheck`
            between the bus and the driver (``checked``), or None.
    """

    command_subscriber: System
    command_receiver: typing.Optional[IiwaCommandReceiver]
    commanded_torque: OutputPort
    driver: System
    status_sender: IiwaStatusSender
    status_publisher: System
    controller_plant: MultibodyPlant
    random_sources: list[tuple[System, int]]
    command_check: typing.Optional[IiwaCommandCheck] = None


def arm_instance(plant: MultibodyPlant) -> ModelInstanceIndex:
    """The model instance holding the arm's joints (the first joint's)."""
    return plant.get_joint(JointIndex(0)).model_instance()


def add_sim_iiwa(
    builder: DiagramBuilder,
    lcm: object,
    plant: MultibodyPlant,
    plant_config: typing.Any,
    control_period: float,
    faults: typing.Any = None,
    gravity_compensation: bool = True,
    status_period: typing.Optional[float] = None,
    status_offset: float = 0.0,
    checked: bool = False,
    command_expire: float = DEFAULT_COMMAND_EXPIRE,
    expire_action: str = "hold",
) -> "SimIiwa":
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
        checked: False (the one-diagram loop, whose commands come from its own
            controller) reads the commands with Drake's ``IiwaCommandReceiver``, which
            applies the newest message as it is, forever; True (``sim-robot``) reads their
            raw bytes into an :class:`~afsnc_drake.systems.iiwa_command.IiwaCommandCheck`
            (drake-iiwa-driver's torque-only behaviour: each message checked, a bad one
            dropped and counted, a command applied for ``command_expire`` s, the PD hold
            before the first and after that).
        command_expire: with ``checked``, the commands' lifetime (s).
        expire_action: with ``checked``, ``hold`` (the driver's PD hold, its gains
            scaled to the model's inertias at q(0),
            :func:`~afsnc_drake.systems.iiwa_command.sampled_hold_gains`) or ``zero``.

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

    receiver: typing.Optional[IiwaCommandReceiver] = None
    check: typing.Optional[IiwaCommandCheck] = None
    if checked:
        cmd_sub = builder.AddNamedSystem(
            "iiwa_command_subscriber",
            LcmSubscriberSystem(COMMAND_CHANNEL, RawLcmSerializer(), typing.cast(typing.Any, lcm)),
        )
        check = typing.cast(
            IiwaCommandCheck,
            builder.AddNamedSystem(
                "iiwa_command_check",
                IiwaCommandCheck(n, T, command_expire, expire_action, *_hold_gains(plant, T)),
            ),
        )
        builder.Connect(cmd_sub.get_output_port(), check.GetInputPort("message"))
        builder.Connect(plant.get_state_output_port(instance), check.GetInputPort("state"))
        torque = check.GetOutputPort("torque")
    else:
        cmd_sub = builder.AddNamedSystem(
            "iiwa_command_subscriber",
            LcmSubscriberSystem.Make(
                COMMAND_CHANNEL, lcmt_iiwa_command, lcm, use_cpp_serializer=True
            ),
        )
        # (cast: the stubs' AddNamedSystem returns a System, Drake the system added)
        receiver = typing.cast(
            IiwaCommandReceiver,
            builder.AddNamedSystem(
                "iiwa_command_receiver", IiwaCommandReceiver(n, IiwaControlMode.kTorqueOnly)
            ),
        )
        builder.Connect(cmd_sub.get_output_port(), receiver.get_message_input_port())
        demux = builder.AddNamedSystem("iiwa_state_demultiplexer", Demultiplexer([n, n]))
        builder.Connect(plant.get_state_output_port(instance), demux.get_input_port())
        builder.Connect(demux.get_output_port(0), receiver.get_position_measured_input_port())
        torque = receiver.get_commanded_torque_output_port()
    applied = torque if faults is None else add_actuator_faults(builder, torque, faults, n, T)
    builder.Connect(applied, driver.GetInputPort("torque"))

    random_sources: list[tuple[System, int]] = []
    sender = typing.cast(
        IiwaStatusSender, builder.AddNamedSystem("iiwa_status_sender", IiwaStatusSender(n))
    )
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
        cmd_sub,
        receiver,
        torque,
        driver,
        sender,
        publisher,
        controller_plant,
        random_sources,
        check,
    )


def _hold_gains(plant: MultibodyPlant, period: float) -> tuple[np.ndarray, np.ndarray]:
    """drake-iiwa-driver's hold gains (on an arm of other than 7 joints, its joint-1 gains
    on every joint), scaled for ``plant``'s inertias at its default pose (q(0)) and the
    tick ``period`` (:func:`~afsnc_drake.systems.iiwa_command.sampled_hold_gains`)."""
    n = plant.num_velocities()
    kp = np.asarray(DRIVER_HOLD_KP if n == len(DRIVER_HOLD_KP) else [DRIVER_HOLD_KP[0]] * n)
    kd = np.asarray(DRIVER_HOLD_KD if n == len(DRIVER_HOLD_KD) else [DRIVER_HOLD_KD[0]] * n)
    return sampled_hold_gains(plant.CalcMassMatrix(plant.CreateDefaultContext()), period, kp, kd)
