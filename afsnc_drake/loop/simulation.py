"""Running a built closed loop: :func:`run_loop` (and :func:`run_checked`), its
:class:`SimulationResult`, ``simulate(scenario, controller=KIND)``, and
:func:`linearize`.
"""

import dataclasses
import os
import time
import typing

import numpy as np
from pydrake.systems.analysis import IntegratorBase, Simulator, SimulatorStatus
from pydrake.systems.framework import Context, System

from afsnc_drake.config.resolved import ResolvedScenario
from afsnc_drake.config.run_checks import map_run_error
from afsnc_drake.config.scenario import Scenario
from afsnc_drake.core.kinds import DEFAULT_KIND, get_kind
from afsnc_drake.core.limits import MINIMUM_STEP, first_violation
from afsnc_drake.core.metrics import compute_metrics, weight_norm_metrics
from afsnc_drake.errors import ConfigError, SimulationDiverged
from afsnc_drake.loop.assembly import build_closed_loop, compute_true_f, set_initial_conditions
from afsnc_drake.loop.parts import ClosedLoop, num_samples
from afsnc_drake.model.plant import apply_masses
from afsnc_drake.systems.controller_state import parse_divergence
from afsnc_drake.systems.monitor import DivergenceMonitor

#: Names of the logged signals and the arrays of log.npz (THEORY.md section 5).
LOG_KEYS = ("t", "q", "v", "qd", "vd", "tau", "s", "f_hat", "f", "xi", "w_norm")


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
        centers: the (b, 5 n) RBF centres the weights were learned on (``weights.npz``).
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
    w_norm: typing.Optional[np.ndarray] = None
    f: typing.Optional[np.ndarray] = None
    metrics: dict = dataclasses.field(default_factory=dict)
    weights: typing.Optional[np.ndarray] = None
    adaptive_gain: typing.Optional[float] = None
    centers: typing.Optional[np.ndarray] = None

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays of log.npz, by name."""
        return {k: getattr(self, k) for k in LOG_KEYS if getattr(self, k) is not None}

    def weights_file(self) -> typing.Optional[dict[str, np.ndarray]]:
        """The arrays of ``weights.npz`` (a warm start for ``initial_weights``): ``W``
        (b, n), ``xi``, ``kind`` and ``centers`` (b, 5 n); None without weights."""
        if self.weights is None:
            return None
        arrays = {
            "W": self.weights,
            "xi": np.array(self.adaptive_gain if self.adaptive_gain is not None else 0.0),
            "kind": np.array(self.controller),
        }
        if self.centers is not None:  # what a warm start checks its network against
            arrays["centers"] = self.centers
        return arrays

    def save(self, out_dir: typing.Union[str, "os.PathLike[str]"]) -> None:
        """Writes ``out_dir/log.npz``, ``out_dir/metrics.json`` and, for the network
        controllers, ``out_dir/weights.npz`` (all or none)."""
        from afsnc_drake.files.outputs import write_run

        has_network = get_kind(self.controller).uses_network
        weights = self.weights_file() if has_network else None
        write_run(out_dir, self.arrays(), self.metrics, weights)


#: Values of ``run_loop``'s ``monitor`` argument.
MONITOR_MODES = ("sample", "step", "off")


def _monitor_mode(monitor: typing.Union[str, bool, None]) -> str:
    if monitor is True:
        return "sample"
    if monitor is False or monitor is None:
        return "off"
    if monitor not in MONITOR_MODES:
        raise ConfigError(
            "monitor", f"must be one of {MONITOR_MODES} (or True/False), got {monitor!r}"
        )
    return monitor


def reset_context(loop: ClosedLoop, context: Context) -> None:
    """Puts the root ``context`` where a run of ``loop`` starts, keeping the controller's
    parameters (a caller's gains, set with ``controller.set_params(params, context)``):
    time 0, the diagram's default state and other parameters, the scenario's initial
    conditions, mass overrides and seeds, the controller's learned state from its
    parameters (its ``reset_learned_state``), and empty logs.

    Args:
        loop: a built :class:`~afsnc_drake.loop.parts.ClosedLoop`.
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


def run_loop(
    loop: ClosedLoop,
    simulator: typing.Optional[Simulator] = None,
    monitor: typing.Union[str, bool, None] = "sample",
    true_f: bool = True,
) -> SimulationResult:
    """Simulates a built :class:`~afsnc_drake.loop.parts.ClosedLoop` over its scenario and
    returns the :class:`SimulationResult` (metrics: all of THEORY.md section 5, see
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
            reset as above, its monitor replaced or cleared, its integrator reset keeping
            the user's settings: :func:`reset_integrator`).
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
    reset_integrator(simulator.get_mutable_integrator(), mode)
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
    # (cast: the metrics then take other values too, below)
    result.metrics = typing.cast(
        dict[str, typing.Any],
        compute_metrics(
            result.t,
            result.q,
            result.qd,
            result.tau,
            f=result.f,
            f_hat=result.f_hat if loop.controller.USES_NETWORK else None,
        ),
    )
    result.metrics.update(weight_norm_metrics(result.w_norm))
    result.metrics.update(
        controller=loop.kind,
        scenario=scenario.name,
        wall_time_s=wall,
        realtime_factor=N * T / wall,
        control_step=loop.controller.step,
    )
    safety = getattr(loop, "safety_report", None)  # (run with interface.supervisor)
    report = safety(context) if safety is not None else None
    if report is not None:
        result.metrics["safety_stop"] = report
    result.weights = loop.controller.get_weights(context)
    result.adaptive_gain = loop.controller.get_adaptive_gain(context)
    if loop.controller.USES_NETWORK and loop.resolved is not None:
        from afsnc_drake.core.rbf import rbf_centers

        p = loop.resolved.controllers[loop.kind]
        result.centers = rbf_centers(p.num_centers, p.c_span, 5 * result.q.shape[1])
    return result


def reset_integrator(integrator: IntegratorBase, monitor: str = "sample") -> None:
    """Resets a (reused) integrator for a new run, keeping what its user configured.

    A reused integrator keeps its step-size estimate and statistics from the last run, so
    it is reset (a rerun is then bit-identical to a fresh Simulator,
    tests/unit/systems/test_faults.py).
    Drake's ``IntegratorBase.Reset`` also wipes the settings (fixed-step mode off, the
    maximum step NaN, the requested minimum step 0), so they are put back: the fixed-step
    mode, the maximum step, the target accuracy and the initial step target stay as the
    user set them. Two settings are the run's: the requested minimum step is at least
    :data:`~afsnc_drake.core.limits.MINIMUM_STEP` with ``monitor="sample"`` (a smaller
    step is reported as a divergence; a larger one the user asked for is kept), and the
    integrator throws on a minimum-step violation (so that it is seen).

    Args:
        integrator: the Simulator's integrator.
        monitor: ``run_loop``'s monitor mode (``"sample"``, ``"step"`` or ``"off"``).
    """
    fixed = integrator.get_fixed_step_mode()
    max_step = integrator.get_maximum_step_size()
    accuracy = integrator.get_target_accuracy()
    initial = integrator.get_initial_step_size_target()
    min_step = integrator.get_requested_minimum_step_size()
    if min_step == MINIMUM_STEP:  # set by an earlier run here, not by the user
        min_step = 0.0
    integrator.Reset()
    if np.isfinite(max_step):
        integrator.set_maximum_step_size(max_step)
    if np.isfinite(accuracy):
        integrator.set_target_accuracy(accuracy)
    if np.isfinite(initial):
        integrator.request_initial_step_size_target(initial)
    integrator.set_fixed_step_mode(fixed)
    floor = MINIMUM_STEP if monitor == "sample" else 0.0
    integrator.set_requested_minimum_step_size(max(floor, min_step))
    integrator.set_throw_on_minimum_step_size_violation(True)


def _raise_if_state_not_finite(loop: ClosedLoop, context: Context, error: BaseException) -> None:
    """Raises SimulationDiverged when the plant's state in ``context`` is not finite (the
    cause of ``error``, a non-finite controller input or an integrator failure)."""
    # (Any: the stubs' Eval returns object)
    state: typing.Any = loop.plant.get_state_output_port().Eval(
        loop.plant.GetMyContextFromRoot(context)
    )
    n = loop.num_joints
    found = first_violation(state[:n], state[n:], np.zeros(n))
    if found is not None and not np.all(np.isfinite(state)):
        raise SimulationDiverged(context.get_time(), *found) from None


def advance_with_changes(
    loop: ClosedLoop, simulator: Simulator, end_time: float
) -> SimulatorStatus:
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
    change = loop.plant_section.payload_change
    if change is not None and float(change.time) < end_time:
        status = simulator.AdvanceTo(float(change.time))
        context = simulator.get_mutable_context()
        if context.get_time() < float(change.time):
            return status
        apply_masses(loop.plant, loop.plant.GetMyMutableContextFromRoot(context), change.masses)
    return simulator.AdvanceTo(end_time)


def _collect(loop: ClosedLoop, context: Context, N: int) -> SimulationResult:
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


def run_checked(
    loop: ClosedLoop, simulator: typing.Optional[Simulator] = None, **kwargs: typing.Any
) -> SimulationResult:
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


def simulate(
    scenario: typing.Union[Scenario, ResolvedScenario, str, None] = None,
    controller: str = DEFAULT_KIND,
    step: str = "auto",
) -> SimulationResult:
    """Builds the closed loop of ``scenario`` with one controller, runs it and returns
    the :class:`SimulationResult`.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` (or a
            :class:`~afsnc_drake.config.resolved.ResolvedScenario`), a preset name or a YAML
            path (None: the paper scenario).
        controller: a registered kind (:mod:`afsnc_drake.core.kinds`; default the
            paper's AFSNC).
        step: the controller's control step (see
            :func:`~afsnc_drake.loop.assembly.add_closed_loop`).
    """
    from afsnc_drake.config.scenario import load_scenario

    if scenario is None or isinstance(scenario, str):
        scenario = load_scenario(scenario or "paper")
    loop = build_closed_loop(scenario, controller, step)
    return run_checked(loop)


def linearize(system: System, context: Context, **kwargs: typing.Any) -> typing.Any:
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
