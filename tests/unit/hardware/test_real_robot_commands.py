"""The real-time programs of the real-robot path (afsnc_drake.hardware.programs, the ``drive``
and ``sim-robot`` commands; docs/HARDWARE.md), on memq:// only: drive against a simulated
robot on the same in-process bus, the timing summary, the options, a clean stop."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from afsnc_drake.cli.app import main
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.hardware.drive import drive
from afsnc_drake.hardware.nodes import ControllerNode, SimRobotNode
from afsnc_drake.hardware.programs import timing_summary, zero_torque_command
from afsnc_drake.hardware.sim_robot import LoopbackRobot

REPO = Path(__file__).resolve().parents[3]
IIWA_LCM = str(REPO / "scenarios" / "iiwa14_lcm.yaml")


# --- drive() itself, against a simulated robot on the same in-process bus --------------------
def test_drive_against_a_loopback_robot_writes_what_it_saw(tmp_path):
    scenario = load_scenario(IIWA_LCM)
    # Holding still where the arm starts: on a loaded machine the moving reference's
    # run can meet the safety supervisor (late commands, docs/HARDWARE.md); this test is
    # about what drive writes.
    scenario.reference.amplitude = 0.0
    lcm = DrakeLcm("memq://")
    robot = SimRobotNode(scenario, lcm)
    ticks = []  # the robot's tick when each command reaches it
    lcm.Subscribe("IIWA_COMMAND", lambda data: ticks.append(robot.k))
    lines = []
    result = drive(
        scenario,
        "afsnc",
        None,
        duration=0.2,
        start_guard=0.02,
        lcm=lcm,
        pump=LoopbackRobot(robot, lcm),
        log=lines.append,
    )
    result.save(tmp_path)
    assert {"log.npz", "timing.npz", "metrics.json"} <= {p.name for p in tmp_path.iterdir()}
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["timing"]["samples"] >= 1
    assert set(metrics["timing"]["compute_ms"]) == {"p50", "p99", "max"}
    assert metrics["watchdog"]["messages"] >= 1 and not metrics["watchdog"]["tripped"]
    assert lines[0].startswith("drive: afsnc") and "waiting for IIWA_STATUS" in lines[0]
    assert metrics["ending"] == {"reason": "done", "message": "ran its duration", "exit_status": 0}
    # Nothing is commanded during the start guard: the robot, whose clock started at its
    # first status, gets the first command after 0.02 s (4 ticks) of it; the
    # controller's clock starts at the gate (its log starts at t = 0 with the gate's status).
    assert ticks and min(ticks) >= 4
    assert result.metrics["gate_utime"] >= 20000


def test_timing_summary_by_hand():
    start = np.array([0.0, 0.005, 0.0101, 0.015])
    command = start + np.array([0.001, 0.002, 0.006, 0.001])
    s = timing_summary(start, command, 0.005)
    assert s["missed_deadlines"] == 1
    assert s["compute_ms"]["max"] == pytest.approx(6.0)
    # commands at 1.0, 7.0, 16.1, 16.0 ms: intervals 6.0, 9.1, -0.1 -> |. - 5| up to 5.1
    assert s["jitter_ms"]["max"] == pytest.approx(5.1)


def test_zero_torque_command_is_torque_only():
    msg = zero_torque_command(7)
    assert msg.num_joints == 0 and msg.num_torques == 7 and list(msg.joint_torque) == [0.0] * 7


# --- the commands ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, field",
    [
        (["drive", "--duration", "-1"], "--duration"),
        (["drive", "--start-guard", "nan"], "--start-guard"),
        (["sim-robot", "--duration", "0"], "--duration"),
    ],
)
def test_bad_real_robot_options_are_one_line_errors(tmp_path, capsys, args, field):
    argv = [args[0], IIWA_LCM, "--out", str(tmp_path / "o"), *args[1:]]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"afsnc-drake: error: {field}")


def test_sim_robot_stops_cleanly_on_sigterm_and_writes_its_logs(tmp_path):
    out = tmp_path / "robot"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "afsnc_drake",
            "sim-robot",
            IIWA_LCM,
            "--lcm-url",
            "memq://",
            "--duration",
            "inf",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first = proc.stdout.readline()  # what it waits for: printed before it starts
    assert "waiting for IIWA_COMMAND" in first
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    stdout, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stopped_by_signal"] == "SIGTERM" and metrics["commands_received"] == 0
    assert (out / "log.npz").is_file()


def test_drive_timing_benchmark_runs(tmp_path):
    from helpers.repo_scripts import load_script

    out = tmp_path / "t.json"
    load_script("benchmarks/drive_timing.py").main(["--duration", "0.05", "--out", str(out)])
    runs = json.loads(out.read_text())
    assert set(runs) == {"gc off (default)", "gc on"}
    assert all(r["samples"] >= 1 and "load_average_1_5_15" in r for r in runs.values())


class _FastStatus:
    """A pump that publishes one status per call, 1 ms apart on the robot's clock (a
    drake-iiwa-driver with --torque_only runs the FRI at 1 kHz), the arm at rest."""

    def __init__(self, lcm, q):
        self.lcm, self.q, self.utime = lcm, list(q), 0

    def __call__(self, timeout_millis):
        msg = lcmt_iiwa_status()
        msg.utime, msg.num_joints = self.utime, len(self.q)
        msg.joint_position_measured = self.q
        for name in (
            "joint_velocity_estimated",
            "joint_position_commanded",
            "joint_position_ipo",
            "joint_torque_measured",
            "joint_torque_commanded",
            "joint_torque_external",
        ):
            setattr(msg, name, [0.0] * len(self.q))
        self.lcm.Publish("IIWA_STATUS", msg.encode())
        self.utime += 1000
        return self.lcm.HandleSubscriptions(0)


def test_drive_subsamples_a_faster_status_stream_to_its_period():
    scenario = load_scenario(IIWA_LCM)
    lcm = DrakeLcm("memq://")
    commands = []
    lcm.Subscribe("IIWA_COMMAND", lambda data: commands.append(data))
    pump = _FastStatus(lcm, scenario.initial_state.q)
    result = drive(
        scenario, "afsnc", None, duration=0.05, start_guard=0.0, lcm=lcm, pump=pump, log=None
    )
    # The first status (utime 0) is followed by the backlog drain (1000, the gate's: no
    # start guard); then one sample per 5 statuses (utime 1000, 6000, ..., 51000 us), each
    # answered at once, and one status read after each command (the lateness check).
    np.testing.assert_array_equal(result.timing["sample"], np.arange(11))
    assert result.metrics["gate_utime"] == 1000
    assert result.metrics["status_messages"] == 53
    lcm.HandleSubscriptions(0)
    sent = [lcmt_iiwa_command.decode(c) for c in commands]
    assert len(sent) == 11 + 3  # the samples' commands, then three zero-torque ones
    assert all(m.num_torques == 7 for m in sent)
    assert any(any(m.joint_torque) for m in sent[:11])
    assert all(list(m.joint_torque) == [0.0] * 7 for m in sent[11:])


def test_drive_never_sends_more_than_the_torque_limit():
    scenario = load_scenario(IIWA_LCM)
    scenario.faults.torque_limit = np.full(7, 2.0)
    lcm = DrakeLcm("memq://")
    commands = []
    lcm.Subscribe("IIWA_COMMAND", lambda data: commands.append(lcmt_iiwa_command.decode(data)))
    result = drive(
        scenario,
        "afsnc",
        None,
        duration=0.05,
        start_guard=0.0,
        lcm=lcm,
        pump=_FastStatus(lcm, scenario.initial_state.q),
        log=None,
    )
    lcm.HandleSubscriptions(0)
    # The controller is given the limit (THEORY.md section 10) and it binds.
    assert np.abs(result.arrays["tau"]).max() == 2.0
    assert max(np.abs(m.joint_torque).max() for m in commands) == 2.0


def test_without_a_limit_drive_clips_to_the_urdf_effort_limits():
    node = ControllerNode(load_scenario(IIWA_LCM), "afsnc", DrakeLcm("memq://"))
    np.testing.assert_array_equal(node.command_limit, [320, 320, 176, 176, 110, 40, 40])
