"""The real-robot path through Drake's iiwa LCM interface (afsnc_drake.systems.watchdog,
afsnc_drake.loop.lcm_link, afsnc_drake.loop.lcm_loop, afsnc_drake.hardware.nodes,
afsnc_drake.hardware.drive; docs/HARDWARE.md): the start-up gate and watchdog, the loop
through LCM messages on memq://, the drive and sim-robot building blocks against each
other, and the commands."""

from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from afsnc_drake.cli.app import main
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.core.metrics import rms
from afsnc_drake.hardware.nodes import ControllerNode, SimRobotNode
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.lcm_loop import STATUS_LEAD, LcmClosedLoop, add_lcm_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.systems.watchdog import StatusWatchdog, status_is_valid

REPO = Path(__file__).resolve().parents[3]
IIWA_LCM = str(REPO / "scenarios" / "iiwa14_lcm.yaml")


def _status(n=7, utime=0, q=0.0, v=0.0):
    msg = lcmt_iiwa_status()
    msg.utime = utime
    msg.num_joints = n
    for name in (
        "joint_position_commanded",
        "joint_position_ipo",
        "joint_torque_measured",
        "joint_torque_commanded",
        "joint_torque_external",
    ):
        setattr(msg, name, [0.0] * n)
    msg.joint_position_measured = list(np.broadcast_to(q, n).astype(float))
    msg.joint_velocity_estimated = list(np.broadcast_to(v, n).astype(float))
    return msg


# --- the gate and the watchdog -----------------------------------------------------------
@pytest.mark.parametrize(
    "msg, valid",
    [
        (lcmt_iiwa_status(), False),  # what a subscriber holds before the first message
        (_status(utime=-1), False),  # drake-iiwa-driver before its clock sync
        (_status(n=6), False),
        (_status(q=np.nan), False),
        (_status(utime=0), True),  # the simulated robot's first message, at t = 0
    ],
)
def test_status_validity(msg, valid):
    assert status_is_valid(msg, 7) is valid


class _Gate:
    """A StatusWatchdog simulated alone, its input message set between steps."""

    def __init__(self, watchdog=0.02, start_delay=0.0):
        self.trips = []
        self.gate = StatusWatchdog(
            2, 0.005, watchdog, start_delay, on_trip=lambda t, g: self.trips.append(t)
        )
        self.sim = Simulator(self.gate)
        self.context = self.sim.get_mutable_context()
        self.feed(lcmt_iiwa_status())
        self.sim.Initialize()

    def feed(self, msg):
        self.gate.get_input_port().FixValue(self.context, AbstractValue.Make(msg))

    def step(self, t):
        """Runs the updates up to and including the one at ``t`` (a message fed before
        is seen by it, as in a loop where messages are handled before the samples)."""
        self.sim.AdvanceTo(t + 1e-9)

    def enabled(self):
        return self.gate.GetOutputPort("enabled").Eval(self.context)[0]

    def report(self):
        return self.gate.report(self.context)


def test_gate_is_closed_until_the_first_valid_status():
    g = _Gate()
    g.step(0.05)
    assert g.enabled() == 0.0 and g.report()["messages"] == 0
    g.feed(_status(n=2, utime=-1))
    g.step(0.055)
    assert g.enabled() == 0.0 and g.report()["invalid_messages"] == 1
    g.feed(_status(n=2, utime=0))
    assert g.enabled() == 1.0  # seen as soon as it is delivered, before an update
    g.step(0.06)
    assert g.enabled() == 1.0 and g.report()["first_status_time"] == pytest.approx(0.06)


def test_watchdog_trips_after_the_gap_and_stays_tripped():
    g = _Gate(watchdog=0.02)
    for k in range(10):  # a status every 5 ms, delivered before each sample
        g.feed(_status(n=2, utime=5000 * k))
        g.step(0.005 * k)
    assert g.enabled() == 1.0
    last = 0.045
    g.step(last + 0.02)  # a gap of exactly the watchdog time: still on
    assert g.enabled() == 1.0 and g.trips == []
    g.step(last + 0.025)
    assert g.enabled() == 0.0
    assert g.report()["tripped"] and g.report()["trip_time"] == pytest.approx(last + 0.025)
    assert g.trips == [pytest.approx(last + 0.025)]
    g.feed(_status(n=2, utime=999_000))  # the link comes back: no re-arming
    g.step(0.1)
    assert g.enabled() == 0.0 and len(g.trips) == 1  # reported once


def test_start_delay_keeps_the_gate_closed():
    g = _Gate(watchdog=1.0, start_delay=0.02)
    for k in range(8):
        g.feed(_status(n=2, utime=5000 * k))
        g.step(0.005 * k)
        assert g.enabled() == (1.0 if k >= 4 else 0.0)


# --- the whole loop through LCM in one diagram (run with interface.kind: lcm) ------------------
def _lcm_scenario(duration, **controller):
    scenario = load_scenario(IIWA_LCM)
    scenario.duration = duration
    for key, value in controller.items():
        setattr(scenario.controllers.afsnc, key, value)
    return scenario


def test_add_closed_loop_dispatches_to_the_lcm_loop():
    loop = build_closed_loop(_lcm_scenario(0.1), "afsnc")
    assert isinstance(loop, LcmClosedLoop)
    names = {s.get_name() for s in loop.diagram.GetSystems()}
    assert {"iiwa_status_receiver", "iiwa_command_sender", "sim_iiwa_driver"} <= names
    # The controller's inputs come from the LCM side, never from the plant directly.
    feeds = {
        dest.get_input_port(int(i)).get_name(): src.get_name()
        for (dest, i), (src, _) in loop.diagram.connection_map().items()
        if dest is loop.controller
    }
    assert feeds["enabled"] == "status_watchdog"
    assert feeds["estimated_state"] == "afsnc_delay_compensator"
    plant_out = [
        dest.get_name()
        for (dest, _), (src, _) in loop.diagram.connection_map().items()
        if src is loop.plant
    ]
    assert loop.controller.get_name() not in plant_out


@pytest.fixture(scope="module")
def first_samples():
    """0.03 s of the LCM loop, without delay compensation (the raw controller)."""
    scenario = _lcm_scenario(0.03, delay_compensation=0)
    loop = build_closed_loop(scenario, "afsnc")
    sim = Simulator(loop.diagram)
    result = run_loop(loop, sim, true_f=False)
    return loop, sim, result


def test_no_torque_and_no_adaptation_before_the_first_status(first_samples):
    loop, sim, result = first_samples
    # The first status is published at T - STATUS_LEAD: the sample at t = 0 has none.
    assert result.t[0] == 0.0 and STATUS_LEAD < result.t[1]
    np.testing.assert_array_equal(result.tau[0], np.zeros(7))
    assert np.all(result.tau[1] != 0.0)
    # W_1 = W_0 = 0 (sample 0 did not adapt), so f_hat_1 = W_1^T phi = 0; then it adapts.
    np.testing.assert_array_equal(result.f_hat[:2], np.zeros((2, 7)))
    assert np.all(result.f_hat[2] != 0.0)
    report = loop.watchdog_report(sim.get_context())
    assert report["first_status_time"] == pytest.approx(0.005)
    assert not report["tripped"]


def test_without_the_gate_the_first_sample_sees_the_receivers_zeros():
    # The unguarded set-up of the issue: q = 0 before the first message, so the first
    # sample commands a torque far beyond the effort limits (1644 N m on joint 2).
    builder = DiagramBuilder()
    loop = add_lcm_closed_loop(builder, _lcm_scenario(0.01, delay_compensation=0), gate=False)
    loop.diagram = builder.Build()
    unguarded = run_loop(loop, true_f=False)
    limits = np.array([320, 320, 176, 176, 110, 40, 40])
    assert np.abs(unguarded.tau[0, 1]) > 1000.0
    assert np.any(np.abs(unguarded.tau[0]) > limits)


def test_first_torques_after_the_first_status_are_inside_the_limits(first_samples):
    loop, sim, result = first_samples
    limits = np.array([320, 320, 176, 176, 110, 40, 40])
    assert np.all(np.abs(result.tau) < 0.25 * limits)


class _MidSample(LeafSystem):
    """Records a vector input half-way through each period."""

    def __init__(self, n, T):
        LeafSystem.__init__(self)
        self.rows = []
        self._in = self.DeclareVectorInputPort("u", n)
        self.DeclarePeriodicPublishEvent(
            T, T / 2, lambda ctx: self.rows.append(self._in.Eval(ctx).copy())
        )


def test_round_trip_costs_one_sample():
    # Without gravity compensation the applied actuation over [t_k, t_(k+1)) is exactly
    # the torque the controller computed at t_(k-1).
    scenario = _lcm_scenario(0.05, delay_compensation=0)
    builder = DiagramBuilder()
    loop = add_lcm_closed_loop(builder, scenario, "afsnc", gravity_compensation=False)
    probe = builder.AddSystem(_MidSample(7, 0.005))
    builder.Connect(loop.robot.driver.GetOutputPort("actuation"), probe.get_input_port())
    loop.diagram = builder.Build()
    result = run_loop(loop, true_f=False)
    applied = np.array(probe.rows)[: result.tau.shape[0]]
    np.testing.assert_array_equal(applied[0], np.zeros(7))  # nothing has arrived
    np.testing.assert_allclose(applied[1:], result.tau[:-1], rtol=1e-12, atol=1e-12)


def test_lcm_loop_reads_the_state_published_just_before_the_sample():
    # The controller's estimated state at t_k is the plant's state at t_k - STATUS_LEAD.
    scenario = _lcm_scenario(0.05, delay_compensation=0)
    builder = DiagramBuilder()
    loop = add_lcm_closed_loop(builder, scenario, "afsnc", gravity_compensation=False)
    received = LogVectorOutput(loop.io.measured_state, builder, 0.005)
    loop.diagram = builder.Build()
    sim = Simulator(loop.diagram)
    result = run_loop(loop, sim, true_f=False)
    got = received.FindLog(sim.get_context()).data().T[1 : result.t.size]
    true = np.hstack([result.q, result.v])[1:]
    v = np.abs(result.v[1:]).max()
    np.testing.assert_allclose(got[:, :7], true[:, :7], atol=2 * v * STATUS_LEAD)
    assert not np.array_equal(got, true)  # it is the earlier state, not the same


# --- drive and sim-robot building blocks against each other (memq://, stepped) -----------------
def _alternate(scenario, steps, stop_status_at=None, gravity_compensation=False):
    lcm = DrakeLcm("memq://")
    robot = SimRobotNode(scenario, lcm, gravity_compensation)
    trips = []
    ctrl = ControllerNode(scenario, "afsnc", lcm, on_trip=lambda t, g: trips.append(t))
    weights, xi = [], []
    for _ in range(steps):
        lcm.HandleSubscriptions(0)
        silent = stop_status_at is not None and robot.k * robot.T >= stop_status_at - 1e-9
        robot.sample(publish=not silent)
        lcm.HandleSubscriptions(0)
        ctrl.sample()
        c = ctrl.controller.GetMyContextFromRoot(ctrl.context)
        weights.append(ctrl.controller.GetOutputPort("rbf_weights").Eval(c).copy())
        xi.append(ctrl.controller.GetOutputPort("adaptive_gain").Eval(c)[0])
    return ctrl, robot, np.array(weights), np.array(xi), trips


def test_drive_and_sim_robot_blocks_track_like_the_direct_delayed_loop():
    duration = 3.0
    scenario = load_scenario(IIWA_LCM)
    scenario.duration = duration
    ctrl, robot, _, _, _ = _alternate(scenario, int(duration / 0.005) + 2)
    logs = ctrl.logs()
    direct = load_scenario("scenarios/iiwa14.yaml")
    direct.duration = duration
    direct.faults.actuation_delay = 1
    direct.controllers.afsnc.delay_compensation = 1
    reference = run_loop(build_closed_loop(direct, "afsnc"), true_f=False)
    N = reference.t.size
    through_lcm = rms(logs["qd"][:N] - logs["q"][:N])
    assert np.all(through_lcm <= 2.0 * np.array(reference.metrics["rms"]))


def test_watchdog_zeroes_the_torque_and_freezes_adaptation_when_status_stops():
    scenario = load_scenario(IIWA_LCM)
    T, stop, watchdog = 0.005, 0.5, scenario.interface.watchdog
    ctrl, robot, W, xi, trips = _alternate(scenario, 140, stop_status_at=stop)
    logs = ctrl.logs()
    t, tau = logs["t"], logs["tau"]
    running = t < stop
    assert np.all(np.any(tau[running & (t > 0)] != 0.0, axis=1))
    zero = np.all(tau == 0.0, axis=1)
    first_zero = t[np.argmax(zero & (t >= stop))]
    # the last status was at t = stop - T; zero torque from the first sample beyond the
    # watchdog time, and from then on
    assert stop - T + watchdog < first_zero <= stop - T + watchdog + T + 1e-9
    assert np.all(zero[t >= first_zero])
    k0 = int(round(first_zero / T))
    np.testing.assert_array_equal(W[k0:], np.broadcast_to(W[k0], W[k0:].shape))  # frozen
    assert np.any(W[k0 - 1] != W[k0 - 2])  # it was adapting before
    report = ctrl.watchdog_report()
    assert report["tripped"] and report["trip_time"] == pytest.approx(first_zero)
    assert trips == [pytest.approx(first_zero)]


# --- the commands ------------------------------------------------------------------------------
def test_run_writes_the_usual_files_through_lcm(tmp_path):
    yaml = tmp_path / "lcm.yaml"
    yaml.write_text(Path(IIWA_LCM).read_text().replace("duration: 20.0", "duration: 0.2"))
    assert main(["run", str(yaml), "--out", str(tmp_path / "out")]) == 0
    with np.load(tmp_path / "out" / "log.npz") as log:
        assert {"t", "q", "v", "qd", "vd", "tau", "s", "f_hat", "f", "xi"} <= set(log.files)
        assert log["t"].size == 41


def test_watchdog_is_not_armed_before_the_gate_opens():
    g = _Gate(watchdog=0.02, start_delay=0.1)
    g.feed(_status(n=2, utime=0))
    g.step(0.0)
    g.step(0.08)  # no new status for 0.08 s, but the gate (0.1 s) has not opened: no trip
    assert g.trips == [] and not g.report()["tripped"]
    g.step(0.1)  # the gate's time: armed now, the status 0.1 s old on both clocks
    assert g.report()["tripped"] and g.trips == [pytest.approx(0.1)]


def test_watchdog_spares_a_controller_whose_clock_jumps_to_fresh_status():
    # The false trip at t = 0.060 s: drive took its first status (utime 0) and
    # then, held up, found one stamped 70 ms later; its diagram then runs the updates
    # of 0.005 ... 0.070 s with that one message. On the local clock nothing new came
    # after 0.005 s (the old watchdog tripped at 0.060 s); on the robot's clock the
    # message is from 0.070 s: not stale.
    g = _Gate(watchdog=0.05)
    g.feed(_status(n=2, utime=0))
    g.step(0.0)
    g.feed(_status(n=2, utime=70000))
    g.step(0.070)
    assert not g.report()["tripped"] and g.enabled() == 1.0


def test_watchdog_trips_when_the_status_is_old_on_both_clocks():
    # The robot stops after its status of 5 ms: the first update more than 0.05 s after
    # it on both clocks is 0.060 s.
    g = _Gate(watchdog=0.05)
    g.feed(_status(n=2, utime=0))
    g.step(0.0)
    g.feed(_status(n=2, utime=5000))
    g.step(0.005)
    g.step(0.070)
    assert g.report()["tripped"] and g.report()["trip_time"] == pytest.approx(0.060)
