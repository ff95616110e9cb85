"""Scalar conversion (THEORY.md section 12): the controllers and closed loops convert to
AutoDiffXd, the gradient of a short run's cost through AutoDiff equals a finite
difference, Linearize works on a controller, and conversions or linearizations that
cannot work raise a Python error."""

import sys

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.analysis import Simulator, Simulator_

import afsnc_drake as ad
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import linearize, reset_context

T = 0.005
X = np.array([0.09, -0.09, 0.0, 0.0])
XD = np.array([0.1, 0.0, 0.0, 0.05])
AD = np.array([-0.025, 0.0])


def _fixed(system, context):
    for name, value in (
        ("estimated_state", X),
        ("desired_state", XD),
        ("desired_acceleration", AD),
    ):
        system.GetInputPort(name).FixValue(context, value)


@pytest.mark.parametrize("kind", ["smc", "nnsmc", "nnsmac", "afsnc"])
def test_an_autodiff_controller_computes_the_same_values(kind):
    ctrl = ad.make_controller(kind, 2)
    ctrl.set_name(kind)
    conv = ctrl.ToAutoDiffXd()
    assert conv.get_name() == kind and conv.step == "numpy"
    outs = []
    for system, sim in ((ctrl, Simulator(ctrl)), (conv, Simulator_[AutoDiffXd](conv))):
        ctx = sim.get_mutable_context()
        _fixed(system, ctx)
        sim.AdvanceTo(3.5 * T)
        state = system.GetOutputPort("controller_state").Eval(ctx)
        outs.append(np.array([x.value() if hasattr(x, "value") else x for x in state]))
    np.testing.assert_allclose(outs[1], outs[0], rtol=1e-12, atol=1e-12)


def _cost(diagram, simulator, context, N):
    """Sum of e^2 T over the samples 0..N of a run from the context as it is."""
    integrator = simulator.get_mutable_integrator()
    integrator.set_fixed_step_mode(True)  # the same steps for every perturbation
    integrator.set_maximum_step_size(T / 5)
    simulator.Initialize()
    simulator.AdvanceTo((N + 0.5) * T)
    x = diagram.GetSubsystemByName("log_state").FindLog(context).data()[:2, : N + 1]
    xd = diagram.GetSubsystemByName("log_desired_state").FindLog(context).data()
    e = xd[:2, : N + 1] - x
    return np.sum(e * e) * T


def _scenario(k1=15.0, q0=0.09):
    sc = ad.load_scenario("paper")
    sc.duration = 0.2
    # A boundary layer: sgn(s) has no derivative where s crosses 0, the layer has.
    sc.controllers.afsnc.switching = "saturation"
    sc.controllers.afsnc.boundary = 0.5
    sc.controllers.afsnc.k1 = np.array(k1)
    sc.initial_state.q = np.array([q0, -0.09])
    return sc


def _double_cost(k1, q0):
    loop = build_closed_loop(_scenario(k1, q0), "afsnc")
    sim = Simulator(loop.diagram)
    reset_context(loop, sim.get_mutable_context())
    return _cost(loop.diagram, sim, sim.get_context(), 40)


def test_the_autodiff_gradient_of_a_run_equals_a_finite_difference():
    loop = build_closed_loop(_scenario(), "afsnc")
    diagram = loop.diagram.ToAutoDiffXd()
    ctrl = diagram.GetSubsystemByName("afsnc")
    plant = diagram.GetSubsystemByName("plant")
    sim = Simulator_[AutoDiffXd](diagram)
    ctx = sim.get_mutable_context()
    # Seed dJ/dK1 (both joints' K1 together) and dJ/dq1(0).
    cctx = ctrl.GetMyMutableContextFromRoot(ctx)
    params = cctx.get_numeric_parameter(ctrl.param_index).CopyToVector()
    for i in range(*ctrl.param_slice("k1").indices(params.size)):
        params[i] = AutoDiffXd(15.0, [1.0, 0.0])
    cctx.get_mutable_numeric_parameter(ctrl.param_index).SetFromVector(params)
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    plant.SetPositions(pctx, [AutoDiffXd(0.09, [0.0, 1.0]), AutoDiffXd(-0.09, [0.0, 0.0])])
    J = _cost(diagram, sim, ctx, 40)
    eps = 1e-5
    fd = [
        (_double_cost(15.0 + eps, 0.09) - _double_cost(15.0 - eps, 0.09)) / (2 * eps),
        (_double_cost(15.0, 0.09 + eps) - _double_cost(15.0, 0.09 - eps)) / (2 * eps),
    ]
    assert J.value() == pytest.approx(_double_cost(15.0, 0.09), rel=1e-12)
    np.testing.assert_allclose(J.derivatives(), fd, rtol=1e-5)
    assert abs(fd[0]) > 1e-6 and abs(fd[1]) > 1e-4  # both really depend on the input


def test_symbolic_conversion_is_refused_with_a_python_error():
    loop = build_closed_loop(_scenario(), "afsnc")
    with pytest.raises(RuntimeError, match="does not support scalar conversion"):
        loop.diagram.ToSymbolic()


def test_linearize_of_a_controller_gives_its_gains():
    # tau = (K1 + xi) s + ..., s = edot + phi1 e + phi2 sig(e)^r, e = qd - q: at this
    # state dtau_i/dq_i = -(K1 + xi)(phi1 + phi2 r |e_i|^(r-1)), dtau_i/dv_i = -(K1 + xi).
    ctrl = ad.AfsncController(2)
    ctx = ctrl.CreateDefaultContext()
    _fixed(ctrl, ctx)
    lin = linearize(
        ctrl,
        ctx,
        input_port_index=ctrl.GetInputPort("estimated_state").get_index(),
        output_port_index=ctrl.GetOutputPort("generalized_force").get_index(),
        equilibrium_check_tolerance=np.inf,
    )
    e = XD[:2] - X[:2]
    dq = -25.0 * (20.0 + 3.0 * 0.6 * np.abs(e) ** (0.6 - 1.0))
    np.testing.assert_allclose(lin.B()[:2], [[dq[0], 0, -25, 0], [0, dq[1], 0, -25]], rtol=1e-12)


def test_linearize_of_a_sampled_data_loop_is_refused():
    loop = build_closed_loop(_scenario(), "afsnc")
    ctx = loop.diagram.CreateDefaultContext()
    with pytest.raises(ConfigError, match="continuous and discrete state"):
        linearize(loop.diagram, ctx)


def test_the_quick_module_lookup_is_undone_after_the_import():
    # controllers.py swaps Drake's stack-reading module lookup for a quick one only while
    # it defines its templates; Drake's own is back afterwards, and the instantiations'
    # conversion methods are where Drake would have put them.
    from pydrake.common import cpp_template

    from afsnc_drake.systems import controllers

    assert cpp_template._get_module_from_stack.__module__ == "pydrake.common.cpp_template"
    method = controllers.AfsncController.ToScalarType
    assert method._scope.__name__ == "pydrake.systems.scalar_conversion"
    assert controllers.AfsncController_[AutoDiffXd].__module__ == "afsnc_drake.systems.controllers"


def test_the_quick_module_lookup_is_undone_on_an_error_too():
    # The swap lasts only while the with-block runs, however it ends.
    from pydrake.common import cpp_template

    from afsnc_drake.systems.template_lookup import quick_module_lookup

    original = cpp_template._get_module_from_stack
    with pytest.raises(KeyError), quick_module_lookup():
        assert cpp_template._get_module_from_stack is not original
        assert cpp_template._get_module_from_stack(1) is sys.modules[__name__]
        raise KeyError("inside")
    assert cpp_template._get_module_from_stack is original
