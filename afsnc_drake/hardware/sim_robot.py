"""The ``sim-robot`` program (docs/HARDWARE.md): the simulated iiwa alone, in real time on
an LCM bus (Drake's hardware_sim pattern), run by ``afsnc-drake sim-robot``; and
:class:`LoopbackRobot`, the same robot on ``drive``'s own in-process bus (for tests and the
timing benchmark).

``sim-robot`` wakes every T of wall time, handles the commands that have arrived,
publishes the status of t_k and simulates [t_k, t_(k+1)) with the newest command.
"""

import dataclasses
import os
import signal
import sys
import time
import typing
from collections.abc import Callable

import numpy as np
from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import Scenario
from afsnc_drake.hardware.nodes import SimRobotNode
from afsnc_drake.hardware.programs import say as _say
from afsnc_drake.hardware.programs import stop_on_signals
from afsnc_drake.loop.lcm_link import COMMAND_CHANNEL, STATUS_CHANNEL
from afsnc_drake.systems.iiwa_command import DEFAULT_COMMAND_EXPIRE


class CommandCounter:
    """An own subscription to IIWA_COMMAND counting the commands and their arrival times.

    Args:
        lcm: the DrakeLcm.
    """

    def __init__(self, lcm: DrakeLcm) -> None:
        self.count = 0
        self.first: typing.Optional[float] = None
        self.last: typing.Optional[float] = None
        lcm.Subscribe(COMMAND_CHANNEL, self._handle)

    def _handle(self, data: bytes) -> None:
        now = time.perf_counter()
        self.count += 1
        if self.first is None:
            self.first = now
        self.last = now


@dataclasses.dataclass
class SimRobotResult:
    """What ``sim-robot`` saw.

    Attributes:
        arrays: log.npz arrays (``t``, ``q``, ``v``, ``tau`` = the torque applied from
            the commands: the newest good one, or the hold once it has expired; before
            the scenario's faults and gravity compensation; ``tau_applied`` = the
            actuation with gravity compensation).
        metrics: the metrics.json dict.
    """

    arrays: dict
    metrics: dict

    def save(self, out_dir: typing.Union[str, "os.PathLike[str]"]) -> None:
        """Writes ``log.npz`` and ``metrics.json`` into ``out_dir``."""
        from afsnc_drake.files.outputs import write_run

        write_run(out_dir, self.arrays, self.metrics)


def sim_robot(
    scenario: Scenario,
    lcm_url: str,
    duration: typing.Optional[float] = None,
    gravity_compensation: bool = True,
    lcm: typing.Optional[DrakeLcm] = None,
    log: typing.Optional[typing.Callable[[str], object]] = print,
    stop: typing.Optional[Callable[[], bool]] = None,
    command_expire: float = DEFAULT_COMMAND_EXPIRE,
    expire_action: str = "hold",
    warn: typing.Optional[typing.Callable[[str], object]] = None,
) -> "SimRobotResult":
    """The simulated iiwa alone, in real time, on ``lcm_url``: publishes IIWA_STATUS
    every control period and applies IIWA_COMMAND (torque only) as drake-iiwa-driver does
    in torque-only mode: every message checked (a bad one dropped and counted), the newest
    good command applied until it is ``command_expire`` old, the driver's PD hold of the
    position before the first command and after the last has expired (or zero torque,
    ``expire_action: zero``); :class:`~afsnc_drake.systems.iiwa_command.IiwaCommandCheck`.

    Args:
        scenario: the Scenario (plant, initial state, disturbance, faults).
        lcm_url: the LCM URL (ignored when ``lcm`` is given).
        duration: simulated seconds (None: ``scenario.duration``; inf: until stopped).
        gravity_compensation: see :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`.
        lcm: optionally a DrakeLcm to use.
        log: callable for progress lines (None: quiet).
        stop: optionally a callable that returns True to stop.
        command_expire: a command's lifetime (s, > 0; the driver's ``--command_expire``).
        expire_action: ``hold`` or ``zero``.
        warn: callable for the lines on dropped and expired commands (default: stderr).

    Returns:
        A :class:`SimRobotResult`.
    """
    if warn is None:

        def warn(text: str) -> None:
            print(text, file=sys.stderr, flush=True)

    lcm = lcm if lcm is not None else DrakeLcm(lcm_url)
    node = SimRobotNode(scenario, lcm, gravity_compensation, command_expire, expire_action)
    said = {"expired": 0, "dropped": 0}
    T = node.T
    duration = float(scenario.duration if duration is None else duration)
    counter = CommandCounter(lcm)
    late = 0
    url = lcm.get_lcm_url()
    wall0 = time.perf_counter()
    first_said = False
    with stop_on_signals() as signalled:
        _say(
            log,
            f"sim-robot: simulated arm {scenario.plant.model} ({node.num_joints} joints, "
            f"gravity compensation {'on' if gravity_compensation else 'off'}): "
            f"{STATUS_CHANNEL} every {T * 1e3:g} ms on {url}; waiting for {COMMAND_CHANNEL} "
            f"(torque only, each expiring after {command_expire:g} s; "
            f"{'holding position' if expire_action == 'hold' else 'zero torque'} until the "
            "first); Ctrl-C stops",
        )
        while signalled() is None and not (stop is not None and stop()):
            k = max(node.k, 0)
            if k * T > duration + 1e-9:
                break
            target = wall0 + k * T
            now = time.perf_counter()
            if target > now:
                time.sleep(target - now)
            elif now - target > T:
                late += 1
            lcm.HandleSubscriptions(0)
            if counter.count and not first_said:
                first_said = True
                _say(log, f"sim-robot: first command at t = {k * T:.3f} s")
            node.sample(clock=time.perf_counter() - wall0)  # (expiry on the wall clock)
            _report_news(
                node.command_report(), said, warn, node.k * T, expire_action, command_expire
            )
    wall = time.perf_counter() - wall0
    commands = node.command_report() if node.k >= 0 else None
    arrays = node.logs()
    metrics: dict[str, typing.Any] = {
        "scenario": scenario.name,
        "lcm_url": url,
        "samples": int(arrays["t"].size),
        "commands_received": counter.count,
        "commands": commands,
        "command_expire_s": float(command_expire),
        "expire_action": expire_action,
        "status_rate_hz": (int(arrays["t"].size) / wall) if wall > 0 else None,
        "first_command_s": None if counter.first is None else counter.first - wall0,
        "peak_tau": np.max(np.abs(arrays["tau"]), axis=0).tolist() if arrays["tau"].size else [],
        "peak_tau_applied": np.max(np.abs(arrays["tau_applied"]), axis=0).tolist()
        if arrays["tau_applied"].size
        else [],
        "late_samples": late,
        "wall_time_s": wall,
        "gravity_compensation": bool(gravity_compensation),
        "stopped_by_signal": signal.Signals(typing.cast(int, signalled())).name
        if signalled()
        else None,
    }
    _say(
        log,
        f"sim-robot: {metrics['samples']} samples, {counter.count} commands received, "
        f"{late} samples late (> 1 period behind real time)",
    )
    if commands is not None:
        dropped = sum(commands["dropped"].values())
        _say(
            log,
            f"sim-robot: {commands['accepted']} commands applied, {dropped} dropped "
            f"({_reasons(commands['dropped'])}), expired {commands['expired']} times",
        )
    return SimRobotResult(arrays, metrics)


def _reasons(dropped: typing.Mapping[str, int]) -> str:
    return ", ".join(f"{n} {reason}" for reason, n in dropped.items() if n) or "none"


def _report_news(
    report: typing.Mapping[str, typing.Any],
    said: dict[str, int],
    warn: typing.Callable[[str], object],
    t: float,
    action: str,
    expire: float,
) -> None:
    """One line on stderr per expiry, and for the first five dropped commands (then every
    hundredth)."""
    if report["expired"] > said["expired"]:
        said["expired"] = report["expired"]
        what = (
            "holding position (drake-iiwa-driver's PD hold)" if action == "hold" else "zero torque"
        )
        warn(
            f"afsnc-drake: sim-robot: command expired at t = {t:.3f} s (no good "
            f"{COMMAND_CHANNEL} for longer than {expire:g} s): {what} until a fresh one arrives"
        )
    dropped = sum(report["dropped"].values())
    while said["dropped"] < dropped:
        said["dropped"] += 1
        if said["dropped"] <= 5 or said["dropped"] % 100 == 0:
            warn(
                f"afsnc-drake: sim-robot: dropped a bad {COMMAND_CHANNEL} at t = {t:.3f} s "
                f"({said['dropped']} so far: {_reasons(report['dropped'])})"
            )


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
