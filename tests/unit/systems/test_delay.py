"""Actuation delay: the delayed sampled loop's limit, the prediction that compensates it
(afsnc_drake.systems.delay), and their measured effect (docs/ARMS.md, "Actuation delay")."""

import math

import numpy as np
import pytest
from helpers.one_link import INERTIA as INERTIA_ONE_LINK
from helpers.one_link import T as T_ONE_LINK
from helpers.one_link import one_link_scenario, write_one_link
from pydrake.systems.framework import DiagramBuilder

import afsnc_drake as ad
from afsnc_drake.config.scenario import (
    PlantConfig,
    load_scenario,
)
from afsnc_drake.loop.assembly import add_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.model.plant import make_plant
from afsnc_drake.systems.delay import (
    DelayCompensator,
    compensated_loop_radius,
    delayed_gain_limit,
    delayed_loop_polynomial,
    extrapolate_reference,
    predict_state,
    schur_stable,
)


# --- the characteristic polynomial and its limit --------------------------------------------
def test_undelayed_polynomial_is_the_one_of_arms_md():
    a, b = 0.7, 0.1
    expected = [1.0, -(2 - a - a * b / 2), 1 - a + a * b / 2]
    np.testing.assert_allclose(delayed_loop_polynomial(a, b, 0), expected, rtol=1e-15)


def test_one_sample_polynomial_by_hand():
    # z (z - 1)^2 + a ((1 + b/2) z - (1 - b/2)) = z^3 - 2 z^2 + (1 + a + ab/2) z - a(1 - b/2)
    a, b = 0.5, 0.2
    np.testing.assert_allclose(
        delayed_loop_polynomial(a, b, 1), [1.0, -2.0, 1.0 + 0.5 * 1.1, -0.5 * 0.9], rtol=1e-15
    )


def test_polynomial_roots_are_the_eigenvalues_of_the_delayed_loop():
    # The loop as a state-space map [q, v', tau'_(k-2), tau'_(k-1)] (units of T, d = 2).
    a, b = 0.4, 0.1

    def step(x):
        q, v, t2, t1 = x
        tau = -a * (v + b * q)
        return [q + v + t2 / 2, v + t2, t1, tau]

    A = np.column_stack([step(e) for e in np.eye(4)])
    eig = np.sort_complex(np.linalg.eigvals(A))
    roots = np.sort_complex(np.roots(delayed_loop_polynomial(a, b, 2)))
    np.testing.assert_allclose(eig, roots, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_schur_recursion_agrees_with_the_roots(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        c = np.r_[1.0, rng.uniform(-1.5, 1.5, size=rng.integers(1, 6))]
        inside = np.max(np.abs(np.roots(c))) < 1.0
        if abs(np.max(np.abs(np.roots(c))) - 1.0) > 1e-9:
            assert schur_stable(c) == inside


@pytest.mark.parametrize("b", [0.05, 0.1, 0.2])
def test_one_sample_limit_is_the_jury_closed_form(b):
    # Jury: 1 - a0^2 > |a1 - a0 a2| binds: a (1 - 3b/2) > a^2 (1 - b/2)^2.
    assert delayed_gain_limit(b, 1) == pytest.approx((1 - 1.5 * b) / (1 - b / 2) ** 2, abs=1e-7)


def test_two_sample_limit_is_the_schur_cohn_conditions():
    # P = z^4 - 2z^3 + z^2 + p z - m, p = a(1 + b/2), m = a(1 - b/2). Reduced once:
    # (1 - m^2) z^3 + (mp - 2) z^2 + (1 + m) z + (p - 2m); then the quadratic
    # e2 z^2 + e1 z + e0 and the linear step (written out here, by hand).
    b = 0.1

    def stable(a):
        p, m = a * (1 + b / 2), a * (1 - b / 2)
        c3, c2, c1, r = 1 - m * m, m * p - 2, 1 + m, p - 2 * m
        e2, e1, e0 = c3 * c3 - r * r, c3 * c2 - r * c1, c3 * c1 - r * c2
        return m < 1 and abs(r) < c3 and abs(e0) < e2 and abs(e1) < e2 + e0

    lo, hi = 1e-3, 2.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    assert delayed_gain_limit(b, 2) == pytest.approx(lo, abs=1e-7)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_limit_as_b_vanishes_is_the_velocity_loop_limit(d):
    assert delayed_gain_limit(1e-6, d) == pytest.approx(
        2 * math.sin(math.pi / (2 * (2 * d + 1))), abs=1e-5
    )


# --- the prediction ----------------------------------------------------------------------
def test_one_step_prediction_by_hand():
    T = 0.01
    q, v, v_prev = np.array([0.1, -0.2]), np.array([1.0, 2.0]), np.array([0.9, 2.2])
    applied = np.array([[1.0, -1.0], [3.0, 1.0]])  # felt over [t_(k-1), t_k); acts next
    Minv = np.array([[2.0, 0.5], [0.5, 4.0]])
    # a_meas = (v - v_prev)/T = (10, -20); dtau = (2, 2); M^-1 dtau = (5, 9)
    acc = np.array([15.0, -11.0])
    q1, v1 = predict_state(q, v, v_prev, applied, Minv, T)
    np.testing.assert_allclose(q1, q + T * v + 0.5 * T * T * acc, rtol=1e-14)
    np.testing.assert_allclose(v1, v + T * acc, rtol=1e-14)


def test_prediction_is_exact_for_a_known_inertia_and_constant_load():
    # I qdd = u + w (I = inertia) with w unknown to the prediction; torques held per period.
    inertia, w, T, d = 0.3, -2.0, 0.005, 3
    rng = np.random.default_rng(1)
    u = rng.normal(size=d + 1)  # u[0] over [t_(k-1), t_k), u[1..d] after

    def zoh(q, v, torque):
        acc = (torque + w) / inertia
        return q + T * v + 0.5 * T * T * acc, v + T * acc

    q_prev, v_prev = 0.2, -0.4
    q, v = zoh(q_prev, v_prev, u[0])
    q_true, v_true = q, v
    for j in range(1, d + 1):
        q_true, v_true = zoh(q_true, v_true, u[j])
    qp, vp = predict_state([q], [v], [v_prev], u[:, None], [1.0 / inertia], T)
    assert qp[0] == pytest.approx(q_true, abs=1e-14)
    assert vp[0] == pytest.approx(v_true, abs=1e-13)


def test_first_sample_prediction_has_no_measured_acceleration():
    q1, v1 = predict_state([0.0], [1.0], None, [[5.0], [7.0]], [0.5], 0.1)
    # acc = 0 + 0.5 (7 - 5) = 1
    assert q1[0] == pytest.approx(0.1 + 0.005) and v1[0] == pytest.approx(1.1)


def test_reference_extrapolation_is_exact_for_a_parabola():
    c0, c1, c2, h = 0.3, -1.0, 4.0, 0.01  # qd(t) = c0 + c1 t + c2 t^2 at t = 0.5
    t = 0.5
    qd, vd, acc = c0 + c1 * t + c2 * t * t, c1 + 2 * c2 * t, 2 * c2
    qp, vp = extrapolate_reference([qd], [vd], [acc], h)
    assert qp[0] == pytest.approx(c0 + c1 * (t + h) + c2 * (t + h) ** 2, abs=1e-15)
    assert vp[0] == pytest.approx(c1 + 2 * c2 * (t + h), abs=1e-14)


def test_compensated_loop_with_the_true_inertia_is_the_undelayed_loop():
    a, b = 1.5, 0.1
    undelayed = np.max(np.abs(np.roots(delayed_loop_polynomial(a, b, 0))))
    for d in (1, 2):
        radius = compensated_loop_radius(a, b, d, 1.0)
        # the rest of the spectrum is the predictor's zeros
        assert radius == pytest.approx(undelayed, abs=1e-9)
    assert not schur_stable(delayed_loop_polynomial(a, b, 1))  # uncompensated: unstable


def test_compensated_loop_loses_margin_with_too_light_a_model():
    # a model 20 % lighter than the arm (I / I_model = 1.25) at a = 1.5: unstable
    assert compensated_loop_radius(1.5, 0.1, 1, 1.25) > 1.0
    assert compensated_loop_radius(1.5, 0.1, 1, 0.8) < 1.0  # 25 % heavier: stable


def test_compensator_system_outputs_the_prediction():
    n, d, T = 2, 1, 0.005
    Minv = np.array([[2.0, 0.1], [0.1, 3.0]])
    comp = DelayCompensator(n, d, T, Minv)
    ctx = comp.CreateDefaultContext()
    x = np.array([0.1, 0.2, 1.0, -1.0])
    comp.GetInputPort("estimated_state").FixValue(ctx, x)
    comp.GetInputPort("desired_state").FixValue(ctx, np.array([0.0, 0.5, 1.0, 2.0]))
    comp.GetInputPort("desired_acceleration").FixValue(ctx, np.array([3.0, -4.0]))
    comp.GetInputPort("commanded_torque").FixValue(ctx, np.array([2.0, 1.0]))
    hist, v_prev = np.array([1.0, 1.0]), np.array([0.99, -1.02])
    ctx.get_mutable_discrete_state(0).SetFromVector(hist)
    ctx.get_mutable_discrete_state(1).SetFromVector(v_prev)
    ctx.get_mutable_discrete_state(2).SetFromVector([1.0, -1.0])
    q, v = predict_state(x[:2], x[2:], v_prev, np.vstack([hist, [2.0, 1.0]]), Minv, T)
    np.testing.assert_allclose(
        comp.GetOutputPort("predicted_state").Eval(ctx), np.r_[q, v], rtol=1e-15
    )
    qd, vd = extrapolate_reference([0.0, 0.5], [1.0, 2.0], [3.0, -4.0], d * T)
    np.testing.assert_allclose(
        comp.GetOutputPort("predicted_desired_state").Eval(ctx), np.r_[qd, vd], rtol=1e-15
    )


# --- measured: the 1-link point mass of docs/ARMS.md ----------------------------------------
def _one_link(tmp_path, a, delay, compensation=0, duration=2.0):
    """tests/helpers/one_link.py's regulation with ``delay`` samples of actuation delay."""
    scenario = one_link_scenario(write_one_link(tmp_path), a, delay, compensation, duration)
    return ad.simulate(scenario, "smc")


@pytest.mark.parametrize("delay, a", [(1, 0.9), (2, 0.5)])
def test_delayed_loop_inside_its_limit_decays(tmp_path, delay, a):
    assert a < delayed_gain_limit(0.1, delay)
    result = _one_link(tmp_path, a, delay)
    assert np.abs(result.q[-20:, 0]).max() < 1e-3 * 0.1


@pytest.mark.parametrize("delay, a", [(1, 1.0), (2, 0.6)])
def test_delayed_loop_beyond_its_limit_grows(tmp_path, delay, a):
    assert a > delayed_gain_limit(0.1, delay)
    with pytest.raises(ad.SimulationDiverged):
        _one_link(tmp_path, a, delay, duration=4.0)


def test_compensation_restores_the_undelayed_limit(tmp_path):
    # a = 1.5: unstable with one sample of delay, stable when it is compensated.
    result = _one_link(tmp_path, 1.5, 1, compensation=1)
    assert np.abs(result.q[-20:, 0]).max() < 1e-6


# --- measured: the target on the iiwa ----------------------------------------------------
@pytest.fixture(scope="module")
def iiwa_runs():
    runs = {}
    for name, delay, comp in (("direct", 0, 0), ("compensated", 1, 1)):
        scenario = load_scenario("scenarios/iiwa14.yaml")
        scenario.faults.actuation_delay = delay
        scenario.controllers.afsnc.delay_compensation = comp
        builder = DiagramBuilder()
        loop = add_closed_loop(builder, scenario, "afsnc")
        loop.diagram = builder.Build()
        runs[name] = run_loop(loop, true_f=False)
    return runs


def test_iiwa_with_one_sample_of_delay_compensated_tracks_within_twice_direct(iiwa_runs):
    direct = np.array(iiwa_runs["direct"].metrics["rms"])
    compensated = np.array(iiwa_runs["compensated"].metrics["rms"])
    assert np.all(compensated <= 2.0 * direct), compensated / direct


def test_iiwa_compensated_torques_are_inside_the_effort_limits(iiwa_runs):
    plant = make_plant(PlantConfig(model="models/iiwa14.urdf", gravity=9.81))
    limits = [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    assert np.all(np.array(iiwa_runs["compensated"].metrics["peak_tau"]) < limits)


# --- the warning before the run: the same limit as the measured loops above -----------------
def _warnings_of_build(scenario, kind):
    import warnings

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        add_closed_loop(DiagramBuilder(), scenario, kind)
    return [str(w.message) for w in record if "delayed-loop limit" in str(w.message)]


@pytest.mark.parametrize("delay, a", [(1, 0.9), (2, 0.5)])
def test_no_delayed_gain_warning_inside_the_limit(tmp_path, delay, a):
    # SMC has no adaptive gain: its loop gain is T K1 / I = a alone (xi0 is not in its law),
    # and the measured loop above decays, so nothing is predicted unstable.
    scenario = one_link_scenario(write_one_link(tmp_path), a, delay)
    assert _warnings_of_build(scenario, "smc") == []


@pytest.mark.parametrize("delay, a", [(1, 1.0), (2, 0.6)])
def test_delayed_gain_warning_beyond_the_limit(tmp_path, delay, a):
    scenario = one_link_scenario(write_one_link(tmp_path), a, delay)
    (message,) = _warnings_of_build(scenario, "smc")
    assert message.startswith("controllers.smc.k1: ")
    assert f"T M(q0)^-1 (k1) is {a:.3g}," in message  # a = T K1 / I, by construction


def test_delayed_gain_warning_counts_xi0_for_the_adaptive_kinds(tmp_path):
    # AFSNC adapts xi from xi0: its loop gain is T (K1 + xi0) / I (THEORY.md; docs/ARMS.md).
    scenario = one_link_scenario(write_one_link(tmp_path), 0.5, 1)
    scenario.controllers.afsnc.k1 = scenario.controllers.smc.k1
    expected = 0.5 + T_ONE_LINK * float(scenario.controllers.afsnc.xi0) / INERTIA_ONE_LINK
    (message,) = _warnings_of_build(scenario, "afsnc")
    assert f"T M(q0)^-1 (k1 + xi0) is {expected:.3g}," in message


def test_no_delayed_gain_warning_for_a_model_based_kind(tmp_path):
    # The analysis is of the sliding-mode gain K1; ctc and pd do not use it.
    scenario = one_link_scenario(write_one_link(tmp_path), 5.0, 1)
    scenario.controllers.ctc.k1 = scenario.controllers.smc.k1
    assert _warnings_of_build(scenario, "ctc") == []
