"""The ``sim-robot`` program (docs/HARDWARE.md): the simulated iiwa alone, in real time on
an LCM bus (Drake's hardware_sim pattern), run by ``afsnc-drake sim-robot``.

``sim-robot`` wakes every T of wall time, handles the commands that have arrived,
publishes the status of t_k and simulates [t_k, t_(k+1)) with the newest command.
"""

import dataclasses
import os
import signal
import time
import typing
from collections.abc import Callable

import numpy as np
from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import Scenario
from afsnc_drake.hardware.nodes import SimRobotNode
from afsnc_drake.hardware.programs import stop_on_signals
from afsnc_drake.loop.lcm_link import COMMAND_CHANNEL, STATUS_CHANNEL


def _say(log: typing.Optional[typing.Callable[[str], object]], text: str) -> None:
    if log is not None:
        log(text)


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
        arrays: log.npz arrays (``t``, ``q``, ``v``, ``tau`` = the commanded torque
            received, ``tau_applied`` = the actuation with gravity compensation).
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
) -> "SimRobotResult":
    """The simulated iiwa alone, in real time, on ``lcm_url``: publishes IIWA_STATUS
    every control period and applies the newest IIWA_COMMAND (torque only).

    Args:
        scenario: the Scenario (plant, initial state, disturbance, faults).
        lcm_url: the LCM URL (ignored when ``lcm`` is given).
        duration: simulated seconds (None: ``scenario.duration``; inf: until stopped).
        gravity_compensation: see :func:`~afsnc_drake.loop.lcm_link.add_sim_iiwa`.
        lcm: optionally a DrakeLcm to use.
        log: callable for progress lines (None: quiet).
        stop: optionally a callable that returns True to stop.

    Returns:
        A :class:`SimRobotResult`.
    """
    lcm = lcm if lcm is not None else DrakeLcm(lcm_url)
    node = SimRobotNode(scenario, lcm, gravity_compensation)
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
            "(torque only; zero torque until the first); Ctrl-C stops",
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
            node.sample()
    wall = time.perf_counter() - wall0
    arrays = node.logs()
    metrics: dict[str, typing.Any] = {
        "scenario": scenario.name,
        "lcm_url": url,
        "samples": int(arrays["t"].size),
        "commands_received": counter.count,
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
    return SimRobotResult(arrays, metrics)
