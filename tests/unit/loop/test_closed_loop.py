"""The closed loop: sampled-data hold, initial torque, other arms, determinism, and the
paper scenario's RMS against an independent implementation of the spec."""

import numpy as np
import pytest
from helpers.scenarios import short_scenario
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from afsnc_drake.config.scenario import (
    InitialState,
    PlantConfig,
    ReferenceConfig,
    Scenario,
    Sinusoidal,
)
from afsnc_drake.loop.assembly import add_closed_loop, set_initial_conditions
from afsnc_drake.loop.simulation import simulate

T = 0.005


def fine_torque_log(kind, duration=0.1, fine=T / 8):
    """Runs the paper loop and logs the commanded torque 8 times per control period."""
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, short_scenario(duration), kind)
    logger = LogVectorOutput(loop.controller.GetOutputPort("generalized_force"), builder, fine)
    loop.diagram = builder.Build()
    sim = Simulator(loop.diagram)
    set_initial_conditions(loop, sim.get_mutable_context())
    sim.Initialize()
    sim.AdvanceTo(duration)
    log = logger.FindLog(sim.get_context())
    return log.sample_times(), log.data().T


@pytest.mark.parametrize("kind", ["smc", "afsnc"])
def test_torque_is_held_between_updates(kind):
    t, tau = fine_torque_log(kind)
    # A sample exactly at t_k is logged before the update at t_k: leave those out.
    k = np.floor(t / T + 1e-9).astype(int)
    inside = np.abs(t / T - np.round(t / T)) > 1e-6
    for interval in np.unique(k[inside]):
        rows = tau[inside & (k == interval)]
        assert np.all(rows == rows[0]), f"torque varies inside interval {interval}"
    # ... and it does change from one interval to the next.
    firsts = np.array([tau[inside & (k == i)][0] for i in np.unique(k[inside])])
    assert np.any(np.diff(firsts, axis=0) != 0)


@pytest.mark.parametrize("kind", ["smc", "nnsmc", "nnsmac", "afsnc"])
def test_the_sample_at_t0_acts_from_t0(kind):
    # The update at t = 0 is processed at the start of the first step (Drake's
    # ZeroOrderHold pattern), so the plant sees tau_0 over (0, T): a logger exactly at
    # t = 0 records the held value from before it (zero), every later time inside the
    # first period the sample's torque.
    t, tau = fine_torque_log(kind, duration=0.01)
    first = (t > 0) & (t < T - 1e-9)
    assert t[0] == 0.0 and np.all(tau[0] == 0.0)
    assert np.all(tau[first] != 0.0) and np.all(tau[first] == tau[first][0])


def test_result_rows_are_aligned_with_control_instants():
    # Row k holds tau_k computed from x(t_k): at t = 0, that is the first update's torque,
    # 25 s + sgn(s) for AFSNC with s from the initial error (see test_controllers).
    r = simulate(short_scenario(0.05), "afsnc")
    np.testing.assert_allclose(r.t, np.arange(11) * T, atol=1e-15)
    s0 = np.array([0.0, 0.05]) + 20 * np.array([0.01, 0.09]) + 3 * np.array([0.01, 0.09]) ** 0.6
    np.testing.assert_allclose(r.tau[0], 25 * s0 + 1, rtol=1e-12)
    np.testing.assert_allclose(r.s[0], s0, rtol=1e-12)
    np.testing.assert_allclose(r.q[0], [0.09, -0.09])


def test_same_class_drives_a_three_joint_arm(three_link_urdf):
    # The light distal links make the largest eigenvalue of M^-1 about 21.5 /(kg m^2):
    # (K1 + xi) T lambda_max must stay well below 2 for the sampled loop, so this arm
    # runs at T = 1 ms (0.54) rather than 5 ms (2.7, where it chatters wildly).
    scenario = Scenario(
        duration=4.0,
        control_period=0.001,
        plant=PlantConfig(model=three_link_urdf, viscous_friction=0.0, coulomb_friction=0.0),
        initial_state=InitialState(q=np.array([0.05, -0.05, 0.02]), v=np.zeros(3)),
        reference=ReferenceConfig(
            amplitude=0.1, frequency=0.5, phase=[np.pi / 2, 0, 0], offset=0.0
        ),
        disturbance=Sinusoidal(offset=0.5, amplitude=0.4, frequency=1.0, phase=0.0),
    )
    r = simulate(scenario, "afsnc")
    assert r.q.shape == (4001, 3)
    # It tracks: after the transient the error is a small fraction of the 0.1 rad motion.
    assert np.all(np.array(r.metrics["rms_late"]) < 0.005)


def test_two_runs_give_identical_logs():
    a = simulate(short_scenario(1.0), "afsnc").arrays()
    b = simulate(short_scenario(1.0), "afsnc").arrays()
    for key in a:
        assert np.array_equal(a[key], b[key]), key


def test_disturbance_enters_with_the_sign_of_eq1():
    # Hold the arm still at q = 0 with no controller torque and no gravity; a constant
    # lambda_d = 0.5 must accelerate it as D qdd = -lambda_d (eq. 1 with tau = 0).
    from afsnc_drake.model.plant import add_arm, add_external_force
    from afsnc_drake.systems.sources import make_disturbance

    builder = DiagramBuilder()
    plant, _ = add_arm(builder, PlantConfig(gravity=0.0))
    dist, _ = make_disturbance(Sinusoidal(offset=[0.5, 0.5], amplitude=[0.0, 0.0]), 2)
    dist = builder.AddSystem(dist)
    add_external_force(builder, plant, dist.get_output_port(), PlantConfig())
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    plant.get_actuation_input_port().FixValue(plant.GetMyMutableContextFromRoot(ctx), np.zeros(2))
    qdd = diagram.EvalTimeDerivatives(ctx).get_vector().CopyToVector()[2:]
    D = np.array([[5.0, 2.0], [2.0, 1.0]])  # appendix D at q2 = 0
    np.testing.assert_allclose(qdd, np.linalg.solve(D, [-0.5, -0.5]), atol=1e-12)


# RMS (joint 1, joint 2) of an independent implementation of the spec on the paper
# scenario (quoted in the foundation issue); a difference above 5 % means a departure.
INDEPENDENT_RMS = {
    "smc": (0.0165, 0.0100),
    "nnsmc": (0.0340, 0.0136),
    "nnsmac": (0.0065, 0.0044),
    "afsnc": (0.0040, 0.0034),
}


@pytest.mark.parametrize("kind", list(INDEPENDENT_RMS))
def test_paper_rms_matches_independent_implementation(kind):
    rms = simulate("paper", kind).metrics["rms"]
    np.testing.assert_allclose(rms, INDEPENDENT_RMS[kind], rtol=0.05)


def test_run_without_true_f_keeps_every_other_result():
    from afsnc_drake.loop.assembly import build_closed_loop
    from afsnc_drake.loop.simulation import run_loop

    loop = build_closed_loop(short_scenario(2.5), "afsnc")
    full = run_loop(loop)
    lean = run_loop(loop, true_f=False)
    assert lean.f is None and "f" not in lean.arrays()
    assert lean.metrics["f_error_rms"] == [None, None]
    assert all(v is not None for v in full.metrics["f_error_rms"])
    np.testing.assert_array_equal(lean.q, full.q)
    for key in ("rms", "rms_late", "t_c", "tv_per_s", "peak_tau"):
        assert lean.metrics[key] == full.metrics[key], key
