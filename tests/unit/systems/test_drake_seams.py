"""The seams of issue 22: the controllers in a Drake user's own diagram behave like Drake's
own systems (THEORY.md section 12). Expected values come from Drake's own systems, the
equations, or a known property; each test failed on the code before its fix."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

import afsnc_drake as ad
from afsnc_drake.loop.assembly import build_closed_loop


# --- seam 1: default names ---------------------------------------------------------------
def test_two_bare_controllers_of_one_kind_build_like_drake_systems():
    # Two PassThrough systems added without names build (Drake gives each a unique name);
    # two controllers of one kind must too. The failure was a DRAKE_DEMAND that ends the
    # process, so the build runs in a child process.
    code = textwrap.dedent(
        """
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import PassThrough
        import afsnc_drake as ad
        b = DiagramBuilder()
        names = []
        for _ in range(2):
            names.append(b.AddSystem(PassThrough(1)).get_name())
        for _ in range(2):
            names.append(b.AddSystem(ad.AfsncController(2)).get_name())
        b.Build()
        assert len(set(names)) == 4, names
        print("built")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and "built" in out.stdout, out.stderr[-2000:]


def test_the_library_diagrams_still_name_the_controller_by_its_kind():
    sc = ad.load_scenario("paper")
    sc.duration = 0.1
    loop = build_closed_loop(sc, "nnsmc")
    assert loop.diagram.GetSubsystemByName("nnsmc") is loop.controller


# --- seam 2: default gains, SetRandomContext and MonteCarloSimulation -----------------------
EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[3] / "examples"


def _gains(**change):
    import dataclasses

    from afsnc_drake.config.params import default_params

    return dataclasses.replace(default_params("afsnc"), **change)


def test_set_default_params_reach_new_and_random_contexts_like_constructor_params():
    from pydrake.common import RandomGenerator
    from pydrake.systems.analysis import Simulator

    p = _gains(k1=np.array([30.0, 9.0]), xi0=2.0)
    built = ad.AfsncController(2, p)  # Drake's own default parameters: the constructor's
    ctrl = ad.AfsncController(2)
    ctrl.set_default_params(p)
    x, xd = np.array([0.1, -0.05, 0.2, 0.0]), np.zeros(4)
    taus, xis = [], []
    for system in (built, ctrl):
        sim = Simulator(system)
        ctx = sim.get_mutable_context()
        system.SetRandomContext(ctx, RandomGenerator(5))
        system.GetInputPort("estimated_state").FixValue(ctx, x)
        system.GetInputPort("desired_state").FixValue(ctx, xd)
        assert np.array_equal(system.get_params(ctx).k1, [30.0, 9.0])
        sim.AdvanceTo(0.012)  # three samples
        taus.append(system.GetOutputPort("generalized_force").Eval(ctx).copy())
        xis.append(system.GetOutputPort("adaptive_gain").Eval(ctx)[0])
    np.testing.assert_array_equal(taus[0], taus[1])
    assert xis[0] == xis[1]  # the xi used started from the new xi0 = 2
    assert np.array_equal(ctrl.get_params(None).k1, [30.0, 9.0])
    assert np.array_equal(ctrl.ToAutoDiffXd().get_params(None).k1, [30.0, 9.0])


def test_set_params_of_a_context_wins_over_later_defaults():
    from pydrake.systems.analysis import Simulator

    ctrl = ad.AfsncController(2)
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ctrl.set_params(_gains(k1=np.array(12.0)), ctx)
    ctrl.set_default_params(_gains(k1=np.array(33.0)))
    for port in ("estimated_state", "desired_state"):
        ctrl.GetInputPort(port).FixValue(ctx, np.zeros(4))
    sim.Initialize()
    assert np.array_equal(ctrl.get_params(ctx).k1, [12.0, 12.0])
    assert np.array_equal(ctrl.get_params(ctrl.CreateDefaultContext()).k1, [33.0, 33.0])


def test_set_default_params_refuses_a_structure_field():
    from afsnc_drake.errors import ConfigError

    ctrl = ad.AfsncController(2)
    with pytest.raises(ConfigError, match="controllers.afsnc.num_centers: cannot change"):
        ctrl.set_default_params(_gains(num_centers=7))


def test_monte_carlo_example_varies_the_gains_per_sample():
    import runpy

    from pydrake.systems.analysis import Simulator

    ns = runpy.run_path(str(EXAMPLES / "monte_carlo_gains.py"), run_name="example")
    results, drawn, used = ns["monte_carlo"](num_samples=3)
    assert len(results) == 3 and len({float(p.k1[0]) for p in drawn}) == 3
    for res, p, u in zip(results, drawn, used):
        np.testing.assert_array_equal(u.k1, p.k1)
        np.testing.assert_array_equal(u.lam, p.lam)
        # The independent run: a new diagram whose controller was built with these gains
        # (Drake's constructor defaults), simulated to the same final time.
        builder = DiagramBuilder()
        from afsnc_drake.config.scenario import PlantConfig
        from afsnc_drake.model.plant import add_arm

        plant, _ = add_arm(builder, PlantConfig())
        c = builder.AddSystem(ad.AfsncController(2, p, control_period=ns["T"]))
        target = builder.AddSystem(
            ConstantVectorSource(np.concatenate([ns["TARGET"], np.zeros(2)]))
        )
        builder.Connect(plant.get_state_output_port(), c.GetInputPort("estimated_state"))
        builder.Connect(target.get_output_port(), c.GetInputPort("desired_state"))
        builder.Connect(c.GetOutputPort("generalized_force"), plant.get_actuation_input_port())
        sim = Simulator(builder.Build())
        sim.AdvanceTo(ns["FINAL_TIME"])
        q = plant.GetPositions(plant.GetMyContextFromRoot(sim.get_context()))
        assert res.output == float(np.linalg.norm(q - ns["TARGET"]))
    assert len({r.output for r in results}) == 3


# --- seam 3: the actuation output -------------------------------------------------------------
def _permuted_urdf(tmp_path):
    """The paper's 2-link arm with its actuators declared in the reverse order of the
    joints (motor for joint2 first)."""
    from pathlib import Path

    text = (Path(ad.__file__).parent / "models" / "two_link_arm.urdf").read_text()
    start = text.index('  <transmission name="t1">')
    mid = text.index('  <transmission name="t2">')
    end = text.index("</robot>")
    path = tmp_path / "two_link_arm_permuted.urdf"
    path.write_text(text[:start] + text[mid:end] + text[start:mid] + text[end:])
    return str(path)


def _own_diagram_run(model, use_actuation, shared=False, duration=0.4):
    """The README's own-diagram loop on ``model``: q at the end and the plant's B."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.analysis import Simulator

    from afsnc_drake.config.scenario import PlantConfig
    from afsnc_drake.model.plant import add_arm, add_arm_model

    builder = DiagramBuilder()
    if shared:  # the arm as one model instance of a plant shared with another arm
        plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
        add_arm_model(plant, PlantConfig(), "other")
        instance = add_arm_model(plant, PlantConfig(model=model), "mine")
        plant.Finalize()
    else:
        plant, _ = add_arm(builder, PlantConfig(model=model))
        instance = None
    kwargs = dict(plant=plant, model_instance=instance) if use_actuation else {}
    ctrl = builder.AddSystem(ad.AfsncController(2, control_period=0.005, **kwargs))
    target = builder.AddSystem(ConstantVectorSource([0.3, -0.2, 0.0, 0.0]))
    state = (
        plant.get_state_output_port() if instance is None else plant.get_state_output_port(instance)
    )
    act = (
        plant.get_actuation_input_port()
        if instance is None
        else plant.get_actuation_input_port(instance)
    )
    builder.Connect(state, ctrl.GetInputPort("estimated_state"))
    builder.Connect(target.get_output_port(), ctrl.GetInputPort("desired_state"))
    out = "actuation" if use_actuation else "generalized_force"
    builder.Connect(ctrl.GetOutputPort(out), act)
    if shared:
        other = plant.GetModelInstanceByName("other::two_link_arm")
        builder.ExportInput(plant.get_actuation_input_port(other), "other_u")
    diagram = builder.Build()
    sim = Simulator(diagram)
    if shared:
        diagram.get_input_port(0).FixValue(sim.get_mutable_context(), np.zeros(2))
    sim.AdvanceTo(duration)
    pc = plant.GetMyContextFromRoot(sim.get_context())
    q = plant.GetPositions(pc) if instance is None else plant.GetPositions(pc, instance)
    return q, plant.MakeActuationMatrix()


def test_actuation_output_drives_a_permuted_actuator_arm_like_the_plain_one(tmp_path):
    permuted = _permuted_urdf(tmp_path)
    q_plain, B_plain = _own_diagram_run("models/two_link_arm.urdf", use_actuation=False)
    q_perm, B_perm = _own_diagram_run(permuted, use_actuation=True)
    # The permuted model really is one (Drake's B is the swap), and relabelling actuators
    # does not change the physics: the same trajectory, bit for bit.
    np.testing.assert_array_equal(B_plain, np.eye(2))
    np.testing.assert_array_equal(B_perm, [[0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_array_equal(q_perm, q_plain)


def test_actuation_output_of_a_model_instance_in_a_shared_plant(tmp_path):
    q_plain, _ = _own_diagram_run("models/two_link_arm.urdf", use_actuation=False)
    q_shared, _ = _own_diagram_run(_permuted_urdf(tmp_path), use_actuation=True, shared=True)
    np.testing.assert_allclose(q_shared, q_plain, rtol=0, atol=1e-9)


def test_actuation_needs_a_finalized_plant_of_n_joints():
    from pydrake.multibody.plant import MultibodyPlant

    from afsnc_drake.config.scenario import PlantConfig
    from afsnc_drake.errors import ConfigError
    from afsnc_drake.model.plant import make_plant

    with pytest.raises(ConfigError, match="plant: must be a finalized MultibodyPlant"):
        ad.AfsncController(2, plant=MultibodyPlant(0.0))
    with pytest.raises(ConfigError, match="plant: the plant has 2 velocities .* num_joints = 3"):
        ad.AfsncController(3, plant=make_plant(PlantConfig()))
    with pytest.raises(ConfigError, match="model_instance: needs plant="):
        ad.AfsncController(2, model_instance=1)


# --- seam 4: delay_compensation is never silently ignored -------------------------------------
def _delay_loop(compensate, delay_compensation=1):
    from pydrake.systems.analysis import Simulator

    from afsnc_drake.config.scenario import PlantConfig
    from afsnc_drake.model.plant import add_arm, make_plant
    from afsnc_drake.systems.delay import add_delay_compensator

    builder = DiagramBuilder()
    plant, _ = add_arm(builder, PlantConfig())
    params = _gains(delay_compensation=delay_compensation)
    ctrl = builder.AddSystem(ad.AfsncController(2, params, plant=plant))
    target = builder.AddSystem(ConstantVectorSource([0.3, -0.2, 0.0, 0.0]))
    builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("estimated_state"))
    builder.Connect(target.get_output_port(), ctrl.GetInputPort("desired_state"))
    builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port())
    if compensate:
        add_delay_compensator(builder, ctrl, 1, plant_model=make_plant(PlantConfig()))
    sim = Simulator(builder.Build())
    sim.AdvanceTo(0.02)
    return ctrl.GetOutputPort("generalized_force").Eval(
        ctrl.GetMyContextFromRoot(sim.get_context())
    )


def test_delay_compensation_without_a_compensator_is_refused_naming_the_helper():
    from afsnc_drake.errors import ConfigError

    with pytest.raises(
        ConfigError, match="controllers.afsnc.delay_compensation: is 1 .*add_delay_compensator"
    ):
        _delay_loop(compensate=False)
    # With the compensator it runs, and the compensation acts (before the fix the torques
    # were bit-identical to delay_compensation = 0).
    compensated = _delay_loop(compensate=True)
    plain = _delay_loop(compensate=False, delay_compensation=0)
    assert np.all(np.isfinite(compensated)) and not np.array_equal(compensated, plain)


# --- seam 5: run_loop keeps the user's integrator ---------------------------------------------
def test_run_loop_keeps_a_users_fixed_step_integrator():
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

    from afsnc_drake.loop.simulation import run_loop

    sc = ad.load_scenario("paper")
    sc.duration = 0.5
    loop = build_closed_loop(sc, "afsnc")
    sim = Simulator(loop.diagram)
    h = 1e-4
    config = SimulatorConfig(
        integration_scheme="runge_kutta2", max_step_size=h, use_error_control=False
    )
    ApplySimulatorConfig(config, sim)
    integrator = sim.get_integrator()
    run_loop(loop, sim)
    # run_loop runs (N + 1.5) T = 0.5075 s: at least 0.5075 / h fixed steps of at most h.
    assert integrator.get_num_steps_taken() >= round(0.5075 / h)
    # (Drake may stretch a step by a hair to land on an event time.)
    assert integrator.get_largest_step_size_taken() <= 1.01 * h
    assert integrator.get_fixed_step_mode() and integrator.get_maximum_step_size() == h


# --- seam 6: divergence limits per controller ---------------------------------------------------
def _advance_at(q0, **kwargs):
    from pydrake.systems.analysis import Simulator

    ctrl = ad.AfsncController(2, **kwargs)
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, [q0, 0.0, 0.0, 0.0])
    ctrl.GetInputPort("desired_state").FixValue(ctx, [q0 + 0.01, 0.0, 0.0, 0.0])
    return sim.AdvanceTo(0.02), ctx


@pytest.mark.parametrize("step", ["compiled", "numpy"])
def test_divergence_limits_are_per_controller_and_can_be_off(step):
    # A continuous joint wound up to 1000.5 rad is a legal state: the default limit of
    # 1000 rad stops the run at t = 0 and says why in the status; raised or off, it runs.
    status, ctx = _advance_at(1000.5, step=step)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert ctx.get_time() == 0.0
    assert "joint 1: |q| = 1000.5 rad exceeds the divergence limit 1000 rad" in status.message()
    for limits in (None, (None, None, None), (1e4, 1e3, 1e6)):
        status, ctx = _advance_at(1000.5, step=step, divergence_limits=limits)
        assert status.reason() == status.ReturnReason.kReachedBoundaryTime
        assert ctx.get_time() == 0.02


def test_divergence_limits_refuse_what_the_fast_path_cannot_check():
    from afsnc_drake.errors import ConfigError

    with pytest.raises(
        ConfigError, match="divergence_limits: the angle limit must be None .*>= 1000"
    ):
        ad.AfsncController(2, divergence_limits=(10.0, None, None))
    with pytest.raises(ConfigError, match="divergence_limits: must be None or"):
        ad.AfsncController(2, divergence_limits=(1e4, 1e4))


# --- seam 9: the API a Drake user reads -----------------------------------------------------------
def test_constructor_signature_names_and_docstring_are_the_real_ones():
    import inspect

    for cls in (ad.AfsncController, ad.SmcController):
        params = inspect.signature(cls).parameters
        assert list(params)[:5] == [
            "num_joints",
            "params",
            "control_period",
            "step",
            "initial_weights",
        ]
        assert {"plant", "model_instance", "divergence_limits"} <= set(params)
        assert "args" not in params and "kwargs" not in params
        assert "𝓣" not in cls.__name__ and cls.__name__.endswith("Controller")
        for word in ("initial_weights", "actuation", "estimated_state", "Clone()"):
            assert word in cls.__doc__, word
    assert ad.AfsncController.__name__ == "AfsncController"
    ctrl = ad.AfsncController(2, control_period=0.01)
    ctrl.set_name("left")
    assert repr(ctrl).startswith("AfsncController(num_joints=2, control_period=0.01, ")
    assert repr(ctrl).endswith("name='left')")
    assert type(ctrl.ToAutoDiffXd()).__name__ == "AfsncController_[AutoDiffXd]"


@pytest.mark.parametrize(
    "W, message",
    [
        (np.zeros((3, 3)), r"initial_weights: must have shape \(num_centers, n\) = \(12, 2\)"),
        (np.full((12, 2), np.nan), "initial_weights: must be finite"),
    ],
)
def test_initial_weights_of_the_wrong_shape_or_not_finite_are_refused(W, message):
    from afsnc_drake.errors import ConfigError

    with pytest.raises(ConfigError, match=message):
        ad.AfsncController(2, initial_weights=W)


def test_enabled_nan_is_disabled():
    from pydrake.systems.analysis import Simulator

    ctrl = ad.AfsncController(2)
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, [0.1, -0.1, 0.0, 0.0])
    ctrl.GetInputPort("desired_state").FixValue(ctx, np.zeros(4))
    ctrl.GetInputPort("enabled").FixValue(ctx, [np.nan])
    sim.AdvanceTo(0.012)
    # Disabled (THEORY.md section 11): zero torque, weights and xi as they started.
    np.testing.assert_array_equal(ctrl.GetOutputPort("generalized_force").Eval(ctx), [0.0, 0.0])
    np.testing.assert_array_equal(ctrl.get_weights(ctx), np.zeros((ctrl.num_centers, 2)))
    assert ctrl.get_adaptive_gain(ctx) == ctrl.params.xi0


def test_clone_and_deepcopy_are_controllers_with_the_same_defaults():
    import copy

    ctrl = ad.AfsncController(2, _gains(k1=np.array(21.0)), control_period=0.01)
    ctrl.set_name("mine")
    for other in (ctrl.Clone(), copy.deepcopy(ctrl)):
        assert type(other) is type(ctrl) and other is not ctrl
        assert other.get_name() == "mine" and other.control_period == 0.01
        np.testing.assert_array_equal(other.get_params(None).k1, [21.0, 21.0])


# --- seam 10: the timing conventions, documented where the controller is ---------------------
def test_logged_torque_lags_one_sample_and_discrete_time_delay_adds_two():
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import DiscreteTimeDelay, LogVectorOutput, ZeroOrderHold

    T, K = 0.005, 8
    builder = DiagramBuilder()
    ctrl = builder.AddSystem(ad.AfsncController(2, control_period=T))
    # A reference that moves every sample, so that every tau_k differs.
    from pydrake.systems.primitives import Sine

    sine = builder.AddSystem(Sine([0.3, 0.2, 0.3, 0.2], [7.0, 5.0, 7.0, 5.0], np.zeros(4)))
    builder.Connect(sine.get_output_port(0), ctrl.GetInputPort("desired_state"))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(zero.get_output_port(), ctrl.GetInputPort("estimated_state"))
    delay = builder.AddSystem(DiscreteTimeDelay(T, 1, 2))
    zoh = builder.AddSystem(ZeroOrderHold(T, 2))
    tau = ctrl.GetOutputPort("generalized_force")
    builder.Connect(tau, delay.get_input_port())
    builder.Connect(tau, zoh.get_input_port())
    logger = LogVectorOutput(tau, builder, T)
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    held, delayed, zoh_out = [], [], []
    for k in range(K):  # what the plant would integrate over (t_k, t_(k+1))
        sim.AdvanceTo((k + 0.5) * T)
        held.append(tau.Eval(ctrl.GetMyContextFromRoot(ctx)).copy())
        delayed.append(delay.get_output_port().Eval(delay.GetMyContextFromRoot(ctx)).copy())
        zoh_out.append(zoh.get_output_port().Eval(zoh.GetMyContextFromRoot(ctx)).copy())
    held, delayed, zoh_out = map(np.array, (held, delayed, zoh_out))
    log = logger.FindLog(ctx).data().T  # rows at t_0 .. t_(K-1)
    assert not np.allclose(held[1:], held[:-1])
    np.testing.assert_array_equal(log[0], [0.0, 0.0])
    np.testing.assert_array_equal(log[1:K], held[: K - 1])  # row k is tau_(k-1)
    np.testing.assert_array_equal(zoh_out[1:], held[:-1])  # a ZOH: one sample
    np.testing.assert_array_equal(delayed[2:], held[:-2])  # DiscreteTimeDelay(T, 1): two
    # ... and that is what the controller's documentation says.
    doc = ad.AfsncController.__doc__
    assert "records the value held *before* the update at t_k, i.e. tau_(k-1)" in doc
    assert "``DiscreteTimeDelay(T, 1, n)``" in doc and "gives *two* samples of delay" in doc


# --- seam 7: a finite derivative at rest (e = 0) --------------------------------------------------
def test_linearize_at_rest_is_finite_with_the_documented_slope():
    from afsnc_drake.core.surfaces import ABS_FLOOR
    from afsnc_drake.loop.simulation import linearize

    ctrl = ad.AfsncController(2)
    ctx = ctrl.CreateDefaultContext()
    x = np.array([0.1, -0.2, 0.0, 0.0])
    for port, value in (("estimated_state", x), ("desired_state", x)):
        ctrl.GetInputPort(port).FixValue(ctx, value)
    lin = linearize(
        ctrl,
        ctx,
        input_port_index=ctrl.GetInputPort("estimated_state").get_index(),
        output_port_index=ctrl.GetOutputPort("generalized_force").get_index(),
        equilibrium_check_tolerance=np.inf,
    )
    for M in (lin.A(), lin.B(), lin.C(), lin.D()):
        assert np.all(np.isfinite(M))
    # tau = (K1 + xi) s + K2 sgn(s), s = edot + phi1 e + phi2 sig(e)^r, e = qd - q: with the
    # slope of sig at e = 0 taken as r ABS_FLOOR^(r-1) (the one sig_rate uses),
    # dtau_i/dq_i = -(K1 + xi)(phi1 + phi2 r ABS_FLOOR^(r-1)), dtau_i/dv_i = -(K1 + xi).
    dq = -25.0 * (20.0 + 3.0 * 0.6 * ABS_FLOOR ** (0.6 - 1.0))
    np.testing.assert_allclose(lin.B()[:2], [[dq, 0, -25, 0], [0, dq, 0, -25]], rtol=1e-12)


def test_the_autodiff_gradient_from_rest_is_finite():
    from pydrake.autodiffutils import AutoDiffXd
    from pydrake.systems.analysis import Simulator_

    sc = ad.load_scenario("paper")
    sc.duration = 0.1
    sc.controllers.afsnc.switching = "saturation"
    sc.controllers.afsnc.boundary = 0.5
    q0 = [0.1, 0.0]  # the paper reference's qd(0): e(0) = 0
    sc.initial_state.q = np.array(q0)
    loop = build_closed_loop(sc, "afsnc")
    diagram = loop.diagram.ToAutoDiffXd()
    plant = diagram.GetSubsystemByName("plant")
    sim = Simulator_[AutoDiffXd](diagram)
    ctx = sim.get_mutable_context()
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    plant.SetPositions(pctx, [AutoDiffXd(q0[0], [1.0, 0.0]), AutoDiffXd(q0[1], [0.0, 1.0])])
    sim.AdvanceTo(0.1)
    q = plant.GetPositions(plant.GetMyContextFromRoot(ctx))
    grad = np.array([qi.derivatives() for qi in q])
    assert grad.shape == (2, 2) and np.all(np.isfinite(grad)) and np.any(grad != 0.0)
    xd0 = diagram.GetSubsystemByName("log_desired_state").FindLog(ctx).data()[:2, 0]
    assert [v.value() for v in xd0] == q0  # it did start at e = 0


# --- seam 8: add_arm_view for an arm welded in code and for package:// models ------------------
def _arm_package(tmp_path, weld_in_urdf):
    """A package ``my_arms`` holding the paper's arm, with or without its base weld."""
    from pathlib import Path

    text = (Path(ad.__file__).parent / "models" / "two_link_arm.urdf").read_text()
    if not weld_in_urdf:
        start = text.index('  <joint name="base_weld" type="fixed">')
        end = text.index("</joint>", start) + len("</joint>\n")
        text = text[:start] + text[end:]
    pkg = tmp_path / "my_arms"
    pkg.mkdir()
    (pkg / "package.xml").write_text(
        '<?xml version="1.0"?>\n<package format="2"><name>my_arms</name>'
        "<version>0.0.1</version><description>arms</description>"
        "<maintainer email='a@b.c'>a</maintainer><license>BSD</license></package>\n"
    )
    (pkg / "arm.urdf").write_text(text)
    return pkg


def _viewed_arm(tmp_path, weld_in_urdf, X_WB=None, use_package=True):
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph

    from afsnc_drake.views.arm_view import add_arm_view
    from afsnc_drake.views.meshcat import start_meshcat

    pkg = _arm_package(tmp_path, weld_in_urdf)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    parser.package_map().Add("my_arms", str(pkg))
    (instance,) = parser.AddModels(url="package://my_arms/arm.urdf")
    if X_WB is None:
        X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, 0.7), [0.3, -0.2, 0.5])
    if not weld_in_urdf:  # the user's code welds the arm's base
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance), X_WB)
    plant.Finalize()
    desired = builder.AddSystem(ConstantVectorSource([0.4, -0.3, 0.0, 0.0]))
    meshcat = start_meshcat()
    if use_package:
        where = dict(model="package://my_arms/arm.urdf", package_map=parser.package_map())
    else:
        where = dict(model=str(pkg / "arm.urdf"))
    view = add_arm_view(
        builder,
        meshcat=meshcat,
        plant=plant,
        scene_graph=scene_graph,
        desired_state=desired.get_output_port(),
        model_instance=instance,
        **where,
    )
    builder.ExportInput(plant.get_actuation_input_port(), "u")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    diagram.get_input_port(0).FixValue(context, np.zeros(2))
    diagram.ForcedPublish(context)
    assert meshcat.HasPath("/drake/arm/desired/arm")
    return plant, view


@pytest.mark.parametrize("weld_in_urdf, use_package", [(True, True), (False, True), (False, False)])
def test_arm_view_of_a_package_model_welded_in_code_puts_the_ghost_where_the_arm_is(
    tmp_path, weld_in_urdf, use_package
):
    plant, view = _viewed_arm(tmp_path, weld_in_urdf, use_package=use_package)
    ghost = view.ghost_plant
    assert ghost.num_positions() == 2
    # The ghost at q is where the user's own plant puts the arm at q (its kinematics,
    # weld pose included): link poses and the traced tip agree.
    q = np.array([0.4, -0.3])
    pc, gc = plant.CreateDefaultContext(), ghost.CreateDefaultContext()
    plant.SetPositions(pc, q)
    ghost.SetPositions(gc, q)
    for link in ("base", "link1", "link2"):
        X_user = plant.EvalBodyPoseInWorld(pc, plant.GetBodyByName(link))
        X_ghost = ghost.EvalBodyPoseInWorld(gc, ghost.GetBodyByName(link))
        np.testing.assert_allclose(X_ghost.GetAsMatrix4(), X_user.GetAsMatrix4(), atol=1e-12)
    body, p_BT = view.tip_paths._body, view.tip_paths._p_BT
    tip = plant.CalcPointsPositions(
        pc, plant.GetBodyByName(body.name()).body_frame(), p_BT.reshape(3, 1), plant.world_frame()
    )[:, 0]
    np.testing.assert_allclose(view.tip_paths.tip_position(q), tip, atol=1e-12)


def test_arm_view_names_a_package_it_cannot_find(tmp_path):
    from afsnc_drake.errors import ConfigError
    from afsnc_drake.views.arm_view import add_arm_view
    from afsnc_drake.views.meshcat import start_meshcat

    builder = DiagramBuilder()
    from afsnc_drake.config.scenario import PlantConfig
    from afsnc_drake.model.plant import add_arm

    plant, scene_graph = add_arm(builder, PlantConfig())
    desired = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    with pytest.raises(ConfigError, match="model: could not load package://nowhere/arm.urdf"):
        add_arm_view(
            builder,
            meshcat=start_meshcat(),
            plant=plant,
            scene_graph=scene_graph,
            desired_state=desired.get_output_port(),
            model="package://nowhere/arm.urdf",
        )
