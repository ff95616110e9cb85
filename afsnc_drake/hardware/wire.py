"""What ``drive`` accepts from the wire (docs/HARDWARE.md, "Faults on the wire"): every
IIWA_STATUS is checked before anything of it reaches the controller's diagram, and every
IIWA_COMMAND on the bus is matched against the ones ``drive`` sent.

:class:`StatusCheck` drops, and counts by reason (:data:`DROP_REASONS`), a status that is
undecodable (not an ``lcmt_iiwa_status``), truncated, of the wrong size, non-finite (a
position or a velocity), not ready (``utime < 0``: drake-iiwa-driver's clock sync),
a duplicate (the last accepted ``utime`` again), out of order (older than the last
accepted, by at most ``reorder_window``), from a restarted robot (older by more) or far in
the future (newer by more than ``future_window``). Nothing dropped feeds the watchdog: a
robot that sends only such messages is silent, and the watchdog trips.

:class:`CommandWatch` sees a second controller on the bus: a command that ``drive`` did not
send (or one more copy of a command than it sent).
"""

import collections
import typing

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status

#: Why a status is dropped, in the order they are checked.
DROP_REASONS = (
    "undecodable",
    "truncated",
    "wrong_size",
    "non_finite",
    "not_ready",
    "duplicate",
    "out_of_order",
    "restarted",
    "far_future",
)


def _fingerprint(lcm_type: typing.Any) -> bytes:
    """The 8 bytes an encoded message of ``lcm_type`` starts with."""
    return lcm_type._get_packed_fingerprint()


class StatusCheck:
    """The checks of every IIWA_STATUS (module docstring), with the counts.

    Args:
        num_joints: n.
        control_period: T (s).
        reorder_window: how far back (s) a status may be and count as out of order
            rather than as a restarted robot (the watchdog time).
        future_window: how far ahead (s) of the last accepted status a new one may be.
    """

    def __init__(
        self,
        num_joints: int,
        control_period: float,
        reorder_window: float,
        future_window: float = 1.0,
    ) -> None:
        self._n = int(num_joints)
        self._T = float(control_period)
        self._back_us = float(reorder_window) * 1e6
        self._ahead_us = float(future_window) * 1e6
        self._fingerprint = _fingerprint(lcmt_iiwa_status)
        self.counts: dict[str, int] = {r: 0 for r in DROP_REASONS}
        self.accepted = 0
        self.last_utime: typing.Optional[int] = None
        #: The first drop of each reason: ``{reason: detail}``.
        self.first: dict[str, str] = {}
        #: Set at the first status of a restarted robot: ``(last accepted, new utime)``.
        self.restart: typing.Optional[tuple[int, int]] = None

    @property
    def dropped(self) -> int:
        """Statuses dropped so far."""
        return sum(self.counts.values())

    def _drop(self, reason: str, detail: str) -> None:
        self.counts[reason] += 1
        self.first.setdefault(reason, detail)

    def check(self, data: bytes) -> typing.Optional[lcmt_iiwa_status]:
        """The decoded status if it passes every check, else None (counted).

        Args:
            data: the bytes received on IIWA_STATUS.
        """
        data = bytes(data)
        if len(data) < 8 or data[:8] != self._fingerprint:
            self._drop("undecodable", f"{len(data)} bytes, not an lcmt_iiwa_status")
            return None
        try:
            msg = lcmt_iiwa_status.decode(data)
        except Exception as exc:  # (struct.error, ValueError, MemoryError ...)
            self._drop("truncated", f"{len(data)} bytes: {exc}")
            return None
        n = self._n
        fields = (
            msg.joint_position_measured,
            msg.joint_velocity_estimated,
            msg.joint_position_commanded,
            msg.joint_torque_measured,
            msg.joint_torque_commanded,
        )
        if msg.num_joints != n or any(len(f) != n for f in fields):
            self._drop("wrong_size", f"{msg.num_joints} joints, expected {n}")
            return None
        if len(msg.encode()) != len(data):
            self._drop("wrong_size", f"{len(data)} bytes, {len(msg.encode())} expected")
            return None
        if not (
            np.all(np.isfinite(msg.joint_position_measured))
            and np.all(np.isfinite(msg.joint_velocity_estimated))
        ):
            self._drop("non_finite", f"utime {msg.utime}: non-finite position or velocity")
            return None
        u = int(msg.utime)
        if u < 0:
            self._drop("not_ready", f"utime {u}")
            return None
        last = self.last_utime
        if last is not None:
            if u == last:
                self._drop("duplicate", f"utime {u} again")
                return None
            if u < last:
                if last - u <= self._back_us:
                    self._drop("out_of_order", f"utime {u} after {last}")
                else:
                    if self.restart is None:
                        self.restart = (last, u)
                    self._drop("restarted", f"utime {u} after {last}")
                return None
            if u - last > self._ahead_us:
                self._drop("far_future", f"utime {u} after {last}")
                return None
        self.last_utime = u
        self.accepted += 1
        return msg

    def report(self) -> dict[str, typing.Any]:
        """For metrics.json: ``accepted``, ``dropped``, per-reason ``counts``, the first
        drop of each reason, and the robot restart if one was seen."""
        return {
            "accepted": self.accepted,
            "dropped": self.dropped,
            "counts": dict(self.counts),
            "first": dict(self.first),
            "robot_restart": None
            if self.restart is None
            else {"last_utime": self.restart[0], "new_utime": self.restart[1]},
        }


def command_key(torque: typing.Iterable[float]) -> tuple:
    """What identifies a command: its torques (the utime is the sender's clock, which a
    second controller may share)."""
    return tuple(float(x) for x in torque)


class CommandWatch:
    """Matches every IIWA_COMMAND on the bus against the commands sent here
    (:meth:`sent`): one that was not sent, or one copy too many, is another controller's.

    Args:
        lcm: the DrakeLcm of the bus (its own messages come back to it, as with
            ``udpm://`` and ``memq://``).
    """

    def __init__(self, lcm: typing.Any) -> None:
        self._pending: collections.Counter = collections.Counter()
        self.foreign = 0
        self.first_foreign: typing.Optional[str] = None
        lcm.Subscribe("IIWA_COMMAND", self._handle)

    def sent(self, torque: typing.Iterable[float]) -> None:
        """Records a command published here (before its copy comes back)."""
        self._pending[command_key(torque)] += 1
        if len(self._pending) > 4096:  # (never heard back: e.g. a bus without loopback)
            self._pending = collections.Counter(dict(list(self._pending.items())[-1024:]))

    def _handle(self, data: bytes) -> None:
        try:
            key = command_key(lcmt_iiwa_command.decode(bytes(data)).joint_torque)
        except Exception:
            key = None
        if key is not None and self._pending[key] > 0:
            self._pending[key] -= 1
            if self._pending[key] == 0:
                del self._pending[key]
            return
        self.foreign += 1
        if self.first_foreign is None:
            self.first_foreign = (
                "an undecodable command"
                if key is None
                else "a command of " + " / ".join(f"{x:.3g}" for x in key) + " N m"
            )
