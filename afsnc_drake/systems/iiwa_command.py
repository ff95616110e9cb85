"""What a simulated iiwa does with the torque-only ``lcmt_iiwa_command`` messages it
receives, as drake-iiwa-driver does in ``--torque_only`` mode (docs/HARDWARE.md, "Faults on
the wire"): every message checked (:func:`check_command`), a bad one dropped and counted;
the newest good command applied until it is older than ``command_expire``; then, and
before the first command, the driver's PD hold of the position at that moment
(:class:`IiwaCommandCheck`).

The messages reach :class:`IiwaCommandCheck` as their raw bytes
(:class:`RawLcmSerializer`, for an ``LcmSubscriberSystem``), so that no message, however
malformed, can raise inside Drake's own decoding.
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt
from drake import lcmt_iiwa_command
from pydrake.common.value import AbstractValue, Value
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, EventStatus, LeafSystem
from pydrake.systems.lcm import SerializerInterface

from afsnc_drake.config import checks

#: drake-iiwa-driver's ``--command_expire`` default (s): a torque command older than this
#: (since its receipt) is not applied; the driver holds position instead.
DEFAULT_COMMAND_EXPIRE = 0.05
#: drake-iiwa-driver's PD gains of its torque-only hold (``kTorqueOnlyKp`` / ``Kd``, per
#: joint of the iiwa), N m / rad and N m s / rad.
DRIVER_HOLD_KP = (1000.0, 1000.0, 1000.0, 500.0, 500.0, 500.0, 500.0)
DRIVER_HOLD_KD = (50.0, 50.0, 50.0, 50.0, 35.0, 35.0, 35.0)
#: What a sim-robot does when no fresh command is at hand.
EXPIRE_ACTIONS = ("hold", "zero")
#: The ticks' update comes this many periods after each t_k.
TICK_OFFSET = 1e-6
#: Why a command is dropped, in the order of :attr:`IiwaCommandCheck.report`.
DROP_REASONS = ("undecodable", "num_torques", "num_joints", "nonfinite")


@dataclasses.dataclass(frozen=True)
class RawMessage:
    """The newest message's bytes and how many messages the subscriber has stored."""

    count: int = 0
    data: bytes = b""


class RawLcmSerializer(SerializerInterface):
    """An LCM serializer that stores the raw bytes (a :class:`RawMessage`, counted), for an
    ``LcmSubscriberSystem`` whose messages are checked by the system reading them."""

    def CreateDefaultValue(self) -> AbstractValue:  # noqa: N802 (Drake's name)
        return Value[object](RawMessage())

    def Deserialize(self, message_bytes: bytes, abstract_value: AbstractValue) -> None:  # noqa: N802
        # (Any: the stubs say get_value returns None)
        previous: typing.Any = typing.cast(typing.Any, abstract_value).get_value()
        abstract_value.set_value(RawMessage(previous.count + 1, bytes(message_bytes)))

    def Serialize(self, abstract_value: AbstractValue) -> bytes:  # noqa: N802
        value: typing.Any = typing.cast(typing.Any, abstract_value).get_value()
        return bytes(value.data)


def check_command(data: bytes, num_joints: int) -> tuple[typing.Optional[np.ndarray], str]:
    """A torque-only ``lcmt_iiwa_command`` checked, from its bytes.

    Accepted: bytes that decode as ``lcmt_iiwa_command`` and are exactly its encoding (no
    trailing bytes), ``num_torques`` equal to n, ``num_joints`` 0 (torque only, as
    ``drive`` and drake-iiwa-driver's torque-only mode use it) or n, and finite torques.
    ``utime`` is not checked (drake-iiwa-driver does not; ``drive``'s final zero commands
    carry utime 0).

    Args:
        data: the message's bytes.
        num_joints: n.

    Returns:
        (torque, "") for a good command; (None, reason) with a reason of
        :data:`DROP_REASONS` for a bad one.
    """
    try:
        msg = lcmt_iiwa_command.decode(data)
        exact = len(msg.encode()) == len(data)
    except Exception:  # anything from the wire: struct.error, ValueError, OverflowError, ...
        return None, "undecodable"
    if not exact:
        return None, "undecodable"
    if msg.num_torques != num_joints:
        return None, "num_torques"
    if msg.num_joints not in (0, num_joints):
        return None, "num_joints"
    torque = np.asarray(msg.joint_torque, dtype=float)
    if not np.all(np.isfinite(torque)):
        return None, "nonfinite"
    return torque, ""


def hold_spectral_radius(
    mass_matrix: npt.ArrayLike, period: float, kp: npt.ArrayLike, kd: npt.ArrayLike
) -> float:
    """The spectral radius of the PD hold ``tau = -kp (q - q_hold) - kd v`` held over ticks
    of ``period`` on the arm linearized at a pose, ``M dv/dt = tau`` (gravity compensated),
    stepped as v+ = v + T M^-1 tau, q+ = q + T v+; below 1 the hold converges."""
    m = np.asarray(mass_matrix, dtype=float)
    n, T = m.shape[0], float(period)
    minv = np.linalg.inv(m)
    kp_m, kd_m = minv @ np.diag(np.asarray(kp, float)), minv @ np.diag(np.asarray(kd, float))
    eye = np.eye(n)
    # [q, v]+ = A [q, v]
    dv = np.hstack([-T * kp_m, eye - T * kd_m])
    dq = np.hstack([eye, np.zeros((n, n))]) + T * dv
    return float(np.max(np.abs(np.linalg.eigvals(np.vstack([dq, dv])))))


def sampled_hold_gains(
    mass_matrix: npt.ArrayLike, period: float, kp: npt.ArrayLike, kd: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """The PD hold gains a simulated arm can take at its tick: joint i's ``kp``, ``kd``
    scaled by s_i = min(1, m_i / (kd_i T)), m_i = 1 / (M^-1)_ii (joint i's inertia with the
    others free), then all by 0.8 until the hold's spectral radius
    (:func:`hold_spectral_radius`) is below 0.99.

    drake-iiwa-driver's gains are for the real arm, whose joints carry the motors'
    reflected rotor inertia, and for its 1 ms FRI tick; the URDF's joints carry none
    (joint 7's M_77 is 2.8e-4 kg m²), and a PD law held over a 5 ms tick with kd T / m
    above 2 diverges (the damping alone multiplies the velocity by 1 - kd T / m each tick).

    Args:
        mass_matrix: M (n x n, kg m²) at the hold pose.
        period: the tick T (s).
        kp: position gains (N m / rad).
        kd: velocity gains (N m s / rad).

    Returns:
        (kp, kd) scaled.
    """
    m = np.asarray(mass_matrix, dtype=float)
    kp, kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    inertia = 1.0 / np.diag(np.linalg.inv(m))
    scale = np.minimum(1.0, inertia / (kd * float(period)))
    kp, kd = kp * scale, kd * scale
    for _ in range(100):
        if hold_spectral_radius(m, period, kp, kd) < 0.99:
            break
        kp, kd = 0.8 * kp, 0.8 * kd
    return kp, kd


class IiwaCommandCheck(LeafSystem):
    """The torque a torque-only iiwa applies from its command messages, updated every tick T
    as drake-iiwa-driver does at each FRI tick.

    At each tick: if a new message has arrived (the raw-bytes subscriber's count moved), it
    is checked (:func:`check_command`): a good one becomes the command, received now; a
    bad one is dropped and counted by reason. (A good message delivered between ticks acts
    from its delivery, as Drake's ``IiwaCommandReceiver`` passes it through: the torque
    output reads it directly; the next tick records it.) A command is applied while it is at most
    ``command_expire`` old (since its receipt, on this system's clock). Before the first
    command, and from the tick a command expires until a fresh one arrives, the robot
    holds: ``action`` ``hold`` applies the driver's PD hold of the position it had at that
    moment, ``-kp (q - q_hold) - kd v`` (at the start: q(0)); ``zero`` applies zero torque.
    (Only the newest message between two ticks is seen: the subscriber keeps one.)

    Ports:
        inputs: ``message`` (abstract :class:`RawMessage`, an ``LcmSubscriberSystem`` with
            :class:`RawLcmSerializer`); ``state`` (2n): the arm's [q, v]; ``clock`` (1,
            optional): the time (s) commands are received and expire by (``sim-robot``:
            its wall clock, as drake-iiwa-driver's; unconnected: the context's time).
        outputs: ``torque`` (n): the torque applied over the tick. ``report``
            (:data:`REPORT_SIZE`): [messages checked, commands accepted, dropped per
            reason of :data:`DROP_REASONS` (4), times a command expired, holding (0/1),
            time of the last good command (NaN before the first)].

    Args:
        num_joints: n.
        period: the tick T (s).
        command_expire: the command's lifetime (s, > 0).
        action: one of :data:`EXPIRE_ACTIONS`.
        kp: per-joint hold gains (``hold`` only).
        kd: per-joint hold gains (``hold`` only).
    """

    CHECKED, ACCEPTED = 0, 1
    DROPPED = 2  # .. 2 + len(DROP_REASONS) - 1
    EXPIRED = DROPPED + len(DROP_REASONS)
    HOLDING = EXPIRED + 1
    RECEIPT = HOLDING + 1
    REPORT_SIZE = RECEIPT + 1

    def __init__(
        self,
        num_joints: int,
        period: float,
        command_expire: float = DEFAULT_COMMAND_EXPIRE,
        action: str = "hold",
        kp: typing.Optional[npt.ArrayLike] = None,
        kd: typing.Optional[npt.ArrayLike] = None,
    ) -> None:
        super().__init__()
        n = self._n = int(num_joints)
        self._T = checks.period(period, "period")
        self._expire = checks.number(command_expire, "command_expire", low=0.0, low_open=True)
        self._action = checks.choice(action, "action", EXPIRE_ACTIONS)
        zeros = np.zeros(n)
        self._kp = zeros if kp is None else np.broadcast_to(np.asarray(kp, float), (n,)).copy()
        self._kd = zeros if kd is None else np.broadcast_to(np.asarray(kd, float), (n,)).copy()
        self._message = self.DeclareAbstractInputPort("message", Value[object](RawMessage()))
        self._state_in = self.DeclareVectorInputPort("state", 2 * n)
        self._clock = self.DeclareVectorInputPort("clock", 1)
        # state: [torque (n), q_hold (n), last count, report (REPORT_SIZE)]
        self._COUNT = 2 * n
        self._REPORT = 2 * n + 1
        initial: typing.Any = np.zeros(2 * n + 1 + self.REPORT_SIZE)
        initial[self._REPORT + self.HOLDING] = 1.0
        initial[self._REPORT + self.RECEIPT] = np.nan
        self._xd: typing.Any = self.DeclareDiscreteState(BasicVector(initial))
        # Just after each tick t_k (by TICK_OFFSET periods), so that a message delivered at
        # t_k (handled between the ticks, its subscriber updated at t_k) is seen by the
        # tick that applies it.
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, TICK_OFFSET * self._T, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclareVectorOutputPort(
            "torque",
            n,
            self._calc_torque,
            prerequisites_of_calc={
                self.discrete_state_ticket(self._xd),
                self._message.ticket(),
            },
        )
        self.DeclareVectorOutputPort(
            "report",
            self.REPORT_SIZE,
            self._calc_report,
            prerequisites_of_calc={self.discrete_state_ticket(self._xd)},
        )

    @property
    def command_expire(self) -> float:
        """The command's lifetime (s)."""
        return self._expire

    def _calc_torque(self, context: Context, out: typing.Any) -> None:
        # A message newer than the last tick's (delivered since, at this instant) acts at
        # once, as the driver applies the newest command at its next tick: the tick's
        # update records it at the next tick.
        x: typing.Any = context.get_discrete_state(self._xd).value()
        message = typing.cast(RawMessage, self._message.Eval(context))
        if message.count != x[self._COUNT]:
            torque, _ = check_command(message.data, self._n)
            if torque is not None:
                out.SetFromVector(torque)
                return
        out.SetFromVector(x[: self._n])

    def _calc_report(self, context: Context, out: typing.Any) -> None:
        x: typing.Any = context.get_discrete_state(self._xd).value()
        out.SetFromVector(x[self._REPORT :])

    def _initialize(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        x: typing.Any = np.array(context.get_discrete_state(self._xd).value())
        state: typing.Any = self._state_in.Eval(context)
        x[self._n : 2 * self._n] = state[: self._n]  # hold q(0)
        # (the message count stays 0: a message delivered before the start is new)
        discrete_state.set_value(self._xd, x)
        return EventStatus.Succeeded()

    def _update(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        n = self._n
        t = (
            float(typing.cast(typing.Any, self._clock.Eval(context))[0])
            if self._clock.HasValue(context)
            else context.get_time()
        )
        x: typing.Any = np.array(context.get_discrete_state(self._xd).value())
        report = x[self._REPORT :]  # (a view: written through)
        message = typing.cast(RawMessage, self._message.Eval(context))
        if message.count != x[self._COUNT]:
            x[self._COUNT] = message.count
            report[self.CHECKED] += 1
            torque, reason = check_command(message.data, n)
            if torque is None:
                report[self.DROPPED + DROP_REASONS.index(reason)] += 1
            else:
                report[self.ACCEPTED] += 1
                report[self.RECEIPT] = t
                report[self.HOLDING] = 0.0
                x[:n] = torque
        state: typing.Any = self._state_in.Eval(context)
        q, v = state[:n], state[n:]
        receipt = report[self.RECEIPT]
        if not report[self.HOLDING] and t - receipt > self._expire + 1e-9:
            report[self.HOLDING] = 1.0
            report[self.EXPIRED] += 1
            x[n : 2 * n] = q  # hold where the arm is now, as the driver does
        if report[self.HOLDING]:
            if self._action == "hold":
                x[:n] = -self._kp * (q - x[n : 2 * n]) - self._kd * v
            else:
                x[:n] = 0.0
        discrete_state.set_value(self._xd, x)
        return EventStatus.Succeeded()

    def report(self, context: Context) -> dict[str, typing.Any]:
        """The report in ``context`` (this system's) as a dict: ``checked``,
        ``accepted``, ``dropped`` (reason -> count), ``expired``, ``holding``,
        ``last_command_time``."""
        values: typing.Any = context.get_discrete_state(self._xd).value()
        r = np.asarray(values[self._REPORT :])
        receipt = float(r[self.RECEIPT])
        return {
            "checked": int(r[self.CHECKED]),
            "accepted": int(r[self.ACCEPTED]),
            "dropped": {reason: int(r[self.DROPPED + i]) for i, reason in enumerate(DROP_REASONS)},
            "expired": int(r[self.EXPIRED]),
            "holding": bool(r[self.HOLDING]),
            "last_command_time": None if np.isnan(receipt) else receipt,
        }
