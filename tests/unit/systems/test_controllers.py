"""The four controller LeafSystems, driven alone with fixed inputs, against hand
computations of THEORY.md section 4."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from afsnc_drake.config.params import ControllerParams
from afsnc_drake.errors import ConfigError
from afsnc_drake.systems.controllers import (
    AfsncController,
    NnsmacController,
    NnsmcController,
    SmcController,
    make_controller,
)

T = 0.005
# The paper scenario at t = 0: q = (0.09, -0.09), v = 0; qd = (0.1 cos 0, 0.1 sin 0),
# vd = (0, 0.05), ad = (-0.025, 0).
Q0, V0 = np.array([0.09, -0.09]), np.zeros(2)
QD0, VD0, AD0 = np.array([0.1, 0.0]), np.array([0.0, 0.05]), np.array([-0.025, 0.0])
E0 = np.array([0.01, 0.09])  # qd - q
ED0 = np.array([0.0, 0.05])  # vd - v
S_LIN = ED0 + 20.0 * E0  # (0.2, 1.85)
S_FAST = ED0 + 20.0 * E0 + 3.0 * np.array([0.01**0.6, 0.09**0.6])


def phi_by_hand(x, b=12, c_span=1.5, sigma=2.0**0.5):
    centres = [-c_span + 2 * c_span * j / (b - 1) for j in range(b)]
    return np.array([np.exp(-sum((xi - c) ** 2 for xi in x) / (2 * sigma**2)) for c in centres])


X0 = np.concatenate([Q0, V0, QD0, VD0, AD0])


def run_alone(controller, t_end, q=Q0, v=V0, qd=QD0, vd=VD0, ad=AD0):
    """Runs the controller by itself with fixed inputs up to ``t_end`` (samples at 0, T,
    ... before it); returns (simulator, context)."""
    sim = Simulator(controller)
    ctx = sim.get_mutable_context()
    controller.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([q, v]))
    controller.GetInputPort("desired_state").FixValue(ctx, np.concatenate([qd, vd]))
    controller.GetInputPort("desired_acceleration").FixValue(ctx, ad)
    sim.Initialize()
    # The sample at t = 0 is processed at the start of the first step: t_end = 0 runs to
    # T / 2, after that one sample only.
    sim.AdvanceTo(t_end if t_end > 0 else 0.5 * T)
    return sim, ctx


def out(controller, ctx, name):
    return controller.GetOutputPort(name).Eval(ctx)


# First update (t = 0): W = 0 so f_hat = 0; xi = xi0 = 10 for the adaptive ones.
FIRST_TAU = {
    "smc": 15.0 * S_LIN + 35.0 * np.sign(S_LIN),
    "nnsmc": 15.0 * S_LIN + 1.0 * np.sign(S_LIN),
    "nnsmac": (15.0 + 10.0) * S_LIN + 1.0 * np.sign(S_LIN),
    "afsnc": (15.0 + 10.0) * S_FAST + 1.0 * np.sign(S_FAST),
}


@pytest.mark.parametrize("kind", list(FIRST_TAU))
def test_first_update_by_hand(kind):
    ctrl = make_controller(kind, 2, control_period=T)
    _, ctx = run_alone(ctrl, 0.0)
    np.testing.assert_allclose(out(ctrl, ctx, "generalized_force"), FIRST_TAU[kind], rtol=1e-14)
    expected_s = S_FAST if kind == "afsnc" else S_LIN
    np.testing.assert_allclose(out(ctrl, ctx, "sliding_surface"), expected_s, rtol=1e-14)


def test_afsnc_first_torque_in_numbers():
    # 25 * (0.2 + 3 * 0.01^0.6) + 1 = 25 * 0.389287... + 1, worked on paper: 10.7321800
    ctrl = AfsncController(2, control_period=T)
    _, ctx = run_alone(ctrl, 0.0)
    assert out(ctrl, ctx, "generalized_force")[0] == pytest.approx(10.73218, abs=1e-5)


@pytest.mark.parametrize("cls", [NnsmcController, NnsmacController])
def test_second_update_uses_learned_weights(cls):
    # With fixed inputs, W_1 = T phi s^T Q, so f_hat_1 = T ||phi||^2 Q s.
    ctrl = cls(2, control_period=T)
    _, ctx = run_alone(ctrl, 1.5 * T)
    phi = phi_by_hand(X0)
    f_hat = T * (phi @ phi) * 20.0 * S_LIN
    xi = 10.0 if cls is NnsmacController else 0.0
    np.testing.assert_allclose(out(ctrl, ctx, "nn_estimate"), f_hat, rtol=1e-12)
    np.testing.assert_allclose(
        out(ctrl, ctx, "generalized_force"),
        f_hat + (15.0 + xi) * S_LIN + np.sign(S_LIN),
        rtol=1e-12,
    )


def test_weights_grow_linearly_under_fixed_inputs():
    # After updates at 0, T, ..., 4T: W_5 = 5 T phi s^T Q.
    ctrl = AfsncController(2, control_period=T)
    _, ctx = run_alone(ctrl, 4.5 * T)
    W = out(ctrl, ctx, "rbf_weights").reshape(12, 2)
    np.testing.assert_allclose(W, 5 * T * np.outer(phi_by_hand(X0), 20.0 * S_FAST), rtol=1e-12)


def test_adaptive_gain_evolves_as_specified():
    # xi_(k+1) = xi_k + T (gamma ||s||^2 - sigma (xi_k - xi0)); the output is the xi used
    # in the held torque, i.e. xi_k after the update at t_k.
    gamma, sigma = 2.0, 0.5
    ctrl = NnsmacController(2, ControllerParams(gamma_xi=gamma, sigma_xi=sigma), control_period=T)
    _, ctx = run_alone(ctrl, 3.5 * T)
    xi = 10.0
    for _ in range(3):  # updates at 0, T, 2T produce xi_1, xi_2, xi_3
        xi = xi + T * (gamma * (S_LIN @ S_LIN) - sigma * (xi - 10.0))
    assert out(ctrl, ctx, "adaptive_gain")[0] == pytest.approx(xi, rel=1e-14)


def test_smc_has_no_network_or_gain():
    ctrl = SmcController(2, control_period=T)
    _, ctx = run_alone(ctrl, 3.5 * T)
    assert not np.any(out(ctrl, ctx, "nn_estimate"))
    assert not np.any(out(ctrl, ctx, "rbf_weights"))
    assert out(ctrl, ctx, "adaptive_gain")[0] == 0.0


@pytest.mark.parametrize("kind", list(FIRST_TAU))
def test_no_direct_feedthrough(kind):
    ctrl = make_controller(kind, 2)
    for i in range(ctrl.num_input_ports()):
        for o in range(ctrl.num_output_ports()):
            assert not ctrl.HasDirectFeedthrough(i, o)


@pytest.mark.parametrize("n", [1, 3, 7])
def test_port_sizes_follow_num_joints(n):
    ctrl = AfsncController(n, ControllerParams(num_centers=5))
    sizes = {
        ctrl.get_input_port(i).get_name(): ctrl.get_input_port(i).size()
        for i in range(ctrl.num_input_ports())
    }
    assert sizes == {
        "estimated_state": 2 * n,
        "desired_state": 2 * n,
        "desired_acceleration": n,
        "enabled": 1,
    }
    outs = {
        ctrl.get_output_port(i).get_name(): ctrl.get_output_port(i).size()
        for i in range(ctrl.num_output_ports())
    }
    assert outs == {
        "generalized_force": n,
        "sliding_surface": n,
        "nn_estimate": n,
        "adaptive_gain": 1,
        "rbf_weights": 5 * n,
        "weight_norms": n,
        "diagnostics": 3 * n + 1,
        "controller_state": n + (3 * n + 1) + 5 * n + 1,  # tau, diagnostics, W (b = 5), xi
    }


@pytest.mark.parametrize("kind", list(FIRST_TAU))
def test_default_name_is_drakes_and_the_library_names_it_the_kind(kind):
    # A bare controller has no name of its own (Drake's AddSystem gives it a unique one,
    # issue 22 seam 1); the closed loop's builder names it the kind.
    from pydrake.systems.framework import DiagramBuilder

    from afsnc_drake.loop.parts import add_controller

    assert make_controller(kind, 2).get_name() == ""
    builder = DiagramBuilder()
    from afsnc_drake.config.scenario import load_scenario

    ctrl = add_controller(builder, kind, load_scenario("paper").controllers, None, 2, T)
    assert ctrl.get_name() == kind


def test_desired_acceleration_is_optional_and_zero_when_unconnected():
    # SMC does not use ad; NNSMC's network input holds it, so with ad unconnected the
    # second sample's f_hat is the one of ad = 0.
    def second_fhat(ad_connected):
        ctrl = NnsmcController(2, control_period=T)
        sim = Simulator(ctrl)
        ctx = sim.get_mutable_context()
        ctrl.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([Q0, V0]))
        ctrl.GetInputPort("desired_state").FixValue(ctx, np.concatenate([QD0, VD0]))
        if ad_connected:
            ctrl.GetInputPort("desired_acceleration").FixValue(ctx, np.zeros(2))
        sim.Initialize()
        sim.AdvanceTo(1.5 * T)
        return out(ctrl, ctx, "nn_estimate")

    np.testing.assert_array_equal(second_fhat(False), second_fhat(True))
    assert np.any(second_fhat(False))


@pytest.mark.parametrize("kind", ["nnsmc", "afsnc"])
def test_disabled_controller_commands_zero_and_does_not_adapt(kind):
    ctrl = make_controller(kind, 2, control_period=T)
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, np.concatenate([Q0, V0]))
    ctrl.GetInputPort("desired_state").FixValue(ctx, np.concatenate([QD0, VD0]))
    ctrl.GetInputPort("desired_acceleration").FixValue(ctx, AD0)
    gate = ctrl.GetInputPort("enabled").FixValue(ctx, [0.0])
    sim.Initialize()
    sim.AdvanceTo(3.5 * T)
    assert not np.any(out(ctrl, ctx, "generalized_force"))
    assert not np.any(out(ctrl, ctx, "rbf_weights"))
    gate.GetMutableData().set_value(np.array([1.0]))
    sim.AdvanceTo(4.5 * T)  # the first enabled sample: W = 0 still, so tau = tau(0)
    np.testing.assert_allclose(out(ctrl, ctx, "generalized_force"), FIRST_TAU[kind], rtol=1e-12)


def test_per_joint_gains_act_per_joint():
    ctrl = SmcController(2, ControllerParams(k1=[10.0, 30.0], k2=[2.0, 3.0]))
    _, ctx = run_alone(ctrl, 0.0)
    np.testing.assert_allclose(
        out(ctrl, ctx, "generalized_force"), [10.0 * 0.2 + 2.0, 30.0 * 1.85 + 3.0], rtol=1e-14
    )


def test_nan_input_is_refused_with_the_port_name():
    ctrl = AfsncController(2)
    with pytest.raises(ConfigError, match="estimated_state"):
        run_alone(ctrl, 0.0, q=np.array([np.nan, 0.0]))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(num_joints=0), "num_joints"),
        (dict(num_joints=2, control_period=0.0), "control_period"),
        (dict(num_joints=2, control_period=-1.0), "control_period"),
    ],
)
def test_bad_construction_names_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        AfsncController(**kwargs)
    assert info.value.field == field
