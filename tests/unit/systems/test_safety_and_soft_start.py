"""The safety supervisor (systems/safety.py) and the soft start (systems/soft_start.py),
each simulated alone, with values worked out by hand; and the supervisor in ``run`` with
``interface: {kind: lcm, supervisor: true}``."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.plant import make_plant
from afsnc_drake.model.resolve import validate_scenario
from afsnc_drake.systems.safety import JointLimits, SafetySupervisor, limit_violation
from afsnc_drake.systems.soft_start import SoftStart, blend_offset

REPO = Path(__file__).resolve().parents[3]
IIWA_LCM = str(REPO / "scenarios" / "iiwa14_lcm.yaml")

LIMITS = JointLimits(
    lower=np.array([-1.0, -2.0]),
    upper=np.array([1.0, 2.0]),
    velocity=np.array([1.5, 2.0]),
    effort=np.array([10.0, 40.0]),
)


def test_the_iiwa_limits_are_read_from_its_urdf():
    scenario = load_scenario(IIWA_LCM)
    limits = JointLimits.from_plant(make_plant(scenario.plant))
    np.testing.assert_array_equal(limits.effort, [320, 320, 176, 176, 110, 40, 40])
    np.testing.assert_array_equal(
        limits.velocity, [1.4835, 1.4835, 1.7453, 1.309, 2.2689, 2.3562, 2.3562]
    )
    assert limits.upper[3] == 2.0944 and limits.lower[6] == -3.0543


def test_the_margin_narrows_every_limit():
    m = LIMITS.with_margin(0.1)
    # range 2 rad: 0.2 rad off each end; 2 x 4 rad: 0.4 rad; velocity and effort x 0.9
    np.testing.assert_allclose(m.lower, [-0.8, -1.6])
    np.testing.assert_allclose(m.upper, [0.8, 1.6])
    np.testing.assert_allclose(m.velocity, [1.35, 1.8])
    np.testing.assert_allclose(m.effort, [9.0, 36.0])
    with pytest.raises(ConfigError, match="interface.safety_margin"):
        LIMITS.with_margin(0.5)


@pytest.mark.parametrize(
    "q, v, tau, found",
    [
        ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], None),
        ([0.0, 2.5], [0.0, 0.0], [0.0, 0.0], (2, "position", 2.5, 2.0)),
        ([-1.5, 0.0], [0.0, 0.0], [0.0, 0.0], (1, "position", -1.5, -1.0)),
        ([0.0, 0.0], [0.0, -2.1], [0.0, 0.0], (2, "velocity", -2.1, 2.0)),
        ([0.0, 0.0], [0.0, 0.0], [10.5, 0.0], (1, "effort", 10.5, 10.0)),
        ([0.0, 0.0], [np.nan, 0.0], [0.0, 0.0], (1, "velocity", np.nan, 1.5)),
    ],
)
def test_limit_violation_names_the_first_joint_and_quantity(q, v, tau, found):
    got = limit_violation(LIMITS, q, v, tau)
    if found is None:
        assert got is None
    else:
        assert (got.joint, got.quantity, got.limit) == (found[0], found[1], found[3])
        np.testing.assert_equal(got.value, found[2])


def test_the_supervisor_zeroes_the_torque_at_the_violation_and_stays_latched():
    sup = SafetySupervisor(LIMITS, 0.005)
    sim = Simulator(sup)
    ctx = sim.get_mutable_context()
    state_in, tau_in = sup.GetInputPort("estimated_state"), sup.GetInputPort("requested_torque")
    tau_in.FixValue(ctx, [3.0, -4.0])
    state_in.FixValue(ctx, [0.1, 0.2, 0.5, 0.5])
    sim.Initialize()
    sim.AdvanceTo(0.010)
    np.testing.assert_array_equal(sup.GetOutputPort("torque").Eval(ctx), [3.0, -4.0])
    state_in.FixValue(ctx, [0.1, 0.2, 1.6, 0.5])  # joint 1 at 1.6 rad/s > 1.5
    np.testing.assert_array_equal(sup.GetOutputPort("torque").Eval(ctx), [0.0, 0.0])  # at once
    sim.AdvanceTo(0.020)
    state_in.FixValue(ctx, [0.1, 0.2, 0.0, 0.0])  # back inside: still stopped
    sim.AdvanceTo(0.030)
    np.testing.assert_array_equal(sup.GetOutputPort("torque").Eval(ctx), [0.0, 0.0])
    found = sup.violation(ctx)
    assert (found.joint, found.quantity, found.value, found.limit) == (1, "velocity", 1.6, 1.5)
    # seen at t = 0.010 (the time the status was given), latched by the update there
    assert found.time == pytest.approx(0.010)
    assert found.describe() == (
        "joint 1 velocity 1.6 rad/s beyond its limit 1.5 rad/s at t = 0.010 s"
    )


def test_blend_offset_by_hand():
    e0, ed0, S = np.array([0.2]), np.array([-1.0]), 0.5
    d, dd, ddd = blend_offset(e0, ed0, 0.0, S)
    assert (d[0], dd[0], ddd[0]) == (0.2, -1.0, 0.0)
    # at sigma = 1/2: h0 = 1 - 10/8 + 15/16 - 6/32 = 1/2, h1 = S (1/2 - 6/8 + 8/16 - 3/32) = S 5/32
    d, dd, _ = blend_offset(e0, ed0, 0.25, S)
    assert d[0] == pytest.approx(0.2 * 0.5 - 1.0 * 0.5 * 5 / 32)
    for tau in (0.5, 0.7):
        assert all(np.all(x == 0.0) for x in blend_offset(e0, ed0, tau, S))
    # derivative check against a central difference
    h = 1e-6
    num = (blend_offset(e0, ed0, 0.3 + h, S)[0] - blend_offset(e0, ed0, 0.3 - h, S)[0]) / (2 * h)
    assert blend_offset(e0, ed0, 0.3, S)[1][0] == pytest.approx(num[0], rel=1e-6)


def test_the_soft_start_begins_at_the_measured_state_when_the_gate_opens():
    ss = SoftStart(1, 0.005, 0.5)
    sim = Simulator(ss)
    ctx = sim.get_mutable_context()
    ref, acc = ss.GetInputPort("desired_state"), ss.GetInputPort("desired_acceleration")
    meas, gate = ss.GetInputPort("estimated_state"), ss.GetInputPort("enabled")
    ref.FixValue(ctx, [1.0, 2.0])
    acc.FixValue(ctx, [0.0])
    meas.FixValue(ctx, [0.3, 0.0])
    gate.FixValue(ctx, [0.0])
    sim.Initialize()
    sim.AdvanceTo(0.1)
    # gate closed: the measured state
    np.testing.assert_array_equal(ss.GetOutputPort("desired_state").Eval(ctx), [0.3, 0.0])
    gate.FixValue(ctx, [1.0])
    np.testing.assert_allclose(ss.GetOutputPort("desired_state").Eval(ctx), [0.3, 0.0])
    sim.AdvanceTo(0.1 + 0.25)  # half way: 1 + (-0.7) h0 + (-2) S h1 at sigma 1/2
    want = 1.0 + (-0.7) * 0.5 + (-2.0) * 0.5 * 5 / 32
    assert ss.GetOutputPort("desired_state").Eval(ctx)[0] == pytest.approx(want)
    sim.AdvanceTo(0.7)  # settled: the reference itself
    np.testing.assert_array_equal(ss.GetOutputPort("desired_state").Eval(ctx), [1.0, 2.0])


def test_run_through_lcm_with_the_supervisor_stops_and_reports(tmp_path):
    from afsnc_drake.loop.assembly import build_closed_loop
    from afsnc_drake.loop.simulation import run_loop

    scenario = load_scenario(IIWA_LCM)
    scenario.duration = 0.3
    scenario.interface.supervisor = True
    scenario.interface.safety_margin = 0.2  # joint 4: 0.8 x 1.309 = 1.047 rad/s
    scenario.controllers.afsnc.delay_compensation = 0  # the unsafe default of the issue
    validate_scenario(scenario)
    result = run_loop(build_closed_loop(scenario, "afsnc"))
    stop = result.metrics["safety_stop"]
    assert stop["tripped"] and stop["violation"]["quantity"] in ("velocity", "effort")
    # without the supervisor the metrics have no such entry (and the run is as before)
    scenario.interface.supervisor = False
    assert "safety_stop" not in run_loop(build_closed_loop(scenario, "afsnc")).metrics
