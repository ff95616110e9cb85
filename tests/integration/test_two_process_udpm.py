"""The two-process loop of docs/HARDWARE.md: ``afsnc-drake sim-robot`` and ``afsnc-drake
drive`` as two processes over UDP multicast with ttl=0 (this machine only), a few seconds
of the iiwa scenario holding its start pose; skipped, saying why, where multicast does
not work.

What it checks is the plumbing and the endings: the statuses flow over the network, every
one accepted, the gate opens, every sample is answered, the run ends ``done`` with its
files (or, where sim-robot falls silent for longer than the watchdog on a loaded machine,
with the watchdog's ending and its files), inside the URDF's limits. How well the moving
reference is tracked in two processes (and that it needs real-time priority on a loaded
machine) is a measurement, not a test:
``benchmarks/two_process_runs.py`` and docs/HARDWARE.md, "Two processes"."""

import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm

from afsnc_drake.hardware.programs import set_realtime_priority

REPO = Path(__file__).resolve().parents[2]
IIWA_LCM = str(REPO / "scenarios" / "iiwa14_lcm.yaml")
SECONDS = 3.0


def _multicast_url():
    """A udpm URL on a port of its own (other runs on the machine use 7667), or a skip."""
    url = f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"
    try:
        lcm = DrakeLcm(url)
        got = []
        lcm.Subscribe("AFSNC_SELF_TEST", got.append)
        lcm.Publish("AFSNC_SELF_TEST", b"x")
        deadline = time.monotonic() + 2.0
        while not got and time.monotonic() < deadline:
            lcm.HandleSubscriptions(50)
    except Exception as exc:  # (DrakeLcm raises when the socket cannot be set up)
        pytest.skip(f"UDP multicast is unavailable here ({url}: {exc})")
    if not got:
        pytest.skip(f"UDP multicast is unavailable here: a message on {url} did not come back")
    return url


def _realtime():
    # (both programs under SCHED_FIFO where allowed, as on a robot computer; elsewhere
    # they run as normal processes)
    set_realtime_priority(20)


def test_drive_and_sim_robot_hold_as_two_processes_over_udpm(tmp_path):
    url = _multicast_url()
    scenario = tmp_path / "hold.yaml"  # the iiwa scenario, its reference holding still
    text = Path(IIWA_LCM).read_text().replace("amplitude: 0.25", "amplitude: 0.0")
    assert "amplitude: 0.0" in text
    scenario.write_text(text.replace("models/iiwa14.urdf", str(REPO / "models" / "iiwa14.urdf")))
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    base = [sys.executable, "-m", "afsnc_drake"]
    robot = subprocess.Popen(
        [
            *base,
            "sim-robot",
            str(scenario),
            "--lcm-url",
            url,
            "--duration",
            str(SECONDS + 2.0),
            "--out",
            str(tmp_path / "robot"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=_realtime,
    )
    try:
        drive = subprocess.run(
            [
                *base,
                "drive",
                str(scenario),
                "--lcm-url",
                url,
                "--duration",
                str(SECONDS),
                "--out",
                str(tmp_path / "drive"),
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
            preexec_fn=_realtime,
        )
    finally:
        robot.terminate()
        robot.communicate(timeout=60)
    metrics = json.loads((tmp_path / "drive" / "metrics.json").read_text())
    ending = metrics["ending"]["reason"]
    # The run ends done; or, where sim-robot falls silent for longer than the watchdog (it
    # does on a loaded machine: issue 21's first item is not met, docs/HARDWARE.md "Two
    # processes"), with the watchdog's own ending: exit 4, zero torque, the files written.
    outcome = (drive.returncode, ending, metrics["watchdog"]["tripped"])
    assert outcome in ((0, "done", False), (4, "watchdog", True)), (
        metrics["ending"],
        drive.stderr[-2000:],
    )
    assert metrics["status_check"]["dropped"] == 0 and metrics["foreign_commands"] == 0
    with np.load(tmp_path / "drive" / "log.npz") as log:
        if ending == "done":
            assert log["t"][-1] == pytest.approx(SECONDS - 0.005)
        # inside the URDF's effort and velocity limits all along
        assert np.all(np.abs(log["tau"]) <= [320, 320, 176, 176, 110, 40, 40])
        assert np.all(np.abs(log["v"]) <= [1.4835, 1.4835, 1.7453, 1.309, 2.2689, 2.3562, 2.3562])
