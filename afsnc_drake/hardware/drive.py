"""``drive``: the controller alone, in real time, against a robot on an LCM bus
(drake-iiwa-driver in torque-only mode, or ``sim-robot``; docs/HARDWARE.md).

Nothing from the wire is trusted: every IIWA_STATUS is checked
(:class:`~afsnc_drake.hardware.wire.StatusCheck`) and only the accepted ones are forwarded,
onto an in-process bus, to the controller's diagram; every IIWA_COMMAND on the bus is
matched against ours (:class:`~afsnc_drake.hardware.wire.CommandWatch`).

Phases: (1) wait for a valid status, then drop the backlog the socket holds (the first
status read can be stale: a robot that started before ``drive`` fills the socket while
``drive`` builds its diagram); (2) the start guard: ``start_guard`` seconds of the robot's
clock of valid status, nothing sent, the arm within its limits; (3) control: the
diagram's clock starts (t = 0) at the status that opens the gate, so the reference and
its soft start begin there. Control sample k (t_k = k T) is taken as soon as a status
stamped ``utime >= utime_0 + (k - 0.1) T`` arrives (a faster stream is subsampled), its
command published at once; if none arrives within half a period after it was due, the
sample is taken with the status at hand (the local clock moves on and the watchdog sees
the silence).

Every ending (the duration, the watchdog, the safety supervisor, a divergence, a second
controller on the bus, a signal, an internal error) publishes zero torque and returns a
:class:`DriveResult` with what was seen and the reason (:data:`EXIT_STATUS`).
"""

import dataclasses
import math
import os
import signal
import sys
import time
import typing
from collections.abc import Callable

import numpy as np
from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import Scenario
from afsnc_drake.core.metrics import compute_metrics
from afsnc_drake.errors import SimulationDiverged
from afsnc_drake.hardware.nodes import ControllerNode
from afsnc_drake.hardware.programs import (
    format_quantiles,
    gc_paused,
    say,
    stop_on_signals,
    timing_summary,
    zero_torque_command,
)
from afsnc_drake.hardware.wire import CommandWatch, StatusCheck
from afsnc_drake.loop.lcm_link import COMMAND_CHANNEL, STATUS_CHANNEL
from afsnc_drake.systems.safety import limit_violation

#: A status triggers sample k when stamped at least utime_0 + (k - this) T.
TRIGGER_TOLERANCE = 0.1
#: A sample is taken without its status this many periods after it was due.
STATUS_GRACE_PERIODS = 0.5
#: At most this many samples of statuses that came while drive was held up are replayed.
MAX_CATCH_UP = 2
#: The exit status of ``afsnc-drake drive`` for each ending.
EXIT_STATUS = {
    "done": 0,
    "error": 1,
    "diverged": 3,
    "watchdog": 4,
    "safety_stop": 5,
    "second_drive": 6,
    "signal": 130,
    "stopped": 130,
}


class StatusLink:
    """drive's own subscription to IIWA_STATUS: every message checked
    (:class:`~afsnc_drake.hardware.wire.StatusCheck`), the newest accepted one kept with
    its arrival time (``time.perf_counter``) and bytes.

    Args:
        lcm: the DrakeLcm of the bus.
        check: the StatusCheck.
        pump: ``pump(timeout_millis)``, what handles the bus's messages.
    """

    def __init__(self, lcm: typing.Any, check: StatusCheck, pump: Callable[[int], object]) -> None:
        self.check = check
        self._pump = pump
        self.msg: typing.Any = None
        self.data = b""
        self.arrival: typing.Optional[float] = None
        self.pending = False
        #: (utime, bytes) of the accepted statuses since the last :meth:`take_backlog`.
        self.backlog: list[tuple[int, bytes]] = []
        lcm.Subscribe(STATUS_CHANNEL, self._handle)

    @property
    def utime(self) -> typing.Optional[int]:
        """The newest accepted status's utime."""
        return None if self.msg is None else int(self.msg.utime)

    def _handle(self, data: bytes) -> None:
        now = time.perf_counter()
        msg = self.check.check(data)
        if msg is None:
            return
        self.msg, self.data, self.arrival, self.pending = msg, bytes(data), now, True
        self.backlog.append((int(msg.utime), self.data))
        del self.backlog[:-64]

    def take_backlog(self) -> list[tuple[int, bytes]]:
        """The accepted statuses since the last call, oldest first (and forgets them)."""
        out, self.backlog = self.backlog, []
        return out

    def pump(self, timeout: float) -> None:
        """Handles the messages that arrive within ``timeout`` seconds (at most one wait)."""
        self._pump(max(0, int(math.ceil(timeout * 1e3))))

    def drain(self) -> None:
        """Handles the messages waiting now, without waiting (``HandleSubscriptions(0)``
        handles every queued message; the newest accepted one is kept)."""
        self._pump(0)

    def wait(
        self,
        until_utime: typing.Optional[float],
        deadline: float,
        step: float,
        check: typing.Optional[Callable[[], None]] = None,
    ) -> bool:
        """Handles messages until a new accepted status stamped at least ``until_utime``
        (None: any) is pending, or the wall clock reaches ``deadline``; each wait at most
        ``step`` seconds, ``check()`` called between them (it raises to stop).

        Returns:
            True when such a status is pending.
        """

        def arrived() -> bool:
            utime = self.utime
            return self.pending and (
                until_utime is None or (utime is not None and utime >= until_utime)
            )

        while not arrived():
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                # A last look at what is already waiting (drive itself may have been held
                # up past the deadline while the statuses queued).
                self.drain()
                return arrived()
            if check is not None:
                check()
            self.pump(min(remaining, step))
        return True


class FeltTorque:
    """Which command the robot applies over each period, from when each command went
    out: a command is in effect from the tick after the newest status seen right after
    it was published (the robot applies the newest command it has at each tick), until
    a newer one is. This is the measured delay the delay compensator is given
    (:meth:`ControllerNode.set_applied_torque
    <afsnc_drake.hardware.nodes.ControllerNode.set_applied_torque>`).

    Args:
        num_joints: n.
    """

    def __init__(self, num_joints: int) -> None:
        self._n = int(num_joints)
        self._sent: list[tuple[int, np.ndarray]] = []

    def add(self, tick: int, torque: np.ndarray) -> None:
        """A command in effect from sample ``tick`` on."""
        self._sent.append((int(tick), np.asarray(torque, dtype=float).copy()))
        del self._sent[:-16]

    def over(self, i: int) -> np.ndarray:
        """The torque applied over [t_i, t_(i+1)): the newest command in effect by
        tick i (zero before the first)."""
        for tick, tau in reversed(self._sent):
            if tick <= i:
                return tau
        return np.zeros(self._n)

    def rows(self, k: int, d: int) -> np.ndarray:
        """(d + 1, n): over [t_(k-1+m), t_(k+m)) for m = 0 ... d; periods after the
        last command's first tick are the last command's."""
        return np.vstack([self.over(k - 1 + m) for m in range(d + 1)])


@dataclasses.dataclass
class DriveResult:
    """What ``drive`` saw.

    Attributes:
        arrays: the log.npz arrays (received q, v; qd, vd as given to the controller;
            commanded tau; s, f_hat, xi); empty before the first control sample.
        timing: arrays of timing.npz (``start_s``, ``command_s``, ``sample``).
        metrics: the metrics.json dict (tracking of the received state, the timing
            summary, the watchdog, the wire's counts, ``ending``).
    """

    arrays: dict
    timing: dict
    metrics: dict

    @property
    def reason(self) -> str:
        """Why it ended (a key of :data:`EXIT_STATUS`)."""
        return str(self.metrics["ending"]["reason"])

    @property
    def exit_status(self) -> int:
        """The CLI's exit status for the ending."""
        return EXIT_STATUS[self.reason]

    def save(self, out_dir: typing.Union[str, "os.PathLike[str]"]) -> None:
        """Writes ``log.npz``, ``timing.npz`` and ``metrics.json`` into ``out_dir``."""
        from afsnc_drake.files.outputs import staged_folder, write_json, write_npz

        with staged_folder(out_dir) as stage:
            write_npz(stage / "log.npz", self.arrays)
            write_npz(stage / "timing.npz", self.timing)
            write_json(stage / "metrics.json", self.metrics)


class _End(Exception):
    """Ends the run with a reason (internal to :func:`drive`)."""

    def __init__(self, reason: str, message: str, **detail: typing.Any) -> None:
        super().__init__(message)
        self.reason, self.message, self.detail = reason, message, detail


def drive(
    scenario: Scenario,
    controller: str,
    lcm_url: typing.Optional[str],
    duration: typing.Optional[float] = None,
    step: str = "auto",
    start_guard: float = 0.3,
    lcm: typing.Optional[DrakeLcm] = None,
    log: typing.Optional[typing.Callable[[str], object]] = print,
    warn: typing.Optional[typing.Callable[[str], object]] = None,
    stop: typing.Optional[Callable[[], bool]] = None,
    pump: typing.Optional[Callable[[int], object]] = None,
    disable_gc: bool = True,
) -> "DriveResult":
    """The controller alone, in real time, against a robot on ``lcm_url`` (module
    docstring): waits for its status, then controls it for ``duration`` seconds (robot
    clock, from the gate's opening) or until it ends otherwise.

    Args:
        scenario: the Scenario (reference, controller gains, ``interface``: watchdog,
            safety margin, settle time).
        controller: controller kind.
        lcm_url: the LCM URL (ignored when ``lcm`` is given).
        duration: seconds to control (None: ``scenario.duration``; inf: until stopped).
        step: the controller's control step.
        start_guard: seconds (robot clock) of valid status before the first command
            (drake-iiwa-driver aborts on a command within 0.25 s of its first status).
        lcm: optionally a DrakeLcm to use.
        log: callable for progress lines (None: quiet).
        warn: callable for warnings (default: stderr).
        stop: optionally a callable that returns True to stop (besides the signals).
        pump: optionally the callable ``pump(timeout_millis)`` that handles the bus's
            messages (default ``lcm.HandleSubscriptions``; :class:`LoopbackRobot
            <afsnc_drake.hardware.sim_robot.LoopbackRobot>` puts a simulated robot on the
            same bus in the same process).
        disable_gc: turn Python's cyclic garbage collector off while controlling (after
            a collection and ``gc.freeze``): a full collection of what ``drive`` holds
            took 20 ms here, four periods (docs/HARDWARE.md).

    Returns:
        A :class:`DriveResult`, on every ending (``metrics["ending"]``).
    """
    if warn is None:

        def warn(text: str) -> None:
            print(text, file=sys.stderr, flush=True)

    lcm = lcm if lcm is not None else DrakeLcm(typing.cast(str, lcm_url))
    bus = DrakeLcm("memq://")  # the diagram's: only accepted statuses reach it
    node = ControllerNode(
        scenario, controller, lcm, step, start_delay=0.0, status_lcm=bus, soft_start=True
    )
    n, T = node.num_joints, node.T
    watchdog = float(scenario.interface.watchdog)
    duration = float(scenario.duration if duration is None else duration)
    link = StatusLink(
        lcm, StatusCheck(n, T, reorder_window=watchdog), pump or lcm.HandleSubscriptions
    )
    watch = CommandWatch(lcm)
    felt = FeltTorque(n)
    d = node.compensated_delay
    limits = node.supervisor.limits
    starts: list[float] = []
    commands: list[float] = []
    samples: list[int] = []
    late: list[int] = []
    misses = 0
    url = lcm.get_lcm_url()
    ending: dict[str, typing.Any] = {"reason": "done", "message": "ran its duration"}
    wall0 = time.perf_counter()
    gate_utime: typing.Optional[int] = None

    def forward(data: bytes) -> None:
        bus.Publish(STATUS_CHANNEL, data)
        bus.HandleSubscriptions(0)
        link.pending = False

    def catch_up(k_from: int, k_to: int, u0: int, backlog: list[tuple[int, bytes]]) -> None:
        """Samples k_from ... k_to - 1 unanswered, each with the newest status of its
        own instant from ``backlog`` (so the controller and the compensator see the
        statuses that came while drive was held up, in order, at their own times)."""
        # (at most MAX_CATCH_UP of them: a drive far behind would only fall further
        # behind replaying; the earlier ones run in the jump with the status at hand)
        for k in range(max(k_from, k_to - MAX_CATCH_UP), k_to):
            due = u0 + (k - TRIGGER_TOLERANCE) * T * 1e6
            mine = [data for utime, data in backlog if utime <= due + T * 1e6]
            if mine:
                forward(mine[-1])
            if d:
                node.set_applied_torque(felt.rows(k, d))
            node.sample(k, publish=False)

    with stop_on_signals() as signalled, gc_paused(disable_gc):

        def check_stop() -> None:
            if signalled() is not None:
                name = signal.Signals(typing.cast(int, signalled())).name
                raise _End("signal", f"stopped by {name}")
            if stop is not None and stop():
                raise _End("stopped", "stopped by the caller")
            if watch.foreign:
                raise _End(
                    "second_drive",
                    f"another controller is commanding on {COMMAND_CHANNEL} "
                    f"({watch.first_foreign}): stopped",
                )

        say(
            log,
            f"drive: {controller} on scenario '{scenario.name}' (T = {T * 1e3:g} ms, "
            f"watchdog {watchdog:g} s): waiting for {STATUS_CHANNEL} on {url} "
            "(drake-iiwa-driver in torque-only mode, or afsnc-drake sim-robot); Ctrl-C stops",
        )
        try:
            # (1) a valid status, then the newest one the socket holds.
            waited = time.perf_counter()
            said = 0
            while not link.wait(None, time.perf_counter() + T, T, check_stop):
                if time.perf_counter() - waited >= 5 * (said + 1):
                    said += 1
                    say(log, f"drive: still waiting for {STATUS_CHANNEL} ({5 * said} s)")
            link.drain()
            say(log, f"drive: first status (utime {link.utime}); start guard {start_guard:g} s")
            # (2) the start guard: valid status for start_guard s, the arm inside its limits.
            guard_from = typing.cast(int, link.utime)
            while True:
                check_stop()
                msg = link.msg
                found = limit_violation(
                    limits, msg.joint_position_measured, msg.joint_velocity_estimated
                )
                if found is not None:
                    raise _End(
                        "safety_stop",
                        f"before the start: {found.describe()}",
                        violation=found.as_dict(),
                    )
                if typing.cast(int, link.utime) - guard_from >= start_guard * 1e6 * (1 - 1e-9):
                    break
                last = typing.cast(float, link.arrival)
                link.pending = False
                if not link.wait(None, last + watchdog, T, check_stop):
                    # Silent for longer than the watchdog: the guard starts again.
                    while not link.wait(None, time.perf_counter() + T, T, check_stop):
                        pass
                    guard_from = typing.cast(int, link.utime)
            # (3) control, the clock from the gate's status.
            gate_utime = u0 = typing.cast(int, link.utime)
            say(
                log,
                f"drive: gate open at utime {u0}: controlling (soft start "
                f"{scenario.interface.settle_time:g} s)",
            )
            k_status = 0  # the sample of the newest status used
            got, start = True, typing.cast(float, link.arrival)
            k_target = 0
            link.take_backlog()
            last_k = int(math.floor(duration / T + 1e-9)) if math.isfinite(duration) else 2**62
            while True:
                if got:
                    backlog = link.take_backlog()
                    if node.k >= 0 and k_target > node.k + 1:
                        try:
                            catch_up(node.k + 1, k_target, u0, backlog)
                        except SimulationDiverged as exc:
                            raise _End("diverged", str(exc)) from None
                    forward(link.data)
                if d:
                    node.set_applied_torque(felt.rows(k_target, d))
                try:
                    published = node.sample(k_target)
                except SimulationDiverged as exc:
                    raise _End("diverged", str(exc)) from None
                end = time.perf_counter()
                if published:
                    watch.sent(node.command())
                starts.append(start)
                commands.append(end)
                samples.append(node.k)
                if end - start > T:
                    misses += 1
                    if misses <= 5 or misses % 100 == 0:
                        warn(
                            f"afsnc-drake: drive: sample {node.k} missed its deadline: command "
                            f"{1e3 * (end - start):.2f} ms after its status (period "
                            f"{T * 1e3:g} ms; {misses} so far)"
                        )
                # A newer status already waiting: this command is late by a sample or more
                # (it acts from the tick after the newest status seen now).
                used = typing.cast(int, link.utime)
                link.drain()
                newest = typing.cast(int, link.utime)
                if newest >= used + (1 - TRIGGER_TOLERANCE) * T * 1e6:
                    late.append(node.k)
                if published:
                    seen = int(math.floor((newest - u0) / (T * 1e6) + TRIGGER_TOLERANCE))
                    felt.add(max(seen, node.k) + 1, node.command())
                found = node.violation()
                if found is not None:
                    raise _End("safety_stop", found.describe(), violation=found.as_dict())
                report = node.watchdog_report()
                if report["tripped"]:
                    raise _End(
                        "watchdog",
                        f"no valid status for over {watchdog:g} s on both clocks at t = "
                        f"{report['trip_time']:.3f} s: zero torque",
                    )
                check_stop()
                if (node.k + 1) * T > duration + 1e-9:
                    break
                # The next sample: its status, or half a period after it was due.
                due = u0 + ((node.k + 1) - TRIGGER_TOLERANCE) * T * 1e6
                deadline = (
                    typing.cast(float, link.arrival)
                    + (node.k + 1 - k_status + STATUS_GRACE_PERIODS) * T
                )
                got = link.wait(due, deadline, T, check_stop)
                if got:
                    start = typing.cast(float, link.arrival)
                    since = typing.cast(int, link.utime) - u0
                    k_status = int(math.floor(since / (T * 1e6) + TRIGGER_TOLERANCE))
                    k_target = min(max(k_status, node.k + 1), last_k)
                else:
                    start = time.perf_counter()
                    k_target = node.k + 1
        except _End as exc:
            ending = {"reason": exc.reason, "message": exc.message, **exc.detail}
        except Exception as exc:  # never a crash: what was seen is written
            ending = {"reason": "error", "message": f"{type(exc).__name__}: {exc}"}
        finally:
            for _ in range(3):
                zero = zero_torque_command(n, 0)
                watch.sent(zero.joint_torque)
                lcm.Publish(COMMAND_CHANNEL, zero.encode())
    wall = time.perf_counter() - wall0
    return _result(
        node,
        controller,
        scenario,
        url,
        ending,
        starts,
        commands,
        samples,
        late,
        wall0,
        wall,
        link,
        watch,
        gate_utime,
        log,
    )


def _result(
    node: ControllerNode,
    controller: str,
    scenario: Scenario,
    url: str,
    ending: dict[str, typing.Any],
    starts: list[float],
    commands: list[float],
    samples: list[int],
    late: list[int],
    wall0: float,
    wall: float,
    link: StatusLink,
    watch: CommandWatch,
    gate_utime: typing.Optional[int],
    log: typing.Optional[typing.Callable[[str], object]],
) -> DriveResult:
    """The DriveResult of a run (whatever its ending) and its closing lines."""
    T = node.T
    try:
        arrays = node.logs() if node.k >= 1 else {}
    except Exception:  # (a diagram that failed mid-sample: no logs)
        arrays = {}
    timing = {
        "start_s": np.asarray(starts) - wall0,
        "command_s": np.asarray(commands) - wall0,
        "sample": np.asarray(samples, dtype=int),
    }
    metrics: dict[str, typing.Any] = {
        "controller": controller,
        "scenario": scenario.name,
        "lcm_url": url,
    }
    if arrays:
        metrics.update(compute_metrics(arrays["t"], arrays["q"], arrays["qd"], arrays["tau"]))
        metrics["samples"] = int(arrays["t"].size)
    ending["exit_status"] = EXIT_STATUS[ending["reason"]]
    metrics.update(
        ending=ending,
        wall_time_s=wall,
        realtime_factor=(node.k * T / wall) if node.k > 0 else None,
        control_step=node.controller.step,
        status_messages=link.check.accepted,
        status_check=link.check.report(),
        foreign_commands=watch.foreign,
        gate_utime=gate_utime,
        late_commands=len(late),
        watchdog=node.watchdog_report() if node.k >= 0 else None,
        timing=timing_summary(starts, commands, T),
        stopped_by_signal=ending["message"].split()[-1] if ending["reason"] == "signal" else None,
    )
    if ending["reason"] == "diverged":
        metrics["diverged"] = ending["message"]
    t = metrics["timing"]
    if t["samples"]:
        say(
            log,
            f"drive: {t['samples']} commands; compute p50/p99/max "
            f"{format_quantiles(t['compute_ms'])} ms, command-instant jitter p50/p99/max "
            f"{format_quantiles(t['jitter_ms'])} ms, {t['missed_deadlines']} missed deadlines, "
            f"{len(late)} commands a sample late (period {T * 1e3:g} ms)",
        )
    check = link.check
    if check.dropped:
        counts = ", ".join(f"{v} {k}" for k, v in check.counts.items() if v)
        say(log, f"drive: {check.dropped} status messages dropped ({counts})")
    if check.restart is not None:
        say(log, f"drive: the robot restarted (utime {check.restart[1]} after {check.restart[0]})")
    say(
        log, f"drive: ended: {ending['reason']}: {ending['message']} (exit {ending['exit_status']})"
    )
    return DriveResult(arrays, timing, metrics)
