"""A fault-injection fake robot for ``drive`` (docs/HARDWARE.md, "Faults on the wire"): a
Python publisher of hand-made ``lcmt_iiwa_status`` bytes, good or corrupted, on the bus
``drive`` listens to. It is a ``pump`` for :func:`afsnc_drake.hardware.drive.drive` that
runs the robot on the wall clock, as a real one: tick k is due k periods after the first
call, its status (utime advancing 5 ms: the arm at rest at ``q``) and whatever the script
adds at that tick are published when a call finds it due (every tick due, in order: a
drive held up finds them queued, as in a socket), then the bus is handled.

A script maps a tick to what is sent at it (:data:`FAULTS`); ``tick`` counts the robot's
statuses from 0.
"""

import math
import time
import typing

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status

_FIELDS = (
    "joint_position_commanded",
    "joint_position_ipo",
    "joint_torque_measured",
    "joint_torque_commanded",
    "joint_torque_external",
)


def status_message(utime: int, q: typing.Sequence[float], v=None, n=None) -> lcmt_iiwa_status:
    """A well-formed status of ``n`` joints (default len(q)) at rest (or at ``v``)."""
    n = len(q) if n is None else n
    msg = lcmt_iiwa_status()
    msg.utime = int(utime)
    msg.num_joints = n
    msg.joint_position_measured = [float(x) for x in list(q)[:n]] + [0.0] * max(0, n - len(q))
    msg.joint_velocity_estimated = [0.0] * n if v is None else [float(x) for x in v]
    for name in _FIELDS:
        setattr(msg, name, [0.0] * n)
    return msg


def status_bytes(utime, q, v=None, n=None) -> bytes:
    """The encoded :func:`status_message`."""
    return status_message(utime, q, v, n).encode()


class FakeRobot:
    """The pump (module docstring).

    Args:
        lcm: the DrakeLcm drive uses (``memq://``).
        q: the arm's positions (rad), reported at every tick.
        script: ``{tick: fault}`` with a fault from :data:`FAULTS` (a name, or a callable
            ``(robot, tick) -> list of bytes`` sent instead of the good status).
        period_us: the status period on the robot's clock (us).
        stop_at: from this tick on nothing is sent (the robot is gone).
        stop_after_commands: nothing is sent once this many commands have come.
        utime0: the robot's clock at tick 0 (us).

    A call waits (at most ``timeout_millis``) for the next tick when none is due.
    """

    def __init__(
        self,
        lcm,
        q,
        script: typing.Optional[dict] = None,
        period_us: int = 5000,
        stop_at: typing.Optional[int] = None,
        utime0: int = 0,
        stop_after_commands: typing.Optional[int] = None,
    ) -> None:
        self.lcm = lcm
        self.q = [float(x) for x in q]
        self.script = dict(script or {})
        self.period = int(period_us)
        self.stop_at = stop_at
        self.stop_after_commands = stop_after_commands
        self.tick = 0
        self.utime_offset = int(utime0)
        self.commands: list[lcmt_iiwa_command] = []
        self._wall0: typing.Optional[float] = None
        lcm.Subscribe(
            "IIWA_COMMAND", lambda data: self.commands.append(lcmt_iiwa_command.decode(data))
        )

    def good(self, tick: int) -> bytes:
        """The well-formed status of ``tick``."""
        return status_bytes(tick * self.period + self.utime_offset, self.q)

    def __call__(self, timeout_millis: int) -> int:
        now = time.perf_counter()
        if self._wall0 is None:  # the tick due now (ticks before it were sent by hand)
            self._wall0 = now - self.tick * self.period * 1e-6
        due = self._wall0 + self.tick * self.period * 1e-6
        if due > now:
            time.sleep(min(due - now, max(timeout_millis, 0) * 1e-3))
        while self._wall0 + self.tick * self.period * 1e-6 <= time.perf_counter():
            self._send(self.tick)
            self.tick += 1
        return self.lcm.HandleSubscriptions(0)

    def _send(self, k: int) -> None:
        if self.stop_after_commands is not None and len(self.commands) >= self.stop_after_commands:
            return
        if self.stop_at is None or k < self.stop_at:
            fault = self.script.get(k)
            if fault is None:
                sent = [self.good(k)]
            elif callable(fault):
                sent = fault(self, k)
            else:
                sent = FAULTS[fault](self, k)
            for data in sent:
                self.lcm.Publish("IIWA_STATUS", data)


def _nan_at(field: str) -> typing.Callable:
    def make(robot: FakeRobot, k: int) -> list[bytes]:
        msg = status_message(k * robot.period + robot.utime_offset, robot.q)
        values = list(getattr(msg, field))
        values[2] = math.nan
        setattr(msg, field, values)
        return [msg.encode()]

    return make


def _restart(robot: FakeRobot, k: int) -> list[bytes]:
    robot.utime_offset -= 500_000  # the robot's clock goes back 0.5 s, for good
    return [robot.good(k)]


def _far_future_for_good(robot: FakeRobot, k: int) -> list[bytes]:
    robot.utime_offset += 10**12
    return [robot.good(k)]


def _second_drive(robot: FakeRobot, k: int) -> list[bytes]:
    cmd = lcmt_iiwa_command()
    cmd.utime, cmd.num_joints, cmd.joint_position = k * robot.period, 0, []
    cmd.num_torques, cmd.joint_torque = len(robot.q), [1.0] * len(robot.q)
    robot.lcm.Publish("IIWA_COMMAND", cmd.encode())
    return [robot.good(k)]


def _overspeed(robot: FakeRobot, k: int) -> list[bytes]:
    v = np.zeros(len(robot.q))
    v[3] = 2.0  # joint 4's limit is 1.309 rad/s
    return [status_bytes(k * robot.period + robot.utime_offset, robot.q, v)]


def _runaway(robot: FakeRobot, k: int) -> list[bytes]:
    v = np.zeros(len(robot.q))
    v[5] = 1500.0  # beyond the divergence limit (1000 rad/s)
    return [status_bytes(k * robot.period + robot.utime_offset, robot.q, v)]


#: Named faults: each returns the bytes sent at its tick instead of the good status.
FAULTS: dict[str, typing.Callable[[FakeRobot, int], list[bytes]]] = {
    "random_bytes": lambda r, k: [np.random.default_rng(k).bytes(317)],
    "truncated": lambda r, k: [r.good(k)[:100]],
    "two_joints": lambda r, k: [status_bytes(k * r.period + r.utime_offset, r.q, n=2)],
    "nan_position": _nan_at("joint_position_measured"),
    "nan_velocity": _nan_at("joint_velocity_estimated"),
    "duplicate": lambda r, k: [r.good(k), r.good(k)],
    "out_of_order": lambda r, k: [r.good(k), r.good(k - 2)],
    "far_future_once": lambda r, k: [status_bytes(k * r.period + 10**12, r.q)],
    "far_future": _far_future_for_good,
    "restart": _restart,
    "second_drive": _second_drive,
    "overspeed": _overspeed,
    "runaway": _runaway,
}
