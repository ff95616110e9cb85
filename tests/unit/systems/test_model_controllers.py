"""The model-based kinds, ctc and pd (THEORY.md section 15), against values computed
independently of Drake's inverse dynamics: the project's own Newton-Euler
(afsnc_drake.model.rnea) and, for the two-link arm, the gravity torque by hand. The iiwa (a
non-planar 7-DOF arm) is in every dynamics test.
"""

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff
from pydrake.systems.analysis import Simulator, Simulator_

from afsnc_drake.config.params import default_params
from afsnc_drake.config.scenario import NoDisturbance, load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.model.nominal import make_nominal_plant
from afsnc_drake.model.rnea import inverse_dynamics, tree_model
from afsnc_drake.systems.controllers import make_controller
from afsnc_drake.systems.model_controllers import ModelBasedControllerBase

T = 0.005
ARMS = {"two_link": ("models/two_link_arm.urdf", 9.8), "iiwa": ("models/iiwa14.urdf", 9.81)}


def _nominal(arm):
    return make_nominal_plant(*ARMS[arm])


def _rnea(plant, q, v, a, mass_scale=1.0):
    """D(q) a + C(q, v) v + g(q) by the project's Newton-Euler (not Drake's)."""
    context = plant.CreateDefaultContext()
    from afsnc_drake.model.plant import moving_bodies

    for body in moving_bodies(plant):
        body.SetMass(context, mass_scale * body.default_mass())
    return inverse_dynamics(tree_model(plant, context), q, v, a)[0]


def _state(rng, n):
    q, v = rng.uniform(-1.0, 1.0, n), rng.uniform(-1.0, 1.0, n)
    qd, vd, ad = rng.uniform(-1.0, 1.0, n), rng.uniform(-1.0, 1.0, n), rng.uniform(-2, 2, n)
    return q, v, qd, vd, ad


def one_sample(ctrl, q, v, qd, vd, ad):
    """The state after the sample at t = 0 (tau, s, f_hat, ...)."""
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([q, v]))
    ctrl.GetInputPort("desired_state").FixValue(ctx, np.concatenate([qd, vd]))
    ctrl.GetInputPort("desired_acceleration").FixValue(ctx, ad)
    sim.AdvanceTo(0.5 * T)
    n = len(q)
    x = ctx.get_discrete_state_vector().CopyToVector()
    return x[:n], x[n : 2 * n], x[2 * n : 3 * n]


def test_two_link_gravity_by_hand_is_the_rnea_one():
    # The appendix arm: point masses m1 = m2 = 1 kg at the ends of links l1 = l2 = 1 m, in
    # the vertical plane (angles from the horizontal): g1 = (m1 + m2) g l1 cos q1 + m2 g
    # l2 cos(q1 + q2), g2 = m2 g l2 cos(q1 + q2).
    plant = _nominal("two_link")
    q = np.array([0.3, -0.7])
    g = 9.8
    hand = [2 * g * np.cos(q[0]) + g * np.cos(q.sum()), g * np.cos(q.sum())]
    np.testing.assert_allclose(_rnea(plant, q, np.zeros(2), np.zeros(2)), hand, rtol=1e-12)


@pytest.mark.parametrize("arm", ARMS)
def test_pd_torque_is_kp_e_plus_kd_edot_plus_gravity(arm):
    plant = _nominal(arm)
    n = plant.num_velocities()
    rng = np.random.default_rng(3)
    q, v, qd, vd, ad = _state(rng, n)
    kp, kd = rng.uniform(1.0, 50.0, n), rng.uniform(0.5, 5.0, n)
    params = dataclasses.replace(default_params("pd"), kp=kp, kd=kd)
    ctrl = make_controller("pd", n, params, T, nominal_plant=plant)
    tau, s, f_hat = one_sample(ctrl, q, v, qd, vd, ad)
    g = _rnea(plant, q, np.zeros(n), np.zeros(n))
    np.testing.assert_allclose(tau, kp * (qd - q) + kd * (vd - v) + g, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(f_hat, g, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(s, (vd - v) + kp / kd * (qd - q), rtol=1e-12)


@pytest.mark.parametrize("arm", ARMS)
def test_ctc_torque_is_the_inverse_dynamics_at_the_reference_acceleration(arm):
    plant = _nominal(arm)
    n = plant.num_velocities()
    rng = np.random.default_rng(4)
    q, v, qd, vd, ad = _state(rng, n)
    kp, kd = rng.uniform(10.0, 400.0, n), rng.uniform(2.0, 40.0, n)
    params = dataclasses.replace(default_params("ctc"), kp=kp, kd=kd)
    ctrl = make_controller("ctc", n, params, T, nominal_plant=plant)
    tau, _, f_hat = one_sample(ctrl, q, v, qd, vd, ad)
    a_ref = ad + kd * (vd - v) + kp * (qd - q)
    np.testing.assert_allclose(tau, _rnea(plant, q, v, a_ref), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(f_hat, _rnea(plant, q, v, ad), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("kind", ["ctc", "pd"])
@pytest.mark.parametrize("arm", ARMS)
def test_the_mass_scale_scales_the_nominal_torque(kind, arm):
    # Scaling every mass (with its unit inertia) scales every spatial inertia, so the
    # inverse dynamics and gravity scale by the same factor (they are linear in them).
    plant = _nominal(arm)
    n = plant.num_velocities()
    q, v, qd, vd, ad = _state(np.random.default_rng(5), n)
    params = default_params(kind)
    scaled = dataclasses.replace(params, nominal_mass_scale=1.5)
    f1, f2 = (
        one_sample(make_controller(kind, n, p, T, nominal_plant=plant), q, v, qd, vd, ad)[2]
        for p in (params, scaled)
    )
    np.testing.assert_allclose(f2, 1.5 * f1, rtol=1e-12, atol=1e-12)
    if kind == "pd":
        np.testing.assert_allclose(f2, _rnea(plant, q, 0 * q, 0 * q, 1.5), rtol=1e-10, atol=1e-10)


def _hold_scenario(model, gravity, q0):
    sc = load_scenario("paper")
    n = len(q0)
    sc.plant.model, sc.plant.gravity = model, gravity
    sc.plant.viscous_friction = np.zeros(n)
    sc.plant.coulomb_friction = np.zeros(n)
    sc.duration = 1.0
    sc.initial_state.q, sc.initial_state.v = np.asarray(q0), np.zeros(n)
    sc.reference.amplitude = np.zeros(n)
    sc.reference.frequency = np.ones(n)
    sc.reference.phase = np.zeros(n)
    sc.reference.offset = np.asarray(q0)
    sc.disturbance = NoDisturbance()
    return sc


@pytest.mark.parametrize("kind", ["ctc", "pd"])
@pytest.mark.parametrize("arm", ARMS)
def test_on_the_exact_model_with_no_error_the_arm_holds_to_round_off(kind, arm):
    # e = edot = 0 at a pose: tau = g(q) exactly, which holds the real arm (the same URDF)
    # still; the error stays at round-off over 200 samples. The pd gains on the iiwa are
    # inertia-scaled (docs/THEORY.md section 15): the defaults would make its wrist's
    # sampled loop unstable and round-off would grow.
    model, g = ARMS[arm]
    q0 = [0.3, -0.7] if arm == "two_link" else [0.1, 0.6, -0.2, -1.2, 0.3, 0.8, 0.1]
    sc = _hold_scenario(model, g, q0)
    if kind == "pd" and arm == "iiwa":
        inertia = np.array([1.6, 1.6, 0.3, 0.4, 0.02, 0.02, 3e-4])
        sc.controllers.pd.kp = inertia * 20.0**2
        sc.controllers.pd.kd = inertia * 2 * 20.0
    result = simulate(sc, kind)
    assert np.max(np.abs(result.qd - result.q)) < 1e-9


def test_ctc_on_the_exact_model_tracks_a_moving_reference_closely_and_pd_less():
    # The paper's reference without the disturbance, started on it: ctc's error is what the
    # zero-order hold leaves (O(T) of the reference's acceleration change), pd's is what
    # the unmodelled M qd_ddot + C v leaves against Kp.
    sc = load_scenario("paper")
    sc.duration = 4.0
    sc.disturbance = NoDisturbance()
    sc.initial_state.q = np.array([0.1, 0.0])
    sc.initial_state.v = np.array([0.0, 0.05])
    e = {k: np.abs(simulate(sc, k).qd - simulate(sc, k).q).max() for k in ("ctc", "pd")}
    assert e["ctc"] < 1e-4 and e["ctc"] < e["pd"] / 10


def test_autodiff_controller_matches_and_differentiates():
    # d tau / d qd = Kp I for pd (g(q) does not depend on qd); the value equals the float's.
    plant = _nominal("iiwa")
    n = 7
    q, v, qd, vd, ad = _state(np.random.default_rng(6), n)
    params = dataclasses.replace(default_params("pd"), kp=np.arange(1.0, 8.0), kd=1.0)
    ctrl = make_controller("pd", n, params, T, nominal_plant=plant)
    tau_f, _, _ = one_sample(ctrl, q, v, qd, vd, ad)
    ad_ctrl = ctrl.ToAutoDiffXd()
    assert isinstance(ad_ctrl, ModelBasedControllerBase)
    sim = Simulator_[AutoDiffXd](ad_ctrl)
    ctx = sim.get_mutable_context()
    qd_ad = InitializeAutoDiff(qd).ravel()
    ad_ctrl.GetInputPort("estimated_state").FixValue(
        ctx, np.array([AutoDiffXd(x) for x in np.concatenate([q, v])])
    )
    ad_ctrl.GetInputPort("desired_state").FixValue(
        ctx, np.concatenate([qd_ad, [AutoDiffXd(x) for x in vd]])
    )
    ad_ctrl.GetInputPort("desired_acceleration").FixValue(ctx, [AutoDiffXd(x) for x in ad])
    sim.AdvanceTo(0.5 * T)
    tau = ctx.get_discrete_state_vector().CopyToVector()[:n]
    np.testing.assert_allclose([t.value() for t in tau], tau_f, rtol=1e-12, atol=1e-12)
    jac = np.array([t.derivatives() for t in tau])
    np.testing.assert_allclose(jac, np.diag(np.arange(1.0, 8.0)), atol=1e-12)


def test_gains_live_in_the_context_and_copies_keep_the_nominal_model():
    plant = _nominal("two_link")
    ctrl = make_controller("pd", 2, None, T, nominal_plant=plant)
    q, v, qd, vd, ad = np.zeros(2), np.zeros(2), np.array([0.1, 0.0]), np.zeros(2), np.zeros(2)
    base, _, _ = one_sample(ctrl, q, v, qd, vd, ad)
    ctrl.set_default_params(dataclasses.replace(default_params("pd"), kp=600.0))
    doubled, _, _ = one_sample(ctrl, q, v, qd, vd, ad)
    g = _rnea(plant, q, q, q)
    np.testing.assert_allclose(doubled - g, 2 * (base - g), rtol=1e-12)
    copy = ctrl.Clone()
    assert copy.nominal_plant is plant
    np.testing.assert_array_equal(one_sample(copy, q, v, qd, vd, ad)[0], doubled)


def test_a_model_based_kind_without_a_nominal_model_names_the_field():
    with pytest.raises(ConfigError, match=r"controllers\.ctc\.nominal_model"):
        make_controller("ctc", 2)
    with pytest.raises(ConfigError, match="nominal_plant"):
        make_controller("ctc", 7, nominal_plant=_nominal("two_link"))
    with pytest.raises(ConfigError, match="nominal_plant"):
        make_controller("smc", 2, nominal_plant=_nominal("two_link"))


def test_over_lcm_the_robots_gravity_compensation_is_not_doubled():
    # Through the iiwa LCM interface the robot adds gravity compensation to each command
    # (THEORY.md section 11): ctc's nominal model then leaves gravity out, and tracks as in
    # the direct loop once the start's velocity error has decayed (measured: 0.3 and 0.5 mrad
    # after 0.25 s; with gravity counted twice, 36 mrad).
    errors = {}
    for name in ("iiwa14.yaml", "iiwa14_lcm.yaml"):
        sc = load_scenario(f"scenarios/{name}")
        sc.duration = 0.5
        result = simulate(sc, "ctc")
        errors[name] = np.abs(result.qd - result.q)[result.t > 0.25].max()
    assert errors["iiwa14.yaml"] < 2e-3 and errors["iiwa14_lcm.yaml"] < 2e-3, errors
