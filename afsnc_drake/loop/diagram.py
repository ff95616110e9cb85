"""The closed loop as a Drake Diagram, and ``simulate(scenario, controller=KIND)``.

Wiring (THEORY.md sections 1-5)::

    reference ──desired_state, desired_acceleration──▶ controller
    plant.state ──estimated_state──▶ controller ──generalized_force──▶ plant.actuation
    disturbance ──▶ -(lambda_d + F(v)) ──▶ plant.applied_generalized_force

Loggers (VectorLogSink) sample at the control period.
"""

import dataclasses
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, MatrixGain

from afsnc_drake.config import checks
from afsnc_drake.config.params import check_kind, with_actuator_limit
from afsnc_drake.config.resolve import check_unmodelled
from afsnc_drake.config.resolved import ResolvedScenario
from afsnc_drake.config.run_checks import map_run_error
from afsnc_drake.config.scenario import Scenario
from afsnc_drake.core.kernel import resolve_step
from afsnc_drake.core.limits import MINIMUM_STEP, first_violation
from afsnc_drake.core.metrics import compute_metrics, weight_norm_metrics
from afsnc_drake.errors import ConfigError, SimulationDiverged
from afsnc_drake.model.plant import add_arm, add_external_force, apply_masses
from afsnc_drake.model.resolve import resolve_against
from afsnc_drake.systems.controller_state import parse_divergence, split_controller_state
from afsnc_drake.systems.controllers import make_controller
from afsnc_drake.systems.delay import add_compensation
from afsnc_drake.systems.faults import add_actuator_faults, add_sensor_noise
from afsnc_drake.systems.monitor import DivergenceMonitor
from afsnc_drake.systems.sources import make_disturbance, make_reference, seed_random_sources

#: Names of the logged signals and the arrays of log.npz (THEORY.md section 5).
LOG_KEYS = ("t", "q", "v", "qd", "vd", "tau", "s", "f_hat", "f", "xi", "w_norm")


@dataclasses.dataclass
class ClosedLoop:
    """Handles to a built closed loop.

    Attributes:
        diagram: the root Diagram.
        plant: the simulated MultibodyPlant.
        scene_graph: its SceneGraph.
        controller: the controller LeafSystem.
        reference: the reference Diagram (``desired_state``, ``desired_acceleration``).
        disturbance: the disturbance Diagram (``disturbance``).
        loggers: VectorLogSinks by signal name (``state``, ``desired_state``, ``tau``,
            ``diagnostics`` (the controller's [s, f_hat, xi, weight norms]),
            ``desired_acceleration``); f is computed after the run from these
            (:func:`compute_true_f`).
        random_sources: (RandomSource, seed) pairs to seed in each new context.
        scenario: the Scenario it was built from.
        kind: the controller kind.
        f_model: the model f(x) is computed from after a run: the loop's own ``plant``
            in a context of its own, built on first use
            (:func:`~afsnc_drake.model.true_dynamics.make_model`).
        resolved: the :class:`~afsnc_drake.config.resolved.ResolvedScenario` the loop was
            built from (q(0), v(0) and the mass overrides of
            :func:`set_initial_conditions` come from it).
    """

    diagram: object
    plant: object
    scene_graph: object
    controller: object
    reference: object
    disturbance: object
    loggers: dict
    random_sources: list
    scenario: Scenario
    kind: str
    f_model: object = None
    resolved: ResolvedScenario = None

    @property
    def num_joints(self):
        return self.plant.num_velocities()


def add_closed_loop(builder, scenario, controller="afsnc", step="auto"):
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
        controller: controller kind (``smc``, ``nnsmc``, ``nnsmac``, ``afsnc``).
        step: the controller's control step, ``"auto"``, ``"compiled"`` or ``"numpy"``
            (:mod:`afsnc_drake.core.kernel`).

    Returns:
        A :class:`ClosedLoop` whose ``diagram`` is None until built.

    Raises:
        ConfigError: any bad field of ``scenario``, naming it. Only the plant (and its
            SceneGraph) has been added to ``builder`` then.
    """
    check_kind(controller)
    resolve_step(step)
    source = scenario.source if isinstance(scenario, ResolvedScenario) else scenario
    check_unmodelled(source)  # before anything is added to the builder
    if source.interface.kind == "lcm":  # through LCM messages only (THEORY.md section 11)
        from afsnc_drake.loop.lcm_link import add_lcm_closed_loop

        return add_lcm_closed_loop(builder, source, controller, step)
    plant, scene_graph = add_arm(builder, source.plant, float(source.plant.time_step))
    resolved = resolve_against(source, plant)
    T = resolved.control_period
    n = resolved.num_joints
    # q(0) as the plant's default positions: SetDefaultContext and SetRandomContext keep it.
    plant.SetDefaultPositions(np.array(resolved.initial_state.q, dtype=float))

    reference = builder.AddSystem(make_reference(resolved.reference, n))
    dist_diagram, random_sources = make_disturbance(resolved.disturbance, n)
    disturbance = builder.AddSystem(dist_diagram)
    add_external_force(builder, plant, disturbance.get_output_port(), resolved.plant)

    # A controller without a torque limit of its own respects the actuator's. (The
    # controller resolves its parameters itself; resolved.controllers holds the same.)
    params = with_actuator_limit(
        getattr(source.controllers, controller), resolved.faults.torque_limit
    )
    ctrl = builder.AddNamedSystem(controller, make_controller(controller, n, params, T, step))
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


def compute_true_f(loop, result, ad, params=None):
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
        section = loop.resolved.plant if loop.resolved is not None else loop.scenario.plant
        loop.f_model = make_model(section, loop.plant)
    plant, context, fv, fc = loop.f_model
    a, b, r = surface_coefficients(loop.kind, params)
    f = true_f_samples(
        plant, context, result.q, result.v, result.qd, result.vd, ad, a, b, r, fv, fc
    )
    change = loop.scenario.plant.payload_change
    if change is not None:  # from the payload change on, f is that of the new masses
        rows = result.t >= float(change.time) - 1e-12
        changed = plant.CreateDefaultContext()
        apply_masses(plant, changed, change.masses)
        f[rows] = true_f_samples(
            plant,
            changed,
            *(x[rows] for x in (result.q, result.v, result.qd, result.vd, ad)),
            a,
            b,
            r,
            fv,
            fc,
        )
    return f


def add_loop_loggers(builder, plant, reference, ctrl_state, period):
    """The loggers of a closed loop, sampled at the control period: the plant's state, the
    reference, the commanded torque and the controller's diagnostics [s, f_hat, xi, weight
    norms] (the outputs 0 and 1 of
    :func:`~afsnc_drake.systems.controller_state.split_controller_state`),
    and qd_ddot. f(x) of eq. (15) is computed after the run from these logs
    (:func:`compute_true_f`): as a Python system in the loop it cost more than the
    controller.

    Args:
        builder: the DiagramBuilder.
        plant: the arm's MultibodyPlant.
        reference: the reference source (``desired_state``, ``desired_acceleration``).
        ctrl_state: the controller's state Demultiplexer.
        period: the control period T.

    Returns:
        A dict name -> VectorLogSink (named ``log_<name>``).
    """
    loggers = {
        "state": LogVectorOutput(plant.get_state_output_port(), builder, period),
        "desired_state": LogVectorOutput(reference.GetOutputPort("desired_state"), builder, period),
        "tau": LogVectorOutput(ctrl_state.get_output_port(0), builder, period),
        "diagnostics": LogVectorOutput(ctrl_state.get_output_port(1), builder, period),
        "desired_acceleration": LogVectorOutput(
            reference.GetOutputPort("desired_acceleration"), builder, period
        ),
    }
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    return loggers


def _connect_actuation(builder, plant, force_port):
    """generalized force -> actuation: u = B^T tau (B is a permutation)."""
    B = plant.MakeActuationMatrix()
    if np.array_equal(B, np.eye(B.shape[0])):
        builder.Connect(force_port, plant.get_actuation_input_port())
    else:
        perm = builder.AddNamedSystem("to_actuation", MatrixGain(B.T))
        builder.Connect(force_port, perm.get_input_port())
        builder.Connect(perm.get_output_port(), plant.get_actuation_input_port())


def build_closed_loop(scenario, controller="afsnc", step="auto"):
    """Builds the closed-loop Diagram of ``scenario`` with one controller.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` (or a
            :class:`~afsnc_drake.config.resolved.ResolvedScenario`).
        controller: controller kind.
        step: the controller's control step (see :func:`add_closed_loop`).

    Returns:
        A :class:`ClosedLoop` with ``diagram`` built.
    """
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario, controller, step)
    loop.diagram = builder.Build()
    loop.diagram.set_name(f"closed_loop_{controller}")
    return loop


def set_initial_conditions(loop, context):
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


@dataclasses.dataclass
class SimulationResult:
    """The logged arrays of one run (THEORY.md section 5) and its metrics.

    Row k of every array is the control instant t_k = k T, k = 0..N: the plant state
    and reference at t_k, and what the controller computed from them at t_k (the torque
    it then holds over [t_k, t_(k+1)), its s, f_hat and the xi it used).

    Attributes:
        t: (N+1,) times; q, v, qd, vd, tau, s, f_hat: (N+1, n); xi: (N+1,).
        w_norm: (N+1, n) the norm of each joint's weights after the sample,
            ||W_(k+1),:,i||_2 (THEORY.md section 10).
        f: (N+1, n) true f(x) of eq. (15) where computed, else None.
        metrics: dict of THEORY.md section 5 (per-joint lists).
        controller: kind; scenario: scenario name.
        weights: the (b, n) weights at the end of the run (``weights.npz``).
        adaptive_gain: xi at the end of the run.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    qd: np.ndarray
    vd: np.ndarray
    tau: np.ndarray
    s: np.ndarray
    f_hat: np.ndarray
    xi: np.ndarray
    controller: str
    scenario: str
    w_norm: np.ndarray = None
    f: np.ndarray = None
    metrics: dict = dataclasses.field(default_factory=dict)
    weights: np.ndarray = None
    adaptive_gain: float = None

    def arrays(self):
        """The arrays of log.npz, by name."""
        return {k: getattr(self, k) for k in LOG_KEYS if getattr(self, k) is not None}

    def weights_file(self):
        """The arrays of ``weights.npz`` (a warm start for ``initial_weights``): ``W``
        (b, n), ``xi``, ``kind``; None without weights."""
        if self.weights is None:
            return None
        return {
            "W": self.weights,
            "xi": np.array(self.adaptive_gain if self.adaptive_gain is not None else 0.0),
            "kind": np.array(self.controller),
        }

    def save(self, out_dir):
        """Writes ``out_dir/log.npz``, ``out_dir/metrics.json`` and, for the network
        controllers, ``out_dir/weights.npz`` (all or none)."""
        from afsnc_drake.files.outputs import write_run

        weights = self.weights_file() if self.metrics.get("controller") != "smc" else None
        write_run(out_dir, self.arrays(), self.metrics, weights)


def num_samples(scenario):
    """Number of control intervals N = duration / T, validated (the duration must be a
    whole number of periods: :func:`~afsnc_drake.config.resolve.check_unmodelled`)."""
    if isinstance(scenario, ResolvedScenario):
        return scenario.num_samples
    T = checks.period(scenario.control_period, "control_period")
    duration = checks.period(scenario.duration, "duration")
    N = int(round(duration / T))
    if N < 1 or abs(duration / T - N) > 1e-9 * max(1.0, duration / T):
        check_unmodelled(scenario)  # raises the full message
    return N


#: Values of ``run_loop``'s ``monitor`` argument.
MONITOR_MODES = ("sample", "step", "off")


def _monitor_mode(monitor):
    if monitor is True:
        return "sample"
    if monitor is False or monitor is None:
        return "off"
    if monitor not in MONITOR_MODES:
        raise ConfigError(
            "monitor", f"must be one of {MONITOR_MODES} (or True/False), got {monitor!r}"
        )
    return monitor


def reset_context(loop, context):
    """Puts the root ``context`` where a run of ``loop`` starts, keeping the controller's
    parameters (a caller's gains, set with ``controller.set_params(params, context)``):
    time 0, the diagram's default state and other parameters, the scenario's initial
    conditions, mass overrides and seeds, the controller's learned state from its
    parameters (its ``reset_learned_state``), and empty logs.

    Args:
        loop: a built :class:`ClosedLoop`.
        context: a root context of ``loop.diagram``.
    """
    ctrl = loop.controller.GetMyMutableContextFromRoot(context)
    gains = ctrl.get_parameters().Clone()
    context.SetTime(0.0)
    loop.diagram.SetDefaultContext(context)  # state and parameters to the defaults
    ctrl.get_mutable_parameters().SetFrom(gains)  # but the controller's gains
    set_initial_conditions(loop, context)
    loop.controller.reset_learned_state(context)
    for logger in loop.loggers.values():
        logger.FindMutableLog(context).Clear()


def run_loop(loop, simulator=None, monitor="sample", true_f=True):
    """Simulates a built :class:`ClosedLoop` over its scenario and returns the
    :class:`SimulationResult` (metrics: all of THEORY.md section 5, see
    :func:`~afsnc_drake.core.metrics.compute_metrics`, and the wall time).

    The run starts from :func:`reset_context`: the simulator's context keeps its
    parameters (so a sweep can reuse one diagram and change the gains of the context
    with ``controller.set_params(params, simulator.get_mutable_context())``), and
    everything else starts afresh.

    Divergence (see :mod:`afsnc_drake.systems.monitor` and docs/ROBUSTNESS.md): the controller
    checks the measured state and its torque against the divergence limits at every
    sample and ends the run when one is exceeded or not finite; ``monitor`` chooses what
    guards the integrator steps in between.

    Args:
        loop: a built ClosedLoop.
        simulator: optionally a Simulator of ``loop.diagram`` to reuse (its context is
            reset as above, its monitor replaced or cleared).
        monitor: ``"sample"`` (the default; True means the same): the per-sample check
            and, between samples, the integrator's minimum step
            (:data:`~afsnc_drake.core.limits.MINIMUM_STEP`, the integrator throws below it,
            which is reported as a divergence), all in C++ between samples.
            ``"step"``: in addition a Python
            :class:`~afsnc_drake.systems.monitor.DivergenceMonitor` checks the plant's true state
            and the torque at the end of every integrator step (~7 us each; it catches a
            divergence up to one period earlier, at the step it happens). ``"off"``
            (False): only the controller's per-sample check (benchmarks use this to
            measure the guards' cost).
        true_f: compute the true f(x) of eq. (15) after the run (``result.f`` and the
            ``f_error_rms`` metric). False skips it (``result.f`` is None,
            ``f_error_rms`` a list of None), for sweeps that record only tracking
            metrics.

    Raises:
        SimulationDiverged: the state or torque became non-finite or absurd (see
            :mod:`afsnc_drake.systems.monitor`); it names the time and the joint.
        ConfigError: a bad ``monitor``, or a non-finite reference input.
    """
    mode = _monitor_mode(monitor)
    scenario = loop.scenario
    T = float(scenario.control_period)
    N = num_samples(scenario)
    if simulator is None:
        simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    reset_context(loop, context)
    guard = DivergenceMonitor(loop)  # its raise_integrator_failure is used in any mode
    if mode == "step":
        guard.attach(simulator)
    else:
        simulator.clear_monitor()
    integrator = simulator.get_mutable_integrator()
    # A reused integrator keeps its step-size estimate from the last run; reset it so that
    # a rerun is bit-identical to a fresh Simulator (tests/test_faults.py). Reset() also
    # clears the requested minimum step, so that is set after it.
    integrator.Reset()
    integrator.set_requested_minimum_step_size(MINIMUM_STEP if mode == "sample" else 0.0)
    integrator.set_throw_on_minimum_step_size_violation(True)
    wall0 = time.perf_counter()
    try:
        simulator.Initialize()
        # One period past the end, so that the controller's values at t_N are logged too
        # (a logger at t_k records the held values from before the update at t_k).
        status = advance_with_changes(loop, simulator, (N + 1.5) * T)
    except ConfigError as exc:
        # A non-finite measured state: the plant's state blew up within one period.
        _raise_if_state_not_finite(loop, context, exc)
        raise
    except RuntimeError as exc:  # the integrator gave up before a check saw it
        _raise_if_state_not_finite(loop, context, exc)
        if mode == "off":
            raise
        guard.raise_integrator_failure(exc, context)
    guard.raise_if_diverged()
    if status.reason() == status.ReturnReason.kReachedTerminationCondition:
        found = parse_divergence(status.return_time(), status.message())
        if found is not None:
            raise found
    wall = time.perf_counter() - wall0
    result = _collect(loop, context, N)
    params = loop.controller.get_params(context)
    if true_f:
        ad = loop.loggers["desired_acceleration"].FindLog(context).data().T[: N + 1]
        result.f = compute_true_f(loop, result, ad, params)
    result.metrics = compute_metrics(
        result.t,
        result.q,
        result.qd,
        result.tau,
        f=result.f,
        f_hat=result.f_hat if loop.controller.USES_NETWORK else None,
    )
    result.metrics.update(weight_norm_metrics(result.w_norm))
    result.metrics.update(
        controller=loop.kind,
        scenario=scenario.name,
        wall_time_s=wall,
        realtime_factor=N * T / wall,
        control_step=loop.controller.step,
    )
    result.weights = loop.controller.get_weights(context)
    result.adaptive_gain = loop.controller.get_adaptive_gain(context)
    return result


def _raise_if_state_not_finite(loop, context, error):
    """Raises SimulationDiverged when the plant's state in ``context`` is not finite (the
    cause of ``error``, a non-finite controller input or an integrator failure)."""
    state = loop.plant.get_state_output_port().Eval(loop.plant.GetMyContextFromRoot(context))
    n = loop.num_joints
    found = first_violation(state[:n], state[n:], np.zeros(n))
    if found is not None and not np.all(np.isfinite(state)):
        raise SimulationDiverged(context.get_time(), *found) from None


def advance_with_changes(loop, simulator, end_time):
    """``simulator.AdvanceTo(end_time)``, in segments at the scenario's scheduled plant
    changes: at ``plant.payload_change.time`` the moving bodies' masses are set in the
    plant's context (THEORY.md section 13). Without a change it is one ``AdvanceTo``.

    A segment that ends early (a divergence check returned ReachedTermination) ends the
    run there; :func:`run_loop` reports it.

    Args:
        loop: the ClosedLoop being run.
        simulator: its Simulator, initialized.
        end_time: the time to advance to (s).

    Returns:
        The SimulatorStatus of the last AdvanceTo.
    """
    change = loop.scenario.plant.payload_change
    if change is not None and float(change.time) < end_time:
        status = simulator.AdvanceTo(float(change.time))
        context = simulator.get_mutable_context()
        if context.get_time() < float(change.time):
            return status
        apply_masses(loop.plant, loop.plant.GetMyMutableContextFromRoot(context), change.masses)
    return simulator.AdvanceTo(end_time)


def _collect(loop, context, N):
    n = loop.num_joints
    logs = {k: lg.FindLog(context) for k, lg in loop.loggers.items()}
    data = {k: log.data().T for k, log in logs.items()}
    state = data["state"][: N + 1]
    desired = data["desired_state"][: N + 1]
    # A logger at t_(k+1) holds what the controller computed at t_k: rows 1..N+1.
    tau = data["tau"][1 : N + 2]
    diag = data["diagnostics"][1 : N + 2]
    return SimulationResult(
        t=logs["state"].sample_times()[: N + 1].copy(),
        q=state[:, :n].copy(),
        v=state[:, n:].copy(),
        qd=desired[:, :n].copy(),
        vd=desired[:, n:].copy(),
        tau=tau.copy(),
        s=diag[:, :n].copy(),
        f_hat=diag[:, n : 2 * n].copy(),
        xi=diag[:, 2 * n].copy(),
        w_norm=diag[:, 2 * n + 1 :].copy(),
        f=None,
        controller=loop.kind,
        scenario=loop.scenario.name,
    )


def run_checked(loop, simulator=None, **kwargs):
    """:func:`run_loop`, with a Drake error that a scenario field causes (one the checks up
    front did not foresee) raised as a ConfigError naming that field
    (:func:`~afsnc_drake.config.run_checks.map_run_error`) instead of a traceback.

    Args:
        loop: a built ClosedLoop.
        simulator: optionally a Simulator of ``loop.diagram`` to reuse.
        **kwargs: as for :func:`run_loop`.
    """
    try:
        return run_loop(loop, simulator, **kwargs)
    except RuntimeError as exc:
        mapped = map_run_error(exc, loop)
        if mapped is None:
            raise
        raise mapped from None


def simulate(scenario=None, controller="afsnc", step="auto"):
    """Builds the closed loop of ``scenario`` with one controller, runs it and returns
    the :class:`SimulationResult`.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` (or a
            :class:`~afsnc_drake.config.resolved.ResolvedScenario`), a preset name or a YAML
            path (None: the paper scenario).
        controller: ``smc``, ``nnsmc``, ``nnsmac`` or ``afsnc``.
        step: the controller's control step (see :func:`add_closed_loop`).
    """
    from afsnc_drake.config.scenario import load_scenario

    if scenario is None or isinstance(scenario, str):
        scenario = load_scenario(scenario or "paper")
    loop = build_closed_loop(scenario, controller, step)
    return run_checked(loop)


def linearize(system, context, **kwargs):
    """Drake's ``Linearize`` (pydrake.systems.primitives), after checking what would end
    the process inside Drake: it linearizes a system whose context is stateless, has only
    continuous state, or is a difference-equation system (one discrete state group and
    one periodic update, as each controller is). A sampled-data loop (a continuous plant
    with a discrete controller) is none of these: linearize its parts.

    Args:
        system: the System (e.g. a controller, or a plant).
        context: its context at the operating point (inputs fixed).
        **kwargs: passed to ``Linearize`` (``input_port_index``, ``output_port_index``,
            ``equilibrium_check_tolerance``).

    Returns:
        The LinearSystem.

    Raises:
        ConfigError: the system is of a kind ``Linearize`` cannot take.
    """
    from pydrake.systems.primitives import Linearize

    if not (
        context.is_stateless()
        or context.has_only_continuous_state()
        or system.IsDifferenceEquationSystem()[0]
    ):
        raise ConfigError(
            "system",
            f"{system.get_name() or type(system).__name__} has continuous and discrete state "
            "(or several discrete groups or events): Drake's Linearize takes a continuous or a "
            "difference-equation system; linearize the plant and the controller separately",
        )
    return Linearize(system, context, **kwargs)
