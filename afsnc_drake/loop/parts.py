"""What the direct and the LCM closed loops (and the nodes of the real-robot path) share:
the :class:`ClosedLoop` handles, the arm parsed once and the scenario resolved against it
(:func:`add_resolved_arm`), the controller with the actuator's torque limit
(:func:`add_controller`, its gains :func:`controller_params`), the loggers
(:func:`add_loop_loggers`) and the number of samples of a run (:func:`num_samples`).
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, DiagramBuilder, System
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from afsnc_drake.config.params import ControllerParams, with_actuator_limit, with_known_delay
from afsnc_drake.config.resolve import resolve_timing
from afsnc_drake.config.resolved import ResolvedScenario
from afsnc_drake.config.scenario import PlantConfig, Scenario
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.model.nominal import make_nominal_plant
from afsnc_drake.model.plant import add_arm
from afsnc_drake.model.resolve import resolve_against
from afsnc_drake.systems.controllers import make_controller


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
            (:func:`~afsnc_drake.loop.assembly.compute_true_f`).
        random_sources: (RandomSource, seed) pairs to seed in each new context.
        scenario: the Scenario it was built from.
        kind: the controller kind.
        f_model: the model f(x) is computed from after a run: the loop's own ``plant``
            in a context of its own, built on first use
            (:func:`~afsnc_drake.model.true_dynamics.make_model`).
        resolved: the :class:`~afsnc_drake.config.resolved.ResolvedScenario` the loop was
            built from (q(0), v(0) and the mass overrides of
            :func:`~afsnc_drake.loop.assembly.set_initial_conditions` come from it).
    """

    diagram: typing.Any  # a Diagram, None until built (Any: it is used as one once built)
    plant: MultibodyPlant
    scene_graph: object
    # (Any: a controller of afsnc_drake.systems.controllers, a LeafSystem with methods of
    # its own, which that module does not type yet)
    controller: typing.Any
    reference: object
    disturbance: object
    loggers: dict
    random_sources: list
    scenario: Scenario
    kind: str
    f_model: typing.Optional[tuple[MultibodyPlant, Context, np.ndarray, np.ndarray]] = None
    resolved: typing.Optional[ResolvedScenario] = None

    @property
    def num_joints(self) -> int:
        """n, the arm's number of joints."""
        return self.plant.num_velocities()

    @property
    def plant_section(self) -> PlantConfig:
        """The ``plant`` section the loop was built from: the resolved one (its payload
        change checked against the model) when there is one, else the scenario's."""
        return self.resolved.plant if self.resolved is not None else self.scenario.plant


def add_resolved_arm(
    builder: DiagramBuilder, scenario: Scenario
) -> tuple[MultibodyPlant, object, ResolvedScenario]:
    """Adds the arm of ``scenario`` to ``builder`` (the model parsed once, into the
    diagram's own plant), resolves the scenario against that plant before anything else is
    added, and makes q(0) the plant's default positions (SetDefaultContext and
    SetRandomContext keep it).

    Args:
        builder: a DiagramBuilder.
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario` whose fields that need no
            model have been checked (:func:`~afsnc_drake.config.resolve.check_unmodelled`).

    Returns:
        (plant, scene_graph, resolved): the finalized MultibodyPlant, its SceneGraph and the
        :class:`~afsnc_drake.config.resolved.ResolvedScenario`.

    Raises:
        ConfigError: any bad field of ``scenario``, naming it. Only the plant (and its
            SceneGraph) has been added to ``builder`` then.
    """
    plant, scene_graph = add_arm(builder, scenario.plant, float(scenario.plant.time_step))
    resolved = resolve_against(scenario, plant)
    # (Any: pydrake's stubs spell arrays as ndarray[float64[m, 1]], which numpy's do not match)
    q0: typing.Any = np.array(resolved.initial_state.q, dtype=float)
    plant.SetDefaultPositions(q0)
    return plant, scene_graph, resolved


def controller_params(
    controllers: object, kind: str, actuator_limit: npt.ArrayLike | None, known_delay: int = 0
) -> ControllerParams:
    """The gains of controller ``kind`` (in the ``controllers`` section) as its loop uses
    them: a controller without a torque limit of its own gets the actuator's
    (``faults.torque_limit``; THEORY.md section 10,
    :func:`~afsnc_drake.config.params.with_actuator_limit`), and one that leaves
    ``delay_compensation`` to the loop (None) the loop's ``known_delay``
    (:func:`~afsnc_drake.config.params.with_known_delay`)."""
    params = with_actuator_limit(getattr(controllers, kind), actuator_limit)
    return with_known_delay(params, known_delay)


def add_controller(
    builder: DiagramBuilder,
    kind: str,
    controllers: object,
    actuator_limit: npt.ArrayLike | None,
    num_joints: int,
    control_period: float,
    step: str = "auto",
    plant_config: typing.Any = None,
    known_delay: int = 0,
) -> typing.Any:  # the controller (Any: as ClosedLoop.controller)
    """Adds the controller of a closed loop to ``builder``, named ``kind``: a controller
    without a torque limit of its own respects the actuator's (THEORY.md section 10,
    :func:`controller_params`). The direct loop, the LCM loop and the controller node all
    add theirs here, and a sweep gives each run's gains the same limit.

    Args:
        builder: a DiagramBuilder.
        kind: a registered controller kind (:mod:`afsnc_drake.core.kinds`).
        controllers: the scenario's ``controllers`` section (its ``kind`` field is used).
        actuator_limit: ``faults.torque_limit`` (per-joint, N m), or None.
        num_joints: n.
        control_period: T (s).
        step: the controller's control step (:mod:`afsnc_drake.core.kernel`).
        plant_config: the scenario's ``plant`` section: a model-based kind's nominal model
            is its ``model`` as written under its ``gravity`` (THEORY.md section 15),
            unless the kind's ``nominal_model`` names another file. None: only
            ``nominal_model``.
        known_delay: the samples of actuation delay the loop's interface is known to have
            (:data:`~afsnc_drake.config.scenario.INTERFACE_DELAY`): the controller's
            ``delay_compensation`` when the scenario leaves it out.

    Returns:
        The controller LeafSystem, in ``builder``.
    """
    params = controller_params(controllers, kind, actuator_limit, known_delay)
    extra = {}  # (the sliding-mode kinds' call is the same as before the model-based ones)
    if get_kind(kind).family == "model_based" and plant_config is not None:
        field = f"controllers.{kind}.nominal_model"
        model = params.nominal_model
        if model is None:
            model, field = plant_config.model, "plant.model"
        extra["nominal_plant"] = make_nominal_plant(model, plant_config.gravity, field)
    return builder.AddNamedSystem(
        kind, make_controller(kind, num_joints, params, control_period, step, **extra)
    )


def add_loop_loggers(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    reference: System,
    ctrl_state: System,
    period: float,
) -> dict[str, VectorLogSink]:
    """The loggers of a closed loop, sampled at the control period: the plant's state, the
    reference, the commanded torque and the controller's diagnostics [s, f_hat, xi, weight
    norms] (the outputs 0 and 1 of
    :func:`~afsnc_drake.systems.controller_state.split_controller_state`), and qd_ddot.
    f(x) of eq. (15) is computed after the run from these logs
    (:func:`~afsnc_drake.loop.assembly.compute_true_f`): as a Python system in the loop it
    cost more than the controller.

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


def num_samples(scenario: typing.Union[Scenario, ResolvedScenario]) -> int:
    """Number of control intervals N = duration / T, validated (the duration must be a
    whole number of periods: :func:`~afsnc_drake.config.resolve.resolve_timing`)."""
    if isinstance(scenario, ResolvedScenario):
        return scenario.num_samples
    return resolve_timing(scenario)[3]
