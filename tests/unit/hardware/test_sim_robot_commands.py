"""sim-robot against a fake controller (issue 21, item 6): every command checked (bad bytes
dropped and counted, never an error), the zero commands applied, a command expiring after
``command_expire`` (then drake-iiwa-driver's PD hold, or zero), on the in-process bus and,
where multicast works, as two processes over udpm with ttl=0 (docs/HARDWARE.md, "Faults on
the wire")."""

import json
import math
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_command
from helpers.fake_controller import torque_command
from pydrake.lcm import DrakeLcm

from afsnc_drake.cli.app import main
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.hardware.nodes import SimRobotNode
from afsnc_drake.hardware.sim_robot import sim_robot
from afsnc_drake.systems.iiwa_command import (
    DRIVER_HOLD_KD,
    DRIVER_HOLD_KP,
    check_command,
    hold_spectral_radius,
    sampled_hold_gains,
)

REPO = Path(__file__).resolve().parents[3]
IIWA_LCM = str(REPO / "scenarios" / "iiwa14_lcm.yaml")
T = 0.005
GOOD = [9.9, 7.7, 0.0, 0.0, 0.0, 0.0, 0.0]


# --- the check of one message, by hand ----------------------------------------------------------
def _bad_messages():
    good = torque_command(GOOD).encode()
    nan = torque_command([math.nan, *GOOD[1:]]).encode()
    inf = torque_command([*GOOD[:6], math.inf]).encode()
    with_positions = lcmt_iiwa_command()
    with_positions.num_joints, with_positions.joint_position = 3, [0.0] * 3
    with_positions.num_torques, with_positions.joint_torque = 7, GOOD
    return {
        "empty": (b"", "undecodable"),
        "random bytes": (bytes(range(7, 200)), "undecodable"),
        "cut short": (good[:-5], "undecodable"),
        "one byte too many": (good + b"\0", "undecodable"),
        "wrong fingerprint": (b"\0" * 8 + good[8:], "undecodable"),
        # num_joints = 2**31 - 1 in the header: the decoder cannot read that many
        "huge num_joints": (good[:16] + struct.pack(">i", 2**31 - 1) + good[20:], "undecodable"),
        "6 torques": (torque_command(GOOD[:6]).encode(), "num_torques"),
        "8 torques": (torque_command([*GOOD, 1.0]).encode(), "num_torques"),
        "num_torques 0 (no torque)": (torque_command([]).encode(), "num_torques"),
        "3 positions": (with_positions.encode(), "num_joints"),
        "NaN torque": (nan, "nonfinite"),
        "inf torque": (inf, "nonfinite"),
    }


@pytest.mark.parametrize("case", list(_bad_messages()))
def test_a_bad_command_is_refused_with_its_reason(case):
    data, reason = _bad_messages()[case]
    assert check_command(data, 7) == (None, reason)


def test_a_good_command_passes_whatever_its_utime():
    for utime in (0, -1, 10**15):
        torque, reason = check_command(torque_command(GOOD, utime=utime).encode(), 7)
        assert reason == "" and torque.tolist() == GOOD


# --- the hold gains -----------------------------------------------------------------------------
def test_the_drivers_hold_gains_diverge_on_the_urdf_at_5_ms_and_the_scaled_ones_do_not():
    node = SimRobotNode(load_scenario(IIWA_LCM), DrakeLcm("memq://"))
    M = node.plant.CalcMassMatrix(node.plant.CreateDefaultContext())
    # by hand, joint 7 alone: the damping multiplies v by 1 - kd T / M_77 each tick
    assert abs(1 - DRIVER_HOLD_KD[6] * T / M[6, 6]) > 100
    assert hold_spectral_radius(M, T, DRIVER_HOLD_KP, DRIVER_HOLD_KD) > 1
    kp, kd = sampled_hold_gains(M, T, DRIVER_HOLD_KP, DRIVER_HOLD_KD)
    assert hold_spectral_radius(M, T, kp, kd) < 0.99
    assert np.all(kp <= DRIVER_HOLD_KP) and np.all(kd <= DRIVER_HOLD_KD) and np.all(kd > 0)
    # a 1-joint arm of inertia 1 with the driver's joint-1 gains is kept as it is (50 * T < 1)
    kp1, kd1 = sampled_hold_gains([[1.0]], T, [1000.0], [50.0])
    assert (kp1[0], kd1[0]) == (1000.0, 50.0)


# --- the node stepped against hand-made messages (memq, one process) --------------------------
class _Bench:
    """A SimRobotNode and a fake controller on one in-process bus, stepped by hand."""

    def __init__(self, **options):
        self.scenario = load_scenario(IIWA_LCM)
        self.lcm = DrakeLcm("memq://")
        self.node = SimRobotNode(self.scenario, self.lcm, **options)

    def step(self, data=None):
        """Publishes ``data`` (bytes) if given, then one robot tick."""
        if data is not None:
            self.lcm.Publish("IIWA_COMMAND", data)
        self.lcm.HandleSubscriptions(0)
        self.node.sample()

    def logs(self):
        return self.node.logs()


def test_bad_commands_are_dropped_and_counted_and_the_last_good_one_stays():
    bench = _Bench()
    bench.step()  # t = 0: no command yet
    for _ in range(4):
        bench.step(torque_command(GOOD).encode())
    bad = _bad_messages()
    for data, _ in bad.values():
        bench.step(data)  # one bad message a tick: never raises
    report = bench.node.command_report()
    assert report["checked"] == 4 + len(bad) and report["accepted"] == 4
    expected = {}
    for _, reason in bad.values():
        expected[reason] = expected.get(reason, 0) + 1
    assert report["dropped"] == expected
    logs = bench.logs()
    # the ticks of the bad messages (12 ticks, 60 ms > command_expire) apply the last good
    # command until it is 0.05 s old, then the hold
    t, tau = logs["t"], logs["tau"]
    received = 4 * T  # the last good command's tick
    applying = (t > received - 1e-9) & (t <= received + 0.05 + 1e-9)
    np.testing.assert_array_equal(tau[applying], np.broadcast_to(GOOD, tau[applying].shape))
    assert report["expired"] == 1 and report["holding"]


def test_the_zero_commands_are_applied_at_the_next_tick():
    bench = _Bench()
    bench.step()
    for _ in range(3):
        bench.step(torque_command(GOOD).encode())
    bench.step(torque_command([0.0] * 7).encode())
    bench.step()
    tau = bench.logs()["tau"]
    assert tau[3].tolist() == GOOD and tau[4].tolist() == [0.0] * 7


def test_a_command_expires_after_command_expire_then_the_arm_is_held_at_rest():
    bench = _Bench()
    bench.step()
    for _ in range(20):  # 0.1 s of 9.9 / 7.7 N m: the arm moves
        bench.step(torque_command(GOOD).encode())
    last = 20 * T
    for _ in range(400):  # then silence for 2 s
        bench.step()
    logs = bench.logs()
    t, tau, q, v = logs["t"], logs["tau"], logs["q"], logs["v"]
    fresh = (t > last - 1e-9) & (t <= last + 0.05 + 1e-9)
    np.testing.assert_array_equal(tau[fresh], np.broadcast_to(GOOD, tau[fresh].shape))
    k = int(np.argmax(t > last + 0.05 + 1e-9))  # the first tick beyond the lifetime
    kp, kd = _hold_gains_of(bench.node)
    # the hold at its first tick: the position error is zero, the torque is -kd v
    # (computed 1e-6 T after the tick whose state is logged: a difference of |dv/dt| 5 ns)
    np.testing.assert_allclose(tau[k], -kd * v[k], rtol=1e-5)
    # and then -kp (q - q_hold) - kd v, q_hold = q at that tick
    np.testing.assert_allclose(tau[k + 5], -kp * (q[k + 5] - q[k]) - kd * v[k + 5], rtol=1e-5)
    # at rest: the speeds and the torque fall below 1 % of their peaks in the hold
    assert np.abs(v[-20:]).max() < 0.01 * np.abs(v[k:]).max()
    assert np.abs(tau[-20:]).max() < 0.01 * np.abs(tau[k:]).max()
    report = bench.node.command_report()
    assert report["expired"] == 1 and report["holding"]


def _hold_gains_of(node):
    M = node.plant.CalcMassMatrix(node.plant.CreateDefaultContext())
    return sampled_hold_gains(M, T, DRIVER_HOLD_KP, DRIVER_HOLD_KD)


def test_expire_action_zero_applies_zero_torque_and_a_fresh_command_resumes():
    bench = _Bench(command_expire=0.02, expire_action="zero")
    bench.step()
    bench.step(torque_command(GOOD).encode())
    for _ in range(10):
        bench.step()
    bench.step(torque_command([1.0] * 7).encode())
    bench.step()
    tau = bench.logs()["tau"]  # row k: the torque over [k T, (k + 1) T)
    assert np.all(tau[0] == 0.0)  # before the first command: zero, not a hold
    # received at T, applied while at most 0.02 s old: over [T, 6 T)
    assert tau[1].tolist() == GOOD and tau[5].tolist() == GOOD
    assert np.all(tau[6:12] == 0.0)
    assert tau[12].tolist() == [1.0] * 7
    assert bench.node.command_report()["expired"] == 1


def test_sim_robot_reports_its_commands_in_metrics(tmp_path):
    scenario = load_scenario(IIWA_LCM)
    lcm = DrakeLcm("memq://")
    sent = []

    def stop():  # (called at every tick: the first sends one bad message)
        if not sent:
            sent.append(lcm.Publish("IIWA_COMMAND", b"garbage"))
        return False

    warnings = []
    result = sim_robot(
        scenario, None, duration=0.1, lcm=lcm, log=None, warn=warnings.append, stop=stop
    )
    commands = result.metrics["commands"]
    assert commands["checked"] == 1 and commands["dropped"]["undecodable"] == 1
    assert result.metrics["command_expire_s"] == 0.05
    assert any("dropped a bad IIWA_COMMAND" in w for w in warnings)
    result.save(tmp_path)
    assert json.loads((tmp_path / "metrics.json").read_text())["commands"]["accepted"] == 0


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_a_bad_command_expire_is_a_one_line_error(tmp_path, capsys, value):
    out = tmp_path / "o"
    argv = ["sim-robot", IIWA_LCM, "--out", str(out), "--command-expire", value]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("afsnc-drake: error: --command-expire")
    assert not out.exists()


# --- two processes over udpm (ttl=0) -----------------------------------------------------------
def _multicast_works(url):
    try:
        a, b = DrakeLcm(url), DrakeLcm(url)
    except Exception as exc:  # noqa: BLE001 (whatever the machine says)
        return f"no LCM on {url}: {exc}"
    got = []
    b.Subscribe("PROBE", got.append)
    for _ in range(5):
        a.Publish("PROBE", b"x")
        b.HandleSubscriptions(50)
    return None if got else "UDP multicast delivers nothing on this machine"


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_sim_robot_stops_applying_a_killed_controllers_torque(tmp_path, sig):
    url = f"udpm://239.255.76.67:{_free_port()}?ttl=0"
    why = _multicast_works(url)
    if why is not None:
        pytest.skip(why)
    env = {"PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1", "PATH": "/usr/bin:/bin"}
    robot = subprocess.Popen(
        [sys.executable, "-m", "afsnc_drake", "sim-robot", IIWA_LCM, "--lcm-url", url,
         "--duration", "inf", "--out", str(tmp_path / "robot")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    assert "waiting for IIWA_COMMAND" in robot.stdout.readline()
    fake = subprocess.Popen(
        [sys.executable, str(REPO / "tests" / "helpers" / "fake_controller.py"), url,
         "--torque", *map(str, GOOD)],
        stdout=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    assert "first command" in robot.stdout.readline()
    time.sleep(0.3)
    fake.send_signal(sig)
    fake.wait(timeout=30)
    time.sleep(2.5)
    robot.send_signal(signal.SIGTERM)
    _, err = robot.communicate(timeout=60)
    with np.load(tmp_path / "robot" / "log.npz") as log:
        t, tau = log["t"], log["tau"]
    metrics = json.loads((tmp_path / "robot" / "metrics.json").read_text())
    assert metrics["commands"]["accepted"] >= 1
    good = np.flatnonzero(np.all(tau == GOOD, axis=1))
    last = good[-1]  # the last tick of the fake's torque
    assert t.size - last > 50  # the robot ran on for more than 0.25 s after it
    if sig == signal.SIGTERM:  # its three zero commands: applied
        assert np.any(np.all(tau[last + 1 :] == 0.0, axis=1))
    # then nothing more comes: the command expires, the hold brings the arm to rest
    assert metrics["commands"]["expired"] >= 1 and "command expired" in err
    assert metrics["commands"]["holding"]
    assert np.abs(tau[-20:]).max() < 0.1 * np.abs(tau[last + 1 :]).max()
