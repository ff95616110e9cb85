"""drive against a fault-injection fake robot (tests/helpers/fake_robot.py) on memq://:
every fault on the wire of docs/HARDWARE.md ("Faults on the wire") dropped and counted or
ended on with its reason; every ending publishes zero torque and writes what was seen."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_status
from helpers.fake_robot import FakeRobot, status_bytes
from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.hardware.drive import EXIT_STATUS, drive

REPO = Path(__file__).resolve().parents[3]
IIWA_LCM = str(REPO / "scenarios" / "iiwa14_lcm.yaml")
GUARD = 0.02  # 4 ticks of 5 ms


def _scenario():
    """The iiwa scenario holding still where the fake arm rests (the fake robot does not
    move, so a moving reference would only wind the controller up)."""
    scenario = load_scenario(IIWA_LCM)
    scenario.reference.amplitude = 0.0
    return scenario


def _run(script=None, duration=0.1, tmp_path=None, **robot_options):
    scenario = _scenario()
    lcm = DrakeLcm("memq://")
    robot = FakeRobot(lcm, scenario.initial_state.q, script, **robot_options)
    result = drive(
        scenario,
        "afsnc",
        None,
        duration=duration,
        start_guard=GUARD,
        lcm=lcm,
        pump=robot,
        log=None,
        warn=lambda text: None,
    )
    lcm.HandleSubscriptions(0)  # the last commands reach the robot's list
    if tmp_path is not None:
        result.save(tmp_path)
    return result, robot


def _ends_with_zero_torque(robot):
    assert len(robot.commands) >= 3
    assert all(list(c.joint_torque) == [0.0] * 7 for c in robot.commands[-3:])


@pytest.mark.parametrize(
    "fault, reason",
    [
        ("random_bytes", "undecodable"),
        ("truncated", "truncated"),
        ("two_joints", "wrong_size"),
        ("nan_position", "non_finite"),
        ("nan_velocity", "non_finite"),
        ("duplicate", "duplicate"),
        ("out_of_order", "out_of_order"),
        ("far_future_once", "far_future"),
    ],
)
def test_a_bad_status_is_dropped_counted_and_the_run_goes_on(fault, reason):
    result, robot = _run({12: fault})
    check = result.metrics["status_check"]
    assert check["counts"][reason] == 1 and check["dropped"] == 1
    assert result.reason == "done" and result.exit_status == 0
    assert not result.metrics["watchdog"]["tripped"]
    # 0.1 s at 5 ms from the gate: samples 0 ... 20
    assert result.timing["sample"][-1] == 20
    _ends_with_zero_torque(robot)


def test_a_status_cut_short_is_counted_as_truncated_by_its_bytes():
    # (the same check as the drive runs, on the bytes alone)
    from afsnc_drake.hardware.wire import StatusCheck

    check = StatusCheck(7, 0.005, reorder_window=0.05)
    good = status_bytes(0, [0.0] * 7)
    assert check.check(good[:60]) is None and check.counts["truncated"] == 1
    assert check.check(good + b"\x00") is None and check.counts["wrong_size"] == 1
    assert check.check(good) is not None and check.accepted == 1


def test_a_robot_clock_jumping_far_ahead_for_good_trips_the_watchdog_and_drive_ends():
    result, robot = _run({12: "far_future"}, duration=5.0)
    assert result.reason == "watchdog" and result.exit_status == EXIT_STATUS["watchdog"] == 4
    assert result.metrics["status_check"]["counts"]["far_future"] >= 10
    assert robot.tick < 100  # it ended at the trip, not after 5 s of robot time
    _ends_with_zero_torque(robot)


def test_a_restarted_robot_is_reported_and_its_statuses_dropped():
    result, robot = _run({12: "restart"}, duration=5.0, utime0=10_000_000)
    check = result.metrics["status_check"]
    # the last accepted status is tick 11's, the first after the restart tick 12's, 0.5 s back
    assert check["robot_restart"] == {"last_utime": 10_055_000, "new_utime": 9_560_000}
    assert check["counts"]["restarted"] >= 10
    assert result.reason == "watchdog"
    _ends_with_zero_torque(robot)


def test_a_second_drive_on_the_bus_is_detected_and_drive_stops():
    result, robot = _run({12: "second_drive"})
    assert result.reason == "second_drive" and result.exit_status == 6
    assert result.metrics["foreign_commands"] == 1
    _ends_with_zero_torque(robot)


def test_beyond_a_velocity_limit_the_supervisor_stops_with_zero_torque(tmp_path):
    result, robot = _run({12: "overspeed"}, tmp_path=tmp_path)
    assert result.reason == "safety_stop" and result.exit_status == 5
    violation = json.loads((tmp_path / "metrics.json").read_text())["ending"]["violation"]
    assert violation["joint"] == 4 and violation["quantity"] == "velocity"
    assert violation["value"] == 2.0 and violation["limit"] == pytest.approx(1.309)
    # the sample that saw it commanded zero already, then the three closing zeros
    assert list(robot.commands[-4].joint_torque) == [0.0] * 7
    _ends_with_zero_torque(robot)
    assert {"log.npz", "timing.npz", "metrics.json"} <= {p.name for p in tmp_path.iterdir()}


def test_an_arm_beyond_its_limits_before_the_start_is_never_commanded():
    result, robot = _run({2: "overspeed"})
    assert result.reason == "safety_stop"
    assert result.metrics["ending"]["message"].startswith("before the start: joint 4 velocity")
    assert len(robot.commands) == 3  # only the closing zeros
    _ends_with_zero_torque(robot)


def test_a_runaway_state_ends_as_diverged_and_still_writes_its_files(tmp_path):
    result, robot = _run({12: "runaway"}, tmp_path=tmp_path)
    assert result.reason == "diverged" and result.exit_status == 3
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert "joint 6" in metrics["ending"]["message"]
    with np.load(tmp_path / "log.npz") as log:
        # the samples from the gate (tick 4, or later) to the last before tick 12's status
        assert 1 <= log["t"].size <= 8
    _ends_with_zero_torque(robot)


def test_an_internal_error_is_an_ending_not_a_crash(tmp_path):
    def broken(robot, k):
        raise RuntimeError("the bus broke")

    result, robot = _run({12: broken}, tmp_path=tmp_path)
    assert result.reason == "error" and result.exit_status == 1
    assert result.metrics["ending"]["message"] == "RuntimeError: the bus broke"
    assert (tmp_path / "metrics.json").is_file()
    _ends_with_zero_torque(robot)


def test_when_status_stops_the_watchdog_trips_after_the_gap_on_both_clocks():
    result, robot = _run(stop_after_commands=8, duration=5.0)
    report = result.metrics["watchdog"]
    # The first sample more than 0.05 s after the last status, on both clocks (drive's
    # clock moves one period per period of silence): 0.055 s after it.
    assert result.reason == "watchdog" and report["tripped"]
    assert report["trip_time"] == pytest.approx(report["last_status_time"] + 0.055)
    assert robot.tick < 1000  # it ended then, not after 5 s
    _ends_with_zero_torque(robot)


def test_a_stale_backlog_at_the_start_neither_trips_the_watchdog_nor_starts_the_clock():
    # The 0.06 s trip: the robot started first, its statuses queued while drive
    # built its diagram, and drive took the oldest for utime_0.
    scenario = _scenario()
    lcm = DrakeLcm("memq://")
    robot = FakeRobot(lcm, scenario.initial_state.q)
    for k in range(40):
        lcm.Publish("IIWA_STATUS", robot.good(k))
    robot.tick = 40  # (its clock: tick 40 is due at its first call)
    result = drive(
        scenario, "afsnc", None, duration=0.1, start_guard=GUARD, lcm=lcm, pump=robot, log=None
    )
    assert result.reason == "done" and not result.metrics["watchdog"]["tripped"]
    # The first call handles the backlog and tick 40 (due then) at once: the start is the
    # newest, tick 40, and the gate opens 4 ticks of guard later (a tick or two later on a
    # loaded machine, where the fake robot's real-time ticks can pass while drive starts;
    # never from the backlog's oldest status, which would open it at tick 0 + 4).
    assert (40 + 4) * 5000 <= result.metrics["gate_utime"] <= (40 + 4 + 3) * 5000
    assert result.timing["sample"][-1] == 20


def test_a_stop_request_ends_the_run_with_zero_torque():
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 30

    scenario = _scenario()
    lcm = DrakeLcm("memq://")
    robot = FakeRobot(lcm, scenario.initial_state.q)
    result = drive(
        scenario,
        "afsnc",
        None,
        duration=5.0,
        start_guard=GUARD,
        lcm=lcm,
        pump=robot,
        log=None,
        stop=stop,
    )
    lcm.HandleSubscriptions(0)
    assert result.reason == "stopped" and result.exit_status == 130
    _ends_with_zero_torque(robot)


def test_drive_obeys_sigterm_while_waiting_and_writes_its_files(tmp_path):
    out = tmp_path / "drive"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "afsnc_drake",
            "drive",
            IIWA_LCM,
            "--lcm-url",
            "memq://",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert "waiting for IIWA_STATUS" in proc.stdout.readline()
    time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ending"]["reason"] == "signal" and metrics["stopped_by_signal"] == "SIGTERM"
    assert {"log.npz", "timing.npz"} <= {p.name for p in out.iterdir()}


def test_the_status_validity_of_the_messages_the_fake_robot_makes():
    # (the helper's good status is valid, so the faults above are the only bad ones)
    msg = lcmt_iiwa_status.decode(status_bytes(5000, [0.1] * 7))
    assert (
        msg.num_joints == 7 and msg.utime == 5000 and list(msg.joint_position_measured) == [0.1] * 7
    )
