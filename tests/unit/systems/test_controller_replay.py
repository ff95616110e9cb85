"""The optimized controllers' logs, with either control step (compiled or numpy),
against the plain numpy formulas.

The update is a deterministic function of its input sequence, so the expected values are
computed by replaying the logged inputs through the plain functions of surfaces.py,
rbf.py and laws.py (the straightforward update the controllers had before their hot path
was optimized), step by step, with W_0 = 0 and xi_0 = xi0. This also checks the
alignment of the logs: row k must hold what the controller computed from row k's state.
"""

import dataclasses

import numpy as np
import pytest
from helpers.scenarios import with_robust_adaptation
from pydrake.systems.analysis import Simulator

from afsnc_drake.config.params import resolve_params, with_actuator_limit
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.core.laws import (
    adapting_joints,
    clip_torque,
    leakage_rate,
    sliding_torque,
    switching,
    windup_frozen,
    xi_update,
)
from afsnc_drake.core.rbf import (
    adapt_weights,
    network_input,
    rbf_centers,
    rbf_features,
    weight_update,
)
from afsnc_drake.core.surfaces import fast_surface, linear_surface
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.systems.controllers import make_controller


def replay(kind, params, n, T, t, q, v, qd, vd, ad):
    """Expected (tau, s, f_hat, xi, w_norm) of every row from the plain formulas, in the
    order of THEORY.md sections 4 and 10."""
    p = resolve_params(params, n)
    network = kind != "smc"
    adaptive = kind in ("nnsmac", "afsnc")
    centers = rbf_centers(p.num_centers, p.c_span, 5 * n)
    W = np.zeros((p.num_centers, n))
    xi = p.xi0 if adaptive else 0.0
    out = {k: [] for k in ("tau", "s", "f_hat", "xi", "w_norm")}
    for k in range(len(t)):
        e, edot = qd[k] - q[k], vd[k] - v[k]
        s = (
            fast_surface(e, edot, p.phi1, p.phi2, p.r)
            if kind == "afsnc"
            else linear_surface(e, edot, p.lam)
        )
        sw = switching(s, p.switching, p.boundary)
        f_hat = np.zeros(n)
        if network:
            phi = rbf_features(network_input(q[k], v[k], qd[k], vd[k], ad[k]), centers, p.width)
            f_hat = phi @ W
        tau_raw = sliding_torque(s, f_hat, p.k1, p.k2, xi if adaptive else 0.0, sw)
        tau = clip_torque(tau_raw, p.torque_limit)
        frozen = windup_frozen(tau_raw, s, p.torque_limit, p.anti_windup)
        if network:
            rho = leakage_rate(p.leakage, p.sigma_w, s)
            W = adapt_weights(
                W, phi, s, p.q_gain, T, rho, adapting_joints(s, p.dead_zone, frozen), p.w_max
            )
        for key, val in (("tau", tau), ("s", s), ("f_hat", f_hat), ("xi", xi)):
            out[key].append(val)
        out["w_norm"].append(np.linalg.norm(W, axis=0))
        if adaptive and not frozen.any():
            xi = xi_update(xi, s, p.gamma_xi, p.sigma_xi, p.xi0, p.xi_max, T)
    return {k: np.array(v) for k, v in out.items()}


def desired_acceleration(reference, t):
    a, w, ph = (
        np.asarray(x, dtype=float)
        for x in (reference.amplitude, reference.frequency, reference.phase)
    )
    return -a * w * w * np.sin(np.outer(t, w) + ph)


def _scenario(variant):
    sc = load_scenario("paper")
    sc.duration = 2.2
    if variant == "adaptive-saturation":
        for kind in ("nnsmac", "afsnc", "smc", "nnsmc"):
            p = getattr(sc.controllers, kind)
            p.gamma_xi, p.sigma_xi = 50.0, 2.0
            p.switching = "saturation"
            p.k1 = np.array([15.0, 12.0])
            p.num_centers = 7
    if variant == "robust":
        # THEORY.md section 10: the actuator limit given to the controllers, anti-windup,
        # both leakages, a dead zone and a projection that binds.
        with_robust_adaptation(sc)
    return sc


@pytest.mark.parametrize("step", ["compiled", "numpy"])
@pytest.mark.parametrize("kind", ["smc", "nnsmc", "nnsmac", "afsnc"])
@pytest.mark.parametrize("variant", ["paper", "adaptive-saturation", "robust"])
def test_logs_equal_plain_formulas(kind, variant, step):
    sc = _scenario(variant)
    r = run_loop(build_closed_loop(sc, kind, step))
    ad = desired_acceleration(sc.reference, r.t)
    params = with_actuator_limit(getattr(sc.controllers, kind), sc.faults.torque_limit)
    expected = replay(kind, params, 2, sc.control_period, r.t, r.q, r.v, r.qd, r.vd, ad)
    if variant == "robust" and kind != "smc":
        # The modifications were really at work in this run.
        assert np.any(np.abs(expected["tau"]) == sc.faults.torque_limit)
        assert np.any(np.isclose(expected["w_norm"], params.w_max).any(axis=1))
    for key in ("s", "f_hat", "tau", "xi", "w_norm"):
        scale = max(1.0, float(np.abs(expected[key]).max()))
        np.testing.assert_allclose(
            getattr(r, key), expected[key], rtol=0, atol=1e-12 * scale, err_msg=key
        )


def test_one_update_at_the_start():
    """The initialization event and the periodic event at t = 0 sample once, not twice:
    after [0, T/2] the weights hold exactly one update."""
    n, T = 2, 0.005
    ctrl = make_controller("nnsmc", n, control_period=T)
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    x, xd, ad = np.array([0.1, -0.2, 0.3, 0.0]), np.array([0.0, 0.1, 0.0, 0.2]), np.zeros(n)
    ctrl.GetInputPort("estimated_state").FixValue(ctx, x)
    ctrl.GetInputPort("desired_state").FixValue(ctx, xd)
    ctrl.GetInputPort("desired_acceleration").FixValue(ctx, ad)
    sim.Initialize()
    sim.AdvanceTo(T / 2)
    p = ctrl.params
    s = linear_surface(xd[:n] - x[:n], xd[n:] - x[n:], p.lam)
    phi = rbf_features(np.concatenate([x, xd, ad]), ctrl.centers, p.width)
    W1 = weight_update(np.zeros((p.num_centers, n)), phi, s, p.q_gain, T)
    W = ctrl.GetOutputPort("rbf_weights").Eval(ctx).reshape(p.num_centers, n)
    np.testing.assert_allclose(W, W1, rtol=1e-14)


@pytest.mark.parametrize("step", ["compiled", "numpy"])
def test_set_params_reuses_the_diagram(step):
    """A loop whose controller got new gains in its simulator's context runs like a loop
    built with them; run_loop keeps the context's parameters."""
    sc = load_scenario("paper")
    sc.duration = 0.5
    loop = build_closed_loop(sc, "afsnc", step)
    simulator = Simulator(loop.diagram)
    run_loop(loop, simulator)
    new = dataclasses.replace(
        sc.controllers.afsnc, k1=np.array(25.0), q_gain=np.array(5.0), xi0=4.0
    )
    loop.controller.set_params(new, simulator.get_mutable_context())
    reused = run_loop(loop, simulator)
    fresh_sc = load_scenario("paper")
    fresh_sc.duration = 0.5
    fresh_sc.controllers.afsnc = new
    fresh = run_loop(build_closed_loop(fresh_sc, "afsnc", step))
    np.testing.assert_array_equal(reused.tau, fresh.tau)
    np.testing.assert_array_equal(reused.q, fresh.q)
    np.testing.assert_array_equal(reused.xi, fresh.xi)
    assert reused.xi[0] == 4.0  # xi starts from the context's xi0


@pytest.mark.parametrize("field,value", [("num_centers", 20), ("initial_weights", "w.npz")])
def test_set_params_rejects_a_new_state_layout(field, value):
    ctrl = make_controller("afsnc", 2)
    new = dataclasses.replace(ctrl.get_params(None), **{field: value})
    with pytest.raises(ConfigError, match=field):
        ctrl.set_params(new, ctrl.CreateDefaultContext())


def test_set_params_needs_a_context():
    ctrl = make_controller("afsnc", 2)
    with pytest.raises(ConfigError, match="context: set_params needs the context"):
        ctrl.set_params(ctrl.get_params(None))


def test_run_without_the_monitor_gives_the_same_run():
    sc = load_scenario("paper")
    sc.duration = 0.3
    loop = build_closed_loop(sc, "nnsmac")
    with_monitor = run_loop(loop)
    without = run_loop(loop, Simulator(loop.diagram), monitor=False)
    np.testing.assert_array_equal(with_monitor.q, without.q)
    np.testing.assert_array_equal(with_monitor.tau, without.tau)
