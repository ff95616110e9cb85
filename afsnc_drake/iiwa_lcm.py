"""The real-robot path: a controller behind Drake's iiwa LCM interface, a simulated iiwa
behind the same messages, the start-up gate and the watchdog (THEORY.md section 11,
docs/HARDWARE.md).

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
  ``interface: {kind: lcm}``); returns a :class:`~afsnc_drake.diagram.ClosedLoop`, so
  ``run_loop`` runs it. The robot publishes its status :data:`STATUS_LEAD` before each
  control instant and the controller's command is published at the next one, so the
  round trip costs one sample, as on a real arm.
- :class:`ControllerNode` / :class:`SimRobotNode`: each side alone in its own diagram,
  stepped one sample at a time by :func:`drive` and :func:`sim_robot` (the ``drive`` and
  ``sim-robot`` commands, in real time), or alternately in one process by tests.
"""

import dataclasses
import math
import sys

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.common.value import AbstractValue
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
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import (
    BasicVector,
    DiagramBuilder,
    EventStatus,
    LeafSystem,
    TriggerType,
)
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import (
    Demultiplexer,
    Gain,
    LogVectorOutput,
    Multiplexer,
    Saturation,
)

from . import checks
from .controllers import (
    make_controller,
    parse_divergence,
    split_controller_state,
)
from .delay import add_compensation
from .diagram import ClosedLoop, add_loop_loggers
from .errors import ConfigError
from .faults import add_actuator_faults, add_sensor_noise
from .kernel import resolve_step
from .params import check_kind, per_joint, with_actuator_limit
from .plant import add_arm, add_external_force, apply_masses, make_plant
from .sources import make_disturbance, make_reference, seed_random_sources

#: LCM channels, as drake-iiwa-driver and Drake's hardware_sim name them.
STATUS_CHANNEL = "IIWA_STATUS"
COMMAND_CHANNEL = "IIWA_COMMAND"
#: In one diagram, the simulated robot publishes its status this long (s) before each
#: control instant t_k, so that the message is delivered before the controller samples
#: at t_k (a message published at t_k itself reaches the subscriber only after the
#: discrete updates at t_k: the status would be a whole period old).
STATUS_LEAD = 1e-6


# --- the start-up gate and the watchdog ---------------------------------------------------
def status_is_valid(message, num_joints):
    """True for a status message the controller may use: ``num_joints`` joints (a
    default-constructed message, what a subscriber holds before the first one, has 0),
    ``utime >= 0`` (drake-iiwa-driver sends -1 until its clock sync has converged, its
    first 200 messages) and finite measured positions and velocities.

    Args:
        message: a ``drake.lcmt_iiwa_status``.
        num_joints: n.
    """
    if message.num_joints != num_joints or message.utime < 0:
        return False
    q = message.joint_position_measured
    v = message.joint_velocity_estimated
    if len(q) != num_joints or len(v) != num_joints:
        return False
    return bool(np.all(np.isfinite(q)) and np.all(np.isfinite(v)))


class StatusWatchdog(LeafSystem):
    """The start-up gate and the watchdog (THEORY.md section 11), for a controller's
    ``enabled`` input.

    A status message is *new* when it is valid (:func:`status_is_valid`) and its
    ``utime`` differs from the last valid one (drake-iiwa-driver and Drake's
    IiwaStatusSender stamp every message with a new time). The controller is enabled from
    the first new message on (plus ``start_delay``), and for good once no new message
    has come for longer than ``watchdog`` seconds: the watchdog *trips*, the controller
    then commands zero torque and does not adapt, and stays so (a status link that comes
    back does not re-arm it: restart the controller).

    ``enabled`` is computed from the message on the input when it is read (direct
    feedthrough), so the controller's sample at t_k sees a message delivered at t_k.
    The state is updated at every control instant (an initialization update at the start
    and a periodic one).

    Ports:
        input: ``lcmt_iiwa_status`` (abstract): the message of an LcmSubscriberSystem
            with the Python serializer (``LcmSubscriberSystem.Make(channel,
            lcmt_iiwa_status, lcm)``).
        outputs: ``enabled`` (1): 1.0 or 0.0. ``report`` (6): [new messages,
            invalid messages, time of the first new one, time of the last new one,
            tripped (0/1), time the watchdog tripped] (times NaN until they happen).

    Args:
        num_joints: n.
        control_period: T (s), the update period.
        watchdog: the longest gap between new messages (s) before it trips.
        start_delay: how long after the first new message the gate opens (s, >= 0).
        on_trip: optional callable ``(time, gap)`` called once when it trips; the default
            prints one line to stderr.
    """

    COUNT, INVALID, FIRST, LAST, TRIPPED, TRIP_TIME, LAST_UTIME = range(7)

    def __init__(self, num_joints, control_period, watchdog, start_delay=0.0, on_trip=None):
        LeafSystem.__init__(self)
        self._n = int(num_joints)
        self._T = checks.period(control_period, "control_period")
        self._watchdog = float(watchdog)
        if not math.isfinite(self._watchdog) or self._watchdog <= 0:
            raise ConfigError("interface.watchdog", f"must be > 0 s, got {watchdog!r}")
        self._limit = self._watchdog * (1.0 + 1e-6)
        self._start_delay = float(start_delay)
        self._on_trip = on_trip if on_trip is not None else _print_trip
        nan = math.nan
        self._group = self.DeclareDiscreteState(BasicVector([0.0, 0.0, nan, nan, 0.0, nan, nan]))
        self._in = self.DeclareAbstractInputPort(
            "lcmt_iiwa_status", AbstractValue.Make(lcmt_iiwa_status())
        )
        self.DeclareVectorOutputPort("enabled", 1, self._calc_enabled)
        self.DeclareVectorOutputPort("report", 6, self._calc_report)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, self._update)
        self.set_name("status_watchdog")

    @property
    def watchdog(self):
        """The watchdog time (s)."""
        return self._watchdog

    def _current(self, context):
        """The state as it would be after an update at the context's time."""
        x = context.get_discrete_state(self._group).value().copy()
        t = context.get_time()
        msg = self._in.Eval(context)
        if msg.num_joints != 0:  # a message has been delivered
            if status_is_valid(msg, self._n):
                if float(msg.utime) != x[self.LAST_UTIME]:
                    x[self.COUNT] += 1
                    x[self.LAST_UTIME] = float(msg.utime)
                    x[self.LAST] = t
                    if math.isnan(x[self.FIRST]):
                        x[self.FIRST] = t
            elif float(msg.utime) != x[self.LAST_UTIME]:
                x[self.INVALID] += 1
                x[self.LAST_UTIME] = float(msg.utime)
        # (a relative tolerance: 0.065 - 0.045 is 0.020000000000000004 in binary)
        if x[self.COUNT] > 0 and not x[self.TRIPPED] and t - x[self.LAST] > self._limit:
            x[self.TRIPPED] = 1.0
            x[self.TRIP_TIME] = t
        return x

    def _calc_enabled(self, context, output):
        x = self._current(context)
        on = (
            x[self.COUNT] > 0
            and not x[self.TRIPPED]
            and context.get_time() - x[self.FIRST] >= self._start_delay * (1.0 - 1e-6)
        )
        output.SetAtIndex(0, 1.0 if on else 0.0)

    def _calc_report(self, context, output):
        output.SetFromVector(self._current(context)[:6])

    def _update(self, context, discrete_state):
        # Idempotent (a message is counted once, by its utime), so the periodic update at
        # the start time may repeat the initialization update.
        t = context.get_time()
        old = context.get_discrete_state(self._group).value()
        x = self._current(context)
        if x[self.TRIPPED] and not old[self.TRIPPED]:
            self._on_trip(t, t - x[self.LAST])
        discrete_state.get_mutable_vector(self._group).SetFromVector(x)
        return EventStatus.Succeeded()

    def report(self, context):
        """The report as a dict (``messages``, ``invalid_messages``, ``first_status_time``,
        ``last_status_time``, ``tripped``, ``trip_time``; times None until they happen).

        Args:
            context: this system's context.
        """
        x = self._current(context)
        t = [None if math.isnan(v) else float(v) for v in x]
        return {
            "messages": int(x[self.COUNT]),
            "invalid_messages": int(x[self.INVALID]),
            "first_status_time": t[self.FIRST],
            "last_status_time": t[self.LAST],
            "tripped": bool(x[self.TRIPPED]),
            "trip_time": t[self.TRIP_TIME],
            "watchdog_s": self._watchdog,
        }


def _print_trip(t, gap):
    print(
        f"afsnc-drake: watchdog: no status message for {gap:.3f} s at t = {t:.3f} s: "
        "zero torque, adaptation frozen",
        file=sys.stderr,
        flush=True,
    )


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
        plant_config: its :class:`~afsnc_drake.scenario.PlantConfig` (the driver's model
            is built from it: the URDF, without ``masses`` overrides).
        control_period: T (s): the status period.
        faults: :class:`~afsnc_drake.scenario.FaultsConfig` or None.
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


# --- both sides in one diagram (run / compare with interface.kind: lcm) --------------------
@dataclasses.dataclass
class LcmClosedLoop(ClosedLoop):
    """A :class:`~afsnc_drake.diagram.ClosedLoop` whose controller reaches the simulated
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

    The same loggers as :func:`~afsnc_drake.diagram.add_closed_loop` (``state`` is the
    simulated plant's true state), so :func:`~afsnc_drake.diagram.run_loop` runs it and
    writes the same files. The controller gets the status :data:`STATUS_LEAD` before each
    control instant and its command is published at the next instant: the torque
    computed at t_k acts from t_(k+1) (one sample, as ``faults.actuation_delay: 1``);
    before the first status (published at T - STATUS_LEAD) it commands zero torque.
    ``controllers.<kind>.delay_compensation`` > 0 puts a
    :class:`~afsnc_drake.delay.DelayCompensator` in front of the controller.

    Args:
        builder: a DiagramBuilder.
        scenario: a :class:`~afsnc_drake.scenario.Scenario` (validated here).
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
    from .validation import check_unmodelled, resolve_against

    check_kind(controller)
    resolve_step(step)
    check_unmodelled(scenario)  # before anything is added to the builder
    T = checks.period(scenario.control_period, "control_period")
    interface = scenario.interface
    # The robot side (the model parsed once, into its plant, and the scenario resolved
    # against it before anything else is added).
    plant, scene_graph = add_arm(builder, scenario.plant, scenario.plant.time_step)
    resolved = resolve_against(scenario, plant)
    lcm_system = builder.AddNamedSystem(
        "lcm", LcmInterfaceSystem(lcm if lcm is not None else DrakeLcm(interface.lcm_url))
    )
    n = plant.num_velocities()
    plant.SetDefaultPositions(np.array(resolved.initial_state.q, dtype=float))
    dist_diagram, random_sources = make_disturbance(scenario.disturbance, n)
    disturbance = builder.AddSystem(dist_diagram)
    add_external_force(builder, plant, disturbance.get_output_port(), scenario.plant)
    robot = add_sim_iiwa(
        builder,
        lcm_system,
        plant,
        scenario.plant,
        T,
        faults=scenario.faults,
        gravity_compensation=gravity_compensation,
        status_period=T,
        status_offset=(T - status_lead) if status_lead > 0 else 0.0,
    )
    # The controller side.
    reference = builder.AddSystem(make_reference(scenario.reference, n))
    params = with_actuator_limit(
        getattr(scenario.controllers, controller), scenario.faults.torque_limit
    )
    ctrl = builder.AddNamedSystem(controller, make_controller(controller, n, params, T, step))
    io = add_controller_io(
        builder,
        lcm_system,
        ctrl,
        interface.watchdog,
        command_period=T,
        gate=gate,
        command_limit=ctrl.params.torque_limit,
    )
    builder.Connect(reference.GetOutputPort("desired_state"), ctrl.GetInputPort("desired_state"))
    builder.Connect(
        reference.GetOutputPort("desired_acceleration"), ctrl.GetInputPort("desired_acceleration")
    )
    compensator = add_compensation(builder, ctrl, scenario)
    ctrl_state = split_controller_state(builder, ctrl)
    loggers = add_loop_loggers(builder, plant, reference, ctrl_state, T)
    return LcmClosedLoop(
        None,
        plant,
        scene_graph,
        ctrl,
        reference,
        disturbance,
        loggers,
        random_sources + robot.random_sources,
        scenario,
        controller,
        resolved=resolved,
        lcm=lcm_system,
        io=io,
        robot=robot,
        compensator=compensator,
    )


# --- each side alone: the nodes of drive and sim-robot ---------------------------------------
def _num_joints(scenario):
    return make_plant(dataclasses.replace(scenario.plant, masses=None)).num_velocities()


def _collect(loggers, context, num_samples, num_joints):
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
    controller behind the iiwa LCM interface (:func:`add_controller_io`), on a DrakeLcm
    whose messages the caller handles (``lcm.HandleSubscriptions``).

    Each :meth:`sample` takes one control sample at t_k = k T with the status handled so
    far and then publishes the command (``ForcedPublish``): the command answers the
    status at once, so a robot that applies it at its next tick sees one sample of delay.
    Every command is clipped to the controller's ``torque_limit`` (or
    ``faults.torque_limit``), else to the URDF's effort limits.
    Nothing is published until the gate has opened once (so a drake-iiwa-driver, which
    aborts on a command in the first 0.25 s after its first status, gets none before it
    sends valid status); from then on every sample publishes, zero torque while the gate
    is closed.

    Args:
        scenario: a :class:`~afsnc_drake.scenario.Scenario` (validated here); its
            ``interface.watchdog`` is the watchdog time.
        controller: controller kind.
        lcm: the DrakeLcm of the bus.
        step: the controller's control step.
        start_delay: seconds of valid status before the gate opens.
        on_trip: see :class:`StatusWatchdog`.
    """

    def __init__(self, scenario, controller, lcm, step="auto", start_delay=0.0, on_trip=None):
        from .validation import validate_scenario

        check_kind(controller)
        validate_scenario(scenario)
        self.scenario = scenario
        self.kind = controller
        self.T = T = checks.period(scenario.control_period, "control_period")
        n = self.num_joints = _num_joints(scenario)
        builder = DiagramBuilder()
        reference = builder.AddSystem(make_reference(scenario.reference, n))
        params = with_actuator_limit(
            getattr(scenario.controllers, controller), scenario.faults.torque_limit
        )
        ctrl = builder.AddNamedSystem(controller, make_controller(controller, n, params, T, step))
        self.controller = ctrl
        limit = ctrl.params.torque_limit
        if limit is None:  # never command more than the model's effort limits
            model = make_plant(dataclasses.replace(scenario.plant, masses=None))
            limit = [
                model.get_joint_actuator(i).effort_limit() for i in model.GetJointActuatorIndices()
            ]
        #: The per-joint limit of every command sent.
        self.command_limit = np.asarray(limit, dtype=float)
        self.io = add_controller_io(
            builder,
            lcm,
            ctrl,
            scenario.interface.watchdog,
            command_period=None,
            start_delay=start_delay,
            on_trip=on_trip,
            command_limit=self.command_limit,
        )
        builder.Connect(
            reference.GetOutputPort("desired_state"), ctrl.GetInputPort("desired_state")
        )
        builder.Connect(
            reference.GetOutputPort("desired_acceleration"),
            ctrl.GetInputPort("desired_acceleration"),
        )
        self.compensator = add_compensation(builder, ctrl, scenario)
        self.loggers = {
            "state": LogVectorOutput(self.io.measured_state, builder, T),
            "desired_state": LogVectorOutput(reference.GetOutputPort("desired_state"), builder, T),
            "tau": LogVectorOutput(ctrl.GetOutputPort("generalized_force"), builder, T),
            "diagnostics": LogVectorOutput(ctrl.GetOutputPort("diagnostics"), builder, T),
        }
        self.diagram = builder.Build()
        self.diagram.set_name(f"drive_{controller}")
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self._gate_context = self.io.watchdog.GetMyContextFromRoot(self.context)
        self._publisher_context = self.io.command_publisher.GetMyContextFromRoot(self.context)
        self.k = -1
        self.armed = False
        #: The SimulationDiverged that ended a sample, if any.
        self.divergence = None

    @property
    def time(self):
        """The diagram time of the last sample, k T (None before the first)."""
        return None if self.k < 0 else self.k * self.T

    def enabled(self):
        """Whether the gate is open now."""
        return self.io.watchdog.GetOutputPort("enabled").Eval(self._gate_context)[0] >= 0.5

    def sample(self, k=None):
        """Takes the control samples up to t_k = k T (the next one by default; samples
        skipped on the way reuse the status at hand) and publishes the command of the
        last (once armed).

        Args:
            k: the sample to take (> the last one), or None for the next.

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
        if self.armed:
            self.io.command_publisher.ForcedPublish(self._publisher_context)
        return self.armed

    def torque(self):
        """The torque the controller holds now (the last command)."""
        ctx = self.controller.GetMyContextFromRoot(self.context)
        return self.controller.GetOutputPort("generalized_force").Eval(ctx).copy()

    def watchdog_report(self):
        """:meth:`StatusWatchdog.report` now."""
        return self.io.watchdog.report(self._gate_context)

    def logs(self):
        """The logged arrays (``t``, ``q``, ``v`` as received, ``qd``, ``vd``, ``tau``,
        ``s``, ``f_hat``, ``xi``; row k is t_k) of the samples taken, but the last."""
        N = max(self.k - 1, 0)
        return _collect(self.loggers, self.context, N, self.num_joints)


class SimRobotNode:
    """The simulated iiwa alone, in its own diagram (Drake's hardware_sim pattern): the
    scenario's plant, disturbance and faults behind :func:`add_sim_iiwa`, on a DrakeLcm
    whose messages the caller handles.

    Each :meth:`sample` publishes the status at t_k (``ForcedPublish``) and simulates
    [t_k, t_(k+1)) with the command handled so far: called once per period in real time
    with the messages handled just before, the robot applies the command answering the
    status of t_(k-1) over [t_k, t_(k+1)), as a real arm applies the last command at its
    next tick. Zero torque until the first command (plus gravity compensation).

    Args:
        scenario: a :class:`~afsnc_drake.scenario.Scenario` (validated here).
        lcm: the DrakeLcm of the bus.
        gravity_compensation: see :func:`add_sim_iiwa`.
    """

    def __init__(self, scenario, lcm, gravity_compensation=True):
        from .validation import validate_scenario

        validate_scenario(scenario)
        self.scenario = scenario
        self.T = T = checks.period(scenario.control_period, "control_period")
        builder = DiagramBuilder()
        plant, self.scene_graph = add_arm(builder, scenario.plant, scenario.plant.time_step)
        self.plant = plant
        n = self.num_joints = plant.num_velocities()
        dist_diagram, random_sources = make_disturbance(scenario.disturbance, n)
        disturbance = builder.AddSystem(dist_diagram)
        add_external_force(builder, plant, disturbance.get_output_port(), scenario.plant)
        self.robot = add_sim_iiwa(
            builder,
            lcm,
            plant,
            scenario.plant,
            T,
            faults=scenario.faults,
            gravity_compensation=gravity_compensation,
        )
        self.random_sources = random_sources + self.robot.random_sources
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
        plant.SetPositions(plant_context, per_joint(init.q, n, "initial_state.q", low=-np.inf))
        plant.SetVelocities(plant_context, per_joint(init.v, n, "initial_state.v", low=-np.inf))
        apply_masses(plant, plant_context, scenario.plant.masses)
        seed_random_sources(self.diagram, self.context, self.random_sources)
        self._publisher_context = self.robot.status_publisher.GetMyContextFromRoot(self.context)
        self.k = -1

    def sample(self, publish=True):
        """Publishes the status at t_k (:meth:`publish_status`) and simulates one period
        (:meth:`advance`).

        Args:
            publish: False simulates the period without publishing (a status link that
                has gone silent).
        """
        if publish:
            self.publish_status()
        self.advance()

    def publish_status(self):
        """Publishes the status of the current time t_k (initializing at the start)."""
        if self.k < 0:
            self.simulator.Initialize()
            self.k = 0
        self.robot.status_publisher.ForcedPublish(self._publisher_context)

    def advance(self):
        """Simulates [t_k, t_(k+1)) with the newest command handled so far."""
        if self.k < 0:
            self.simulator.Initialize()
            self.k = 0
        self.k += 1
        self.simulator.AdvanceTo(self.k * self.T)

    def state(self):
        """The plant's state [q, v] now."""
        return (
            self.plant.get_state_output_port()
            .Eval(self.plant.GetMyContextFromRoot(self.context))
            .copy()
        )

    def logs(self):
        """The logged arrays (``t``, ``q``, ``v``, ``tau`` = the received command,
        ``tau_applied`` = the driver's actuation, gravity compensation included)."""
        N = max(self.k - 1, 0)
        return _collect(self.loggers, self.context, N, self.num_joints)
