"""The ``drive`` program of the real-robot path (docs/HARDWARE.md): the controller alone,
against drake-iiwa-driver or ``sim-robot`` (:mod:`afsnc_drake.hardware.sim_robot`), with its
timing records; and :class:`LoopbackRobot`, a simulated robot in ``drive``'s own process.

``drive`` is clocked by the robot: control sample k (t_k = k T on the diagram's clock) is
taken as soon as a status message stamped ``utime >= utime_0 + k T`` (less a tenth of a
period) arrives, and its command is published at once; if no such status comes within
1.5 T of wall time, the sample is taken anyway with the status at hand (so the watchdog
sees the silence and zero torque goes out). A robot that sends status faster than 1/T
(drake-iiwa-driver ``--torque_only`` runs FRI at 1 ms) is subsampled.
"""

import contextlib
import dataclasses
import gc
import math
import os
import signal
import sys
import threading
import time
import types
import typing
from collections.abc import Callable, Iterator

import numpy as np
import numpy.typing as npt
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import Scenario
from afsnc_drake.core.metrics import compute_metrics
from afsnc_drake.hardware.nodes import ControllerNode, SimRobotNode
from afsnc_drake.loop.lcm_link import COMMAND_CHANNEL, STATUS_CHANNEL
from afsnc_drake.systems.watchdog import status_is_valid

#: A sample waits at most this many periods (wall clock) for its status.
STATUS_WAIT_PERIODS = 1.5
#: A status triggers sample k when stamped at least utime_0 + (k - this) T.
TRIGGER_TOLERANCE = 0.1


@contextlib.contextmanager
def stop_on_signals() -> Iterator[Callable[[], typing.Optional[int]]]:
    """Turns SIGINT (Ctrl-C) and SIGTERM into a flag for the duration of the block (in
    the main thread; elsewhere the flag only says False).

    Yields:
        A callable returning the signal number that asked to stop, or None.
    """
    state: dict[str, typing.Optional[int]] = {"signal": None}

    def handler(signum: int, frame: typing.Optional[types.FrameType]) -> None:
        state["signal"] = signum

    previous: dict[signal.Signals, typing.Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    try:
        yield lambda: state["signal"]
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def _gc_paused(pause: bool) -> Iterator[None]:
    """Python's cyclic garbage collector off for the block (after a collection and
    ``gc.freeze``), when ``pause``."""
    if not pause:
        yield
        return
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


class StatusClock:
    """An own subscription to IIWA_STATUS that records when each new valid status (see
    :func:`~afsnc_drake.systems.watchdog.status_is_valid`) arrives (``time.perf_counter``) and its
    ``utime``; the Drake subscribers of the same bus get the same messages.

    Args:
        lcm: the DrakeLcm.
        num_joints: n.
        pump: the callable ``pump(timeout_millis)`` that handles messages (default
            ``lcm.HandleSubscriptions``).
    """

    def __init__(
        self,
        lcm: DrakeLcm,
        num_joints: int,
        pump: typing.Optional[Callable[[int], object]] = None,
    ) -> None:
        self._pump: Callable[[int], object] = pump if pump is not None else lcm.HandleSubscriptions
        self._n = int(num_joints)
        self.first_utime: typing.Optional[int] = None
        self.utime: typing.Optional[int] = None
        self.arrival: typing.Optional[float] = None
        self.count = 0
        self.pending = False
        lcm.Subscribe(STATUS_CHANNEL, self._handle)

    def _handle(self, data: bytes) -> None:
        now = time.perf_counter()
        msg = lcmt_iiwa_status.decode(data)
        if not status_is_valid(msg, self._n) or msg.utime == self.utime:
            return
        if self.first_utime is None:
            self.first_utime = msg.utime
        self.utime = msg.utime
        self.arrival = now
        self.count += 1
        self.pending = True

    def wait(self, until_utime: typing.Optional[float], timeout: float) -> bool:
        """Handles messages until a new status stamped at least ``until_utime`` (None:
        any) has arrived, or ``timeout`` seconds (wall) have passed.

        Returns:
            True when such a status is pending.
        """
        deadline = time.perf_counter() + timeout
        while True:
            # (a pending status has a utime)
            if self.pending and (
                until_utime is None or typing.cast(int, self.utime) >= until_utime
            ):
                return True
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                return False
            self._pump(max(1, int(math.ceil(remaining * 1e3))))


def _quantiles_ms(x: npt.ArrayLike) -> dict[str, typing.Optional[float]]:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {
        "p50": float(np.percentile(x, 50) * 1e3),
        "p99": float(np.percentile(x, 99) * 1e3),
        "max": float(x.max() * 1e3),
    }


def timing_summary(
    start: npt.ArrayLike, command: npt.ArrayLike, period: float
) -> dict[str, typing.Any]:
    """The real-time figures of a ``drive`` run.

    Args:
        start: (N,) wall time (s) each sample started: its status arrived (or its wait
            timed out).
        command: (N,) wall time (s) its command was published.
        period: T (s).

    Returns:
        A dict: ``compute_ms`` (command - start) and ``jitter_ms`` (|interval between
        consecutive commands - T|) as p50 / p99 / max, ``status_jitter_ms`` (the same of
        the starts: the robot's share of the command jitter), ``missed_deadlines``
        (samples whose command went out more than T after their start), ``samples``.
    """
    start = np.asarray(start, dtype=float)
    command = np.asarray(command, dtype=float)
    compute = command - start
    return {
        "samples": int(command.size),
        "period_ms": period * 1e3,
        "compute_ms": _quantiles_ms(compute),
        "jitter_ms": _quantiles_ms(np.abs(np.diff(command) - period)),
        "status_jitter_ms": _quantiles_ms(np.abs(np.diff(start) - period)),
        "missed_deadlines": int(np.sum(compute > period)),
    }


def zero_torque_command(num_joints: int, utime: int = 0) -> lcmt_iiwa_command:
    """A torque-only ``lcmt_iiwa_command`` of zero torque."""
    msg = lcmt_iiwa_command()
    msg.utime = int(utime)
    msg.num_joints = 0
    msg.joint_position = []
    msg.num_torques = int(num_joints)
    msg.joint_torque = [0.0] * int(num_joints)
    return msg


@dataclasses.dataclass
class DriveResult:
    """What ``drive`` saw.

    Attributes:
        arrays: the log.npz arrays (received q, v; qd, vd; commanded tau; s, f_hat, xi).
        timing: arrays of timing.npz (``start_s``, ``command_s``, ``sample``).
        metrics: the metrics.json dict (tracking of the received state, the timing
            summary, the watchdog report).
    """

    arrays: dict
    timing: dict
    metrics: dict

    def save(self, out_dir: typing.Union[str, "os.PathLike[str]"]) -> None:
        """Writes ``log.npz``, ``timing.npz`` and ``metrics.json`` into ``out_dir``."""
        from afsnc_drake.files.outputs import staged_folder, write_json, write_npz

        with staged_folder(out_dir) as stage:
            write_npz(stage / "log.npz", self.arrays)
            write_npz(stage / "timing.npz", self.timing)
            write_json(stage / "metrics.json", self.metrics)


def _say(log: typing.Optional[typing.Callable[[str], object]], text: str) -> None:
    if log is not None:
        log(text)


def drive(
    scenario: Scenario,
    controller: str,
    lcm_url: str,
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
    """The controller alone, in real time, against a robot on ``lcm_url``: waits for its
    status, then controls it for ``duration`` seconds (robot clock) or until stopped.

    On leaving (the end, Ctrl-C / SIGTERM, an error) it publishes a zero-torque command.

    Args:
        scenario: the Scenario (reference, controller gains, ``interface.watchdog``).
        controller: controller kind.
        lcm_url: the LCM URL (ignored when ``lcm`` is given).
        duration: seconds to control (None: ``scenario.duration``; inf: until stopped).
        step: the controller's control step.
        start_guard: seconds of valid status before the first command (drake-iiwa-driver
            aborts on a command within 0.25 s of its first status).
        lcm: optionally a DrakeLcm to use.
        log: callable for progress lines (None: quiet).
        warn: callable for deadline warnings (default: stderr).
        stop: optionally a callable that returns True to stop (besides the signals).
        pump: optionally the callable ``pump(timeout_millis)`` that handles the bus's
            messages (default ``lcm.HandleSubscriptions``; :class:`LoopbackRobot` puts a
            simulated robot on the same bus in the same process).
        disable_gc: turn Python's cyclic garbage collector off while controlling (after
            a collection and ``gc.freeze``; reference counting still frees everything
            the loop makes): a full collection of what ``drive`` holds took 20 ms here,
            four periods (docs/HARDWARE.md).

    Returns:
        A :class:`DriveResult` (also when stopped early).
    """
    if warn is None:

        def warn(text: str) -> None:
            print(text, file=sys.stderr, flush=True)

    lcm = lcm if lcm is not None else DrakeLcm(lcm_url)
    node = ControllerNode(scenario, controller, lcm, step, start_delay=start_guard)
    n, T = node.num_joints, node.T
    duration = float(scenario.duration if duration is None else duration)
    clock = StatusClock(lcm, n, pump)
    starts: list[float] = []
    commands: list[float] = []
    samples: list[int] = []
    misses = 0
    wall0 = time.perf_counter()
    url = lcm.get_lcm_url()
    with stop_on_signals() as signalled, _gc_paused(disable_gc):

        def stopped() -> bool:
            return signalled() is not None or (stop is not None and stop())

        _say(
            log,
            f"drive: {controller} on scenario '{scenario.name}' (T = {T * 1e3:g} ms, "
            f"watchdog {scenario.interface.watchdog:g} s): waiting for {STATUS_CHANNEL} "
            f"on {url} (drake-iiwa-driver in torque-only mode, or afsnc-drake sim-robot); "
            "Ctrl-C stops",
        )
        waited = 0.0
        while not stopped() and not clock.wait(None, 1.0):
            waited += 1.0
            if waited % 5 == 0:
                _say(log, f"drive: still waiting for {STATUS_CHANNEL} ({waited:.0f} s)")
        try:
            if clock.pending:
                u0 = typing.cast(int, clock.first_utime)  # (a status has come)
                _say(
                    log,
                    f"drive: first status (utime {u0}); commands on {COMMAND_CHANNEL} from "
                    f"{start_guard:g} s on (zero torque until then)",
                )
                armed_said = tripped_said = False
                last_start = time.perf_counter()
                while not stopped() and (node.k < 0 or (node.k + 1) * T <= duration + 1e-9):
                    if node.k < 0:
                        got, k_target = True, 0
                    else:
                        due = u0 + ((node.k + 1) - TRIGGER_TOLERANCE) * T * 1e6
                        wait = last_start + STATUS_WAIT_PERIODS * T - time.perf_counter()
                        got = clock.wait(due, max(wait, 0.0))
                        k_target = None
                        if got:
                            utime = typing.cast(int, clock.utime)  # (got: a status has come)
                            k_target = int(math.floor((utime - u0) / (T * 1e6) + 0.1))
                    start = typing.cast(float, clock.arrival) if got else time.perf_counter()
                    clock.pending = False
                    published = node.sample(k_target)
                    end = time.perf_counter()
                    last_start = start
                    if published:
                        starts.append(start)
                        commands.append(end)
                        samples.append(node.k)
                        if not armed_said:
                            armed_said = True
                            _say(log, f"drive: gate open at t = {node.time:.3f} s: controlling")
                        if end - start > T:
                            misses += 1
                            if misses <= 5 or misses % 100 == 0:
                                warn(
                                    f"afsnc-drake: drive: sample {node.k} missed its deadline: "
                                    f"command {1e3 * (end - start):.2f} ms after its status "
                                    f"(period {T * 1e3:g} ms; {misses} so far)"
                                )
                    if not tripped_said and node.watchdog_report()["tripped"]:
                        tripped_said = True
        finally:
            if clock.count:
                for _ in range(3):
                    lcm.Publish(COMMAND_CHANNEL, zero_torque_command(n, 0).encode())
    wall = time.perf_counter() - wall0
    arrays = node.logs() if node.k >= 1 else {}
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
    metrics.update(
        wall_time_s=wall,
        realtime_factor=(node.k * T / wall) if node.k > 0 else None,
        control_step=node.controller.step,
        status_messages=clock.count,
        watchdog=node.watchdog_report() if node.k >= 0 else None,
        timing=timing_summary(starts, commands, T),
        stopped_by_signal=signal.Signals(typing.cast(int, signalled())).name
        if signalled()
        else None,
    )
    t = metrics["timing"]
    if t["samples"]:
        _say(
            log,
            f"drive: {t['samples']} commands; compute p50/p99/max "
            f"{_fmt(t['compute_ms'])} ms, command-instant jitter p50/p99/max "
            f"{_fmt(t['jitter_ms'])} ms, {t['missed_deadlines']} missed deadlines "
            f"(period {T * 1e3:g} ms)",
        )
    report = metrics["watchdog"]
    if report and report["tripped"]:
        _say(
            log,
            f"drive: watchdog tripped at t = {report['trip_time']:.3f} s (last status at "
            f"t = {report['last_status_time']:.3f} s): zero torque and no adaptation from then on",
        )
    if node.divergence is not None:
        metrics["diverged"] = str(node.divergence)
    return DriveResult(arrays, timing, metrics)


def _fmt(q: typing.Mapping[str, typing.Optional[float]]) -> str:
    return " / ".join("-" if q[k] is None else f"{q[k]:.3f}" for k in ("p50", "p99", "max"))


class LoopbackRobot:
    """A simulated robot on the same in-process bus as ``drive``, for running ``drive``
    against it in one process (``memq://``): a ``pump`` for :func:`drive` that, while it
    waits, runs the robot on the wall clock as ``sim-robot`` does. At each tick t_k it
    handles the commands that have arrived, publishes the status of t_k and returns, so
    that ``drive`` answers at once; the period [t_k, t_(k+1)) is simulated at the next
    call, before the answer is handled (the robot applies the command answering t_(k-1)
    over [t_k, t_(k+1)), as a real arm does).

    Args:
        node: a :class:`~afsnc_drake.hardware.nodes.SimRobotNode` on ``lcm``.
        lcm: the DrakeLcm both sides use.
        stop_status_at: optionally a simulated time (s) from which the robot stops
            publishing status (it keeps simulating), to exercise the watchdog.
    """

    def __init__(
        self, node: SimRobotNode, lcm: DrakeLcm, stop_status_at: typing.Optional[float] = None
    ) -> None:
        self.node = node
        self._lcm = lcm
        self._stop_at = stop_status_at
        self._wall0: typing.Optional[float] = None
        self._published = False

    def __call__(self, timeout_millis: float) -> int:
        """Waits up to ``timeout_millis`` for messages, running the robot on time.

        Returns:
            The number of messages handled.
        """
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now
        deadline = now + timeout_millis * 1e-3
        if self._published:  # simulate the period the last status opened
            self.node.advance()
            self._published = False
        k = max(self.node.k, 0)
        tick = self._wall0 + k * self.node.T
        if tick > deadline:
            time.sleep(max(deadline - time.perf_counter(), 0.0))
            return self._lcm.HandleSubscriptions(0)
        if tick > time.perf_counter():
            time.sleep(tick - time.perf_counter())
        handled = self._lcm.HandleSubscriptions(0)
        if self._stop_at is not None and k * self.node.T >= self._stop_at:
            self.node.advance()  # silent: no status
        else:
            self.node.publish_status()
            self._published = True
        return handled + self._lcm.HandleSubscriptions(0)
