"""The controllers follow Drake's conventions (THEORY.md section 12): gains as Context
parameters, public learned state, warm starts, q(0) as the plant's default position."""

import dataclasses

import numpy as np
import pytest
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

import afsnc_drake as ad
from afsnc_drake.cli.app import main
from afsnc_drake.config.params import default_params, pack_params, resolve_params, unpack_params
from afsnc_drake.core.rbf import rbf_centers, rbf_features
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop


def _scenario(duration=0.5):
    sc = ad.load_scenario("paper")
    sc.duration = duration
    return sc


GAINS = {
    "a": dict(k1=np.array(15.0)),
    "b": dict(k1=np.array([25.0, 8.0]), q_gain=np.array(5.0), xi0=4.0, gamma_xi=3.0),
}


def test_two_contexts_of_one_diagram_run_like_two_diagrams():
    loop = build_closed_loop(_scenario(), "afsnc")
    sims = {name: Simulator(loop.diagram) for name in GAINS}
    for name, change in GAINS.items():
        params = dataclasses.replace(default_params("afsnc"), **change)
        loop.controller.set_params(params, sims[name].get_mutable_context())
    shared = {name: run_loop(loop, sims[name]) for name in GAINS}
    for name, change in GAINS.items():
        sc = _scenario()
        sc.controllers.afsnc = dataclasses.replace(default_params("afsnc"), **change)
        alone = run_loop(build_closed_loop(sc, "afsnc"))
        for key in ("q", "tau", "s", "f_hat", "xi", "w_norm"):
            np.testing.assert_array_equal(getattr(shared[name], key), getattr(alone, key))
    assert not np.array_equal(shared["a"].tau, shared["b"].tau)


def test_set_and_get_params_round_trip():
    ctrl = ad.AfsncController(2)
    ctx = ctrl.CreateDefaultContext()
    params = dataclasses.replace(
        default_params("afsnc"),
        k1=np.array([3.0, 4.0]),
        switching="saturation",
        leakage="e",
        sigma_w=0.2,
        w_max=np.array([1.0, 2.0]),
        torque_limit=np.array([5.0, 6.0]),
        anti_windup=True,
    )
    ctrl.set_params(params, ctx)
    got = ctrl.get_params(ctx)
    want = resolve_params(params, 2)
    for field in dataclasses.fields(got):
        a, b = getattr(got, field.name), getattr(want, field.name)
        assert np.array_equal(np.asarray(a), np.asarray(b)), field.name
    # The defaults of new contexts are the constructor's.
    assert np.array_equal(ctrl.get_params(ctrl.CreateDefaultContext()).k1, [15.0, 15.0])


def test_the_parameter_vector_reads_back_by_name():
    p = resolve_params(
        dataclasses.replace(default_params("nnsmac"), leakage="sigma", sigma_w=1.5), 3
    )
    g = unpack_params(pack_params(p, 3), 3)
    assert g.leakage == "sigma" and g.sigma_w == 1.5 and g.switching == "sign"
    assert g.torque_limit is None and g.w_max is None and g.anti_windup is False
    np.testing.assert_array_equal(g.k1, [15.0, 15.0, 15.0])


def test_the_weights_and_the_gain_are_public_state():
    ctrl = ad.NnsmacController(2)
    ctx = ctrl.CreateDefaultContext()
    assert ctrl.get_weights(ctx).shape == (12, 2) and not ctrl.get_weights(ctx).any()
    assert ctrl.get_adaptive_gain(ctx) == 10.0
    W = np.arange(24.0).reshape(12, 2) / 100
    ctrl.set_weights(ctx, W)
    ctrl.set_adaptive_gain(ctx, 3.5)
    np.testing.assert_array_equal(ctrl.get_weights(ctx), W)
    assert ctrl.get_adaptive_gain(ctx) == 3.5
    with pytest.raises(ConfigError, match="W: must be a finite \\(12, 2\\) array"):
        ctrl.set_weights(ctx, np.zeros((2, 12)))
    with pytest.raises(ConfigError, match="xi: must be in"):
        ctrl.set_adaptive_gain(ctx, -1.0)


def test_preset_weights_reach_the_first_sample():
    # f_hat_0 = W^T phi(x_0) with the preset W (not wiped by a reset of the state).
    ctrl = ad.NnsmcController(2)
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    x, xd, acc = np.array([0.09, -0.09, 0.0, 0.0]), np.array([0.1, 0.0, 0.0, 0.05]), np.zeros(2)
    for name, value in (
        ("estimated_state", x),
        ("desired_state", xd),
        ("desired_acceleration", acc),
    ):
        ctrl.GetInputPort(name).FixValue(ctx, value)
    W = np.linspace(-1.0, 1.0, 24).reshape(12, 2)
    ctrl.set_weights(ctx, W)
    sim.AdvanceTo(0.5 * 0.005)
    phi = rbf_features(np.concatenate([x, xd, acc]), rbf_centers(12, 1.5, 10), np.sqrt(2.0))
    np.testing.assert_allclose(ctrl.GetOutputPort("nn_estimate").Eval(ctx), phi @ W, rtol=1e-12)


def test_a_run_writes_weights_and_a_scenario_starts_from_them(tmp_path):
    out = tmp_path / "first"
    (tmp_path / "short.yaml").write_text("duration: 1.0\n")
    assert (
        main(["run", str(tmp_path / "short.yaml"), "--controller", "afsnc", "--out", str(out)]) == 0
    )
    with np.load(out / "weights.npz") as data:
        W = data["W"]
    assert W.shape == (12, 2) and np.abs(W).max() > 0
    (tmp_path / "warm.yaml").write_text(
        "duration: 0.1\ncontrollers:\n  afsnc: {initial_weights: first/weights.npz}\n"
    )
    warm = ad.simulate(ad.load_scenario(str(tmp_path / "warm.yaml")), "afsnc")
    cold = ad.simulate(ad.load_scenario(str(tmp_path / "short.yaml")), "afsnc")
    # The first estimate is W^T phi(x_0) with the loaded weights, not 0.
    assert not cold.f_hat[0].any()
    sc = ad.load_scenario("paper")
    x0 = np.concatenate([cold.q[0], cold.v[0], cold.qd[0], cold.vd[0], [-0.025, 0.0]])
    phi = rbf_features(x0, rbf_centers(12, 1.5, 10), sc.controllers.afsnc.width)
    np.testing.assert_allclose(warm.f_hat[0], phi @ W, rtol=1e-12)


def test_weights_of_another_shape_are_refused(tmp_path):
    np.savez(tmp_path / "w.npz", W=np.zeros((5, 2)))
    params = dataclasses.replace(default_params("afsnc"), initial_weights=str(tmp_path / "w.npz"))
    with pytest.raises(ConfigError, match="initial_weights: W in w.npz has shape \\(5, 2\\)"):
        ad.AfsncController(2, params)


def test_random_context_keeps_the_initial_position():
    loop = build_closed_loop(_scenario(), "afsnc")
    ctx = loop.diagram.CreateDefaultContext()
    loop.diagram.SetRandomContext(ctx, RandomGenerator(7))
    q = loop.plant.GetPositions(loop.plant.GetMyContextFromRoot(ctx))
    np.testing.assert_array_equal(q, [0.09, -0.09])
