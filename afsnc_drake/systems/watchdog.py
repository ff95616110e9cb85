"""The start-up gate and the watchdog of the real-robot path (THEORY.md section 11,
docs/HARDWARE.md): which iiwa status messages count, and the system that enables the
controller once statuses arrive and disables it when they stop.
"""

import math
import sys
import typing

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector,
    Context,
    EventStatus,
    LeafSystem,
)

from afsnc_drake.config import checks
from afsnc_drake.errors import ConfigError


# --- the start-up gate and the watchdog ---------------------------------------------------
class StatusMessage(lcmt_iiwa_status):
    """``lcmt_iiwa_status`` with a fast copy, for the gate's subscriber.

    Drake copies an abstract value (``copy.deepcopy`` for a Python object) every time an
    output holding it is recomputed: the generated message's deepcopy walks every float
    of its eight lists (0.6 ms here, three times a sample in ``drive``, more than the
    rest of a sample). This one copies its lists at once (the same values: a copy, not
    a conversion).
    """

    __slots__: list[str] = []

    def __deepcopy__(self, memo: dict) -> "StatusMessage":
        out = StatusMessage()
        for name in lcmt_iiwa_status.__slots__:
            value = getattr(self, name)
            setattr(out, name, list(value) if isinstance(value, list) else value)
        return out

    @staticmethod
    def decode(data: bytes) -> "StatusMessage":
        """Decodes like ``lcmt_iiwa_status.decode``, into a StatusMessage."""
        msg = lcmt_iiwa_status.decode(data)
        out = StatusMessage()
        for name in lcmt_iiwa_status.__slots__:
            setattr(out, name, getattr(msg, name))
        return out


def status_is_valid(message: lcmt_iiwa_status, num_joints: int) -> bool:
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
    the first new message on (plus ``start_delay``). The watchdog is armed once the gate
    has opened; from then on it *trips*, for good, when the newest status is older than
    ``watchdog`` seconds on both clocks: on the local clock (the time since it arrived)
    and on the robot's (the time its ``utime`` stands for, counted from the first new
    message, against the local time now). A controller that was itself held up and then
    finds fresh status waiting (the local gap is long, the status is new on the robot's
    clock) is not tripped; a robot that stops, or whose clock stalls, is. The controller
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

    COUNT, INVALID, FIRST, LAST, TRIPPED, TRIP_TIME, LAST_UTIME, FIRST_UTIME = range(8)

    def __init__(
        self,
        num_joints: int,
        control_period: float,
        watchdog: float,
        start_delay: float = 0.0,
        on_trip: typing.Optional[typing.Callable[[float, float], object]] = None,
    ) -> None:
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
        # (Any: the stubs take only an ndarray for the vector and an int for this index)
        initial: typing.Any = [0.0, 0.0, nan, nan, 0.0, nan, nan, nan]
        self._group: typing.Any = self.DeclareDiscreteState(BasicVector(initial))
        self._in = self.DeclareAbstractInputPort(
            "lcmt_iiwa_status", AbstractValue.Make(lcmt_iiwa_status())
        )
        self.DeclareVectorOutputPort("enabled", 1, self._calc_enabled)
        self.DeclareVectorOutputPort("report", 6, self._calc_report)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, self._update)
        self.set_name("status_watchdog")

    @property
    def watchdog(self) -> float:
        """The watchdog time (s)."""
        return self._watchdog

    def _current(self, context: Context) -> np.ndarray:
        """The state as it would be after an update at the context's time."""
        x: typing.Any = context.get_discrete_state(self._group).value().copy()
        t = context.get_time()
        msg: typing.Any = self._in.Eval(context)  # (Any: the stubs' Eval returns object)
        if msg.num_joints != 0:  # a message has been delivered
            if status_is_valid(msg, self._n):
                if float(msg.utime) != x[self.LAST_UTIME]:
                    x[self.COUNT] += 1
                    x[self.LAST_UTIME] = float(msg.utime)
                    x[self.LAST] = t
                    if math.isnan(x[self.FIRST]):
                        x[self.FIRST] = t
                        x[self.FIRST_UTIME] = float(msg.utime)
            elif float(msg.utime) != x[self.LAST_UTIME]:
                x[self.INVALID] += 1
                x[self.LAST_UTIME] = float(msg.utime)
        if x[self.COUNT] > 0 and not x[self.TRIPPED] and self._gate_opened(x, t):
            local_gap = t - x[self.LAST]
            robot_age = t - (x[self.FIRST] + 1e-6 * (x[self.LAST_UTIME] - x[self.FIRST_UTIME]))
            # (a relative tolerance: 0.065 - 0.045 is 0.020000000000000004 in binary)
            if min(local_gap, robot_age) > self._limit:
                x[self.TRIPPED] = 1.0
                x[self.TRIP_TIME] = t
        return x

    def _gate_opened(self, x: np.ndarray, t: float) -> bool:
        return t - x[self.FIRST] >= self._start_delay * (1.0 - 1e-6)

    # The outputs and discrete values of the callbacks are Any: pydrake's stubs spell the
    # arrays their methods take as ndarray[float64[m, 1]], which numpy's arrays do not match.
    def _calc_enabled(self, context: Context, output: typing.Any) -> None:
        x = self._current(context)
        on = x[self.COUNT] > 0 and not x[self.TRIPPED] and self._gate_opened(x, context.get_time())
        output.SetAtIndex(0, 1.0 if on else 0.0)

    def _calc_report(self, context: Context, output: typing.Any) -> None:
        output.SetFromVector(self._current(context)[:6])

    def _update(self, context: Context, discrete_state: typing.Any) -> EventStatus:
        # Idempotent (a message is counted once, by its utime), so the periodic update at
        # the start time may repeat the initialization update.
        t = context.get_time()
        old = context.get_discrete_state(self._group).value()
        x = self._current(context)
        if x[self.TRIPPED] and not old[self.TRIPPED]:
            self._on_trip(t, t - x[self.LAST])
        discrete_state.get_mutable_vector(self._group).SetFromVector(x)
        return EventStatus.Succeeded()

    def report(self, context: Context) -> dict[str, typing.Any]:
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


def _print_trip(t: float, gap: float) -> None:
    print(
        f"afsnc-drake: watchdog: no status message for {gap:.3f} s at t = {t:.3f} s: "
        "zero torque, adaptation frozen",
        file=sys.stderr,
        flush=True,
    )
