"""run_loop's divergence guards: the controller's per-sample check, the integrator's
minimum step between samples, and the optional per-step monitor; and runs of one loop
on several simulators."""

import time

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

import afsnc_drake.systems.controllers as controllers
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import ConfigError, SimulationDiverged
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.systems.controller_state import parse_divergence
from afsnc_drake.systems.controllers import AfsncController

T = 0.005


def _printed_at_5ms(duration=1.0):
    sc = load_scenario("scenarios/paper_printed_5ms.yaml")
    sc.duration = duration
    return sc


def _divergence(mode):
    loop = build_closed_loop(_printed_at_5ms(), "afsnc")
    with pytest.raises(SimulationDiverged) as info:
        run_loop(loop, monitor=mode)
    return info.value


def test_per_sample_check_is_at_most_one_period_after_the_per_step_monitor():
    step, sample = _divergence("step"), _divergence("sample")
    assert step.joint == sample.joint
    assert 0.0 <= sample.time - step.time <= T + 1e-12
    # A sample time, k T.
    assert sample.time / T == pytest.approx(round(sample.time / T), abs=1e-9)


@pytest.mark.parametrize("mode", ["sample", "off", True, False])
def test_every_mode_stops_the_printed_gains_within_0_06_s(mode):
    assert _divergence(mode).time < 0.06


def test_minimum_step_alone_stops_a_blow_up_between_samples(monkeypatch):
    # With the per-sample check switched off, the state blows up within a period and
    # the integrator's minimum step ends the run (without it the run crawls: >1e6 steps
    # for 5 ms of simulated time).
    # (The numpy step reads these bounds; the compiled one has them built in.)
    monkeypatch.setattr(controllers, "STATE_SAFE_SQ", np.inf)
    monkeypatch.setattr(controllers, "TORQUE_SAFE_SQ", np.inf)
    loop = build_closed_loop(_printed_at_5ms(), "afsnc", "numpy")
    wall = time.perf_counter()
    with pytest.raises(SimulationDiverged, match="integrator failed") as info:
        run_loop(loop)
    assert time.perf_counter() - wall < 30.0  # not a crawl (it takes ~1 s)
    assert 0.05 < info.value.time < 0.1


def test_unknown_monitor_mode_is_refused():
    loop = build_closed_loop(_printed_at_5ms(0.01), "afsnc")
    with pytest.raises(ConfigError, match="monitor"):
        run_loop(loop, monitor="sometimes")


@pytest.mark.parametrize(
    "q, v, joint, word",
    [
        ([0.0, 2e3], [0.0, 0.0], 1, "|q|"),
        ([0.0, 0.0], [-1.5e3, 0.0], 0, "|v|"),
    ],
)
def _stopped(ctrl, x, xd):
    """Runs the controller alone with fixed inputs; returns the divergence it reports."""
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, x)
    ctrl.GetInputPort("desired_state").FixValue(ctx, xd)
    ctrl.GetInputPort("desired_acceleration").FixValue(ctx, np.zeros(2))
    sim.Initialize()
    status = sim.AdvanceTo(0.1)
    assert status.reason() == status.reason().kReachedTerminationCondition
    assert ctx.get_time() == 0.0  # the first sample found it
    return parse_divergence(status.return_time(), status.message())


@pytest.mark.parametrize("step", ["numpy", "compiled"])
@pytest.mark.parametrize(
    "q, v, joint, word",
    [
        ([0.0, 2e3], [0.0, 0.0], 1, "|q|"),
        ([0.0, 0.0], [-1.5e3, 0.0], 0, "|v|"),
    ],
)
def test_controller_alone_stops_at_a_state_beyond_the_limits(q, v, joint, word, step):
    if step == "compiled" and not controllers._kernel.available():
        pytest.skip("no compiled step")
    found = _stopped(AfsncController(2, step=step), np.concatenate([q, v]), np.zeros(4))
    assert found.time == 0.0
    assert found.joint == joint and word in found.message


@pytest.mark.parametrize("step", ["numpy", "compiled"])
def test_controller_alone_stops_at_an_absurd_torque(step):
    # tau = (K1 + xi0) s + K2 sgn(s) with s = 20 e for e = 5e4 rad on joint 2 only is
    # (15 + 10) * 20 * 5e4 + 1 > 1e6 N m, while q, v stay within the limits (qd is the
    # reference, not checked).
    if step == "compiled" and not controllers._kernel.available():
        pytest.skip("no compiled step")
    ctrl = controllers.NnsmacController(2, step=step)
    found = _stopped(ctrl, np.zeros(4), [0.0, 5e4, 0.0, 0.0])
    assert found.joint == 1 and "|tau|" in found.message


def test_alternating_simulators_give_identical_runs():
    """Nothing of a run is kept on the systems: runs with two simulators of one loop,
    alternating, are bit-identical."""
    sc = load_scenario("paper")
    sc.duration = 0.5
    loop = build_closed_loop(sc, "afsnc")
    a, b = Simulator(loop.diagram), Simulator(loop.diagram)
    runs = [run_loop(loop, sim) for sim in (a, b, a, Simulator(loop.diagram))]
    for other in runs[1:]:
        np.testing.assert_array_equal(other.tau, runs[0].tau)
        np.testing.assert_array_equal(other.q, runs[0].q)
