"""The direct closed loop as a Drake Diagram: :func:`add_closed_loop`,
:func:`build_closed_loop`, its initial conditions, and the true f(x) of a run.

Wiring (THEORY.md sections 1-5)::

    reference ──desired_state, desired_acceleration──▶ controller
    plant.state ──estimated_state──▶ controller ──generalized_force──▶ plant.actuation
    disturbance ──▶ -(lambda_d + F(v)) ──▶ plant.applied_generalized_force

Loggers (VectorLogSink) sample at the control period. A scenario with
``interface.kind: lcm`` is assembled by :func:`~afsnc_drake.loop.lcm_loop.add_lcm_closed_loop`.
"""

import typing
import warnings

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import MatrixGain

from afsnc_drake.config import checks
from afsnc_drake.config.params import check_kind
from afsnc_drake.config.resolve import check_unmodelled
from afsnc_drake.config.resolved import ResolvedScenario
from afsnc_drake.config.scenario import INTERFACE_DELAY, Scenario
from afsnc_drake.core.kernel import resolve_step
from afsnc_drake.core.kinds import DEFAULT_KIND
from afsnc_drake.loop.lcm_loop import add_lcm_closed_loop
from afsnc_drake.loop.parts import ClosedLoop, add_controller, add_loop_loggers, add_resolved_arm
from afsnc_drake.model.plant import add_external_force, apply_masses
from afsnc_drake.systems.controller_state import split_controller_state
from afsnc_drake.systems.delay import add_compensation, delayed_gain_warning
from afsnc_drake.systems.faults import add_actuator_faults, add_sensor_noise
from afsnc_drake.systems.sources import make_disturbance, make_reference, seed_random_sources


def add_closed_loop(
    builder: DiagramBuilder,
    scenario: typing.Union[Scenario, ResolvedScenario],
    controller: str = DEFAULT_KIND,
    step: str = "auto",
) -> ClosedLoop:
    """Adds the arm, sources, controller and loggers of ``scenario`` to ``builder``.

    Use this to embed the loop in a larger diagram (e.g. add a MeshcatVisualizer on the
    returned scene graph before building).

    The scenario is resolved once (:func:`~afsnc_drake.model.resolve.resolve_against`): the
    fields that need no model are checked first, then the model is parsed into the
    diagram's own plant (the only parse of a run) and every other field is checked against
    that plant before anything else is added. The sources, faults and friction are built
    from the resolved values.

    Args:
        builder: a DiagramBuilder.
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`, or a
            :class:`~afsnc_drake.config.resolved.ResolvedScenario` (resolved again against
            the new plant: that costs no parse, and the file may have changed since).
        controller: a registered kind (:mod:`afsnc_drake.core.kinds`; default the
            paper's AFSNC).
        step: the controller's control step, ``"auto"``, ``"compiled"`` or ``"numpy"``
            (:mod:`afsnc_drake.core.kernel`).

    Returns:
        A :class:`~afsnc_drake.loop.parts.ClosedLoop` whose ``diagram`` is None until built.

    Raises:
        ConfigError: any bad field of ``scenario``, naming it. Only the plant (and its
            SceneGraph) has been added to ``builder`` then.
    """
    check_kind(controller)
    resolve_step(step)
    source = scenario.source if isinstance(scenario, ResolvedScenario) else scenario
    check_unmodelled(source)  # before anything is added to the builder
    if source.interface.kind == "lcm":  # through LCM messages only (THEORY.md section 11)
        return add_lcm_closed_loop(builder, source, controller, step)
    # q(0) is the plant's default positions: SetDefaultContext and SetRandomContext keep it.
    plant, scene_graph, resolved = add_resolved_arm(builder, source)
    T = resolved.control_period
    n = resolved.num_joints

    reference = builder.AddSystem(make_reference(resolved.reference, n))
    dist_diagram, random_sources = make_disturbance(resolved.disturbance, n)
    disturbance = builder.AddSystem(dist_diagram)
    add_external_force(builder, plant, disturbance.get_output_port(), resolved.plant)

    # A controller without a torque limit of its own respects the actuator's. (The
    # controller resolves its parameters itself; resolved.controllers holds the same.)
    ctrl = add_controller(
        builder,
        controller,
        source.controllers,
        resolved.faults.torque_limit,
        n,
        T,
        step,
        plant_config=source.plant,
        known_delay=INTERFACE_DELAY["direct"],
    )
    measured, noise_sources = add_sensor_noise(
        builder, plant.get_state_output_port(), resolved.faults, n, T
    )
    random_sources = random_sources + noise_sources
    builder.Connect(measured, ctrl.GetInputPort("estimated_state"))
    builder.Connect(reference.GetOutputPort("desired_state"), ctrl.GetInputPort("desired_state"))
    builder.Connect(
        reference.GetOutputPort("desired_acceleration"), ctrl.GetInputPort("desired_acceleration")
    )
    # The torque and the logged diagnostics through a C++ Demultiplexer of the
    # controller's state (the controller's own ports compute the same in Python).
    ctrl_state = split_controller_state(builder, ctrl)
    torque_port = ctrl_state.get_output_port(0)
    _connect_actuation(
        builder, plant, add_actuator_faults(builder, torque_port, resolved.faults, n, T)
    )

    add_compensation(builder, ctrl, scenario)  # delay_compensation > 0 (THEORY.md section 11)
    warning = delayed_gain_warning(
        ctrl, source, resolved.faults.actuation_delay, "faults.actuation_delay"
    )
    if warning is not None:
        warnings.warn(warning, stacklevel=2)
    loggers = add_loop_loggers(builder, plant, reference, ctrl_state, T)
    return ClosedLoop(
        None,
        plant,
        scene_graph,
        ctrl,
        reference,
        disturbance,
        loggers,
        random_sources,
        source,
        controller,
        resolved=resolved,
    )


def compute_true_f(
    loop: ClosedLoop, result: typing.Any, ad: np.ndarray, params: typing.Any = None
) -> np.ndarray:
    """f(x) of eq. (15) at every logged sample, from the loop's own plant (evaluated in a
    context of its own, with the scenario's masses and friction) and the controller's
    surface (its parameters of the run: ``params``).

    Args:
        loop: the built ClosedLoop that produced ``result``.
        result: its SimulationResult (q, v, qd, vd are read).
        ad: (N+1, n) logged desired accelerations.
        params: the controller's parameters of the run (its context's,
            ``controller.get_params(context)``); None: its defaults.

    Returns:
        The (N+1, n) array f.
    """
    from afsnc_drake.model.true_dynamics import make_model, surface_coefficients, true_f_samples

    if params is None:
        params = loop.controller.params

    if loop.f_model is None:
        loop.f_model = make_model(loop.plant_section, loop.plant)
    plant, context, fv, fc = loop.f_model
    a, b, r = surface_coefficients(loop.kind, params)
    f = true_f_samples(
        plant, context, result.q, result.v, result.qd, result.vd, ad, a, b, r, fv, fc
    )
    change = loop.plant_section.payload_change
    if change is not None:  # from the payload change on, f is that of the new masses
        rows = result.t >= float(change.time) - 1e-12
        changed = plant.CreateDefaultContext()
        apply_masses(plant, changed, change.masses)
        # (the rows unpacked by name: mypy cannot place a star argument before others)
        q_, v_, qd_, vd_, ad_ = (x[rows] for x in (result.q, result.v, result.qd, result.vd, ad))
        f[rows] = true_f_samples(plant, changed, q_, v_, qd_, vd_, ad_, a, b, r, fv, fc)
    return f


def _connect_actuation(
    builder: DiagramBuilder, plant: MultibodyPlant, force_port: OutputPort
) -> None:
    """generalized force -> actuation: u = B^T tau (B is a permutation)."""
    # (Any: pydrake's stubs spell arrays as ndarray[float64[m, 1]], which numpy's do not match)
    B: typing.Any = plant.MakeActuationMatrix()
    if np.array_equal(B, np.eye(B.shape[0])):
        builder.Connect(force_port, plant.get_actuation_input_port())
    else:
        perm = builder.AddNamedSystem("to_actuation", MatrixGain(B.T))
        builder.Connect(force_port, perm.get_input_port())
        builder.Connect(perm.get_output_port(), plant.get_actuation_input_port())


def build_closed_loop(
    scenario: typing.Union[Scenario, ResolvedScenario],
    controller: str = DEFAULT_KIND,
    step: str = "auto",
) -> ClosedLoop:
    """Builds the closed-loop Diagram of ``scenario`` with one controller.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` (or a
            :class:`~afsnc_drake.config.resolved.ResolvedScenario`).
        controller: controller kind.
        step: the controller's control step (see :func:`add_closed_loop`).

    Returns:
        A :class:`~afsnc_drake.loop.parts.ClosedLoop` with ``diagram`` built.
    """
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario, controller, step)
    loop.diagram = builder.Build()
    loop.diagram.set_name(f"closed_loop_{controller}")
    return loop


def set_initial_conditions(loop: typing.Any, context: Context) -> None:
    # (loop Any: a ClosedLoop, or any object with its fields, such as a benchmark's loop)
    """Writes q(0), v(0), the plant's mass overrides and the random seeds into the
    root ``context``.

    Args:
        loop: a ClosedLoop (its ``resolved`` values are used; an object without them,
            such as a benchmark's own loop, has its ``scenario`` resolved here).
        context: the root context of ``loop.diagram``.
    """
    resolved = getattr(loop, "resolved", None)
    if resolved is not None:
        q0, v0 = resolved.initial_state.q, resolved.initial_state.v
        masses = resolved.plant.masses
    else:
        n = loop.num_joints
        init = loop.scenario.initial_state
        q0 = checks.per_joint(init.q, n, "initial_state.q")
        v0 = checks.per_joint(init.v, n, "initial_state.v")
        masses = loop.scenario.plant.masses
    plant_context = loop.plant.GetMyMutableContextFromRoot(context)
    loop.plant.SetPositions(plant_context, q0)
    loop.plant.SetVelocities(plant_context, v0)
    apply_masses(loop.plant, plant_context, masses)
    seed_random_sources(loop.diagram, context, loop.random_sources)
