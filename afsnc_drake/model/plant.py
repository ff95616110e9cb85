"""The simulated arm: a MultibodyPlant loaded from URDF (THEORY.md section 1), and the
external generalized force of eq. (1), ``-(lambda_d + F(v))``."""

import contextlib
import dataclasses
import logging
import typing
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import numpy.typing as npt
from pydrake.geometry import SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, ModelInstanceIndex, RigidBody
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiagramBuilder,
    LeafSystem,
    OutputPort,
    System,
)
from pydrake.systems.primitives import Gain

from afsnc_drake.config import checks
from afsnc_drake.config.constraints import check_fields
from afsnc_drake.config.resolve import body_masses, resolve_friction
from afsnc_drake.config.scenario import resolve_model_path
from afsnc_drake.errors import ConfigError


@contextlib.contextmanager
def _drake_warnings() -> Iterator[list[logging.LogRecord]]:
    """Collects what Drake logs while the block runs (instead of printing it), so that a
    parser warning becomes an error naming the field rather than an extra stderr line."""
    logger = logging.getLogger("drake")
    records: list[logging.LogRecord] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record)

    handler = _Collect(level=logging.WARNING)
    saved = logger.handlers[:], logger.propagate
    logger.handlers[:] = [handler]
    logger.propagate = False
    try:
        yield records
    finally:
        logger.handlers[:], logger.propagate = saved


def _first_line(text: object, limit: int = 200) -> str:
    lines = [line.strip() for line in str(text).splitlines() if line.strip()]
    line = lines[0] if lines else ""
    return line if len(line) <= limit else line[:limit] + "..."


def load_arm_into(
    plant: MultibodyPlant,
    model: typing.Any,
    field: str = "plant.model",
    model_name_prefix: str = "",
) -> list[ModelInstanceIndex]:
    """Parses the URDF ``model`` into an unfinalized ``plant`` (``model_name_prefix``: a
    scope for the model's names, e.g. ``left``, so that the same URDF can be loaded
    twice).

    A warning of Drake's parser is an error here: each one means that Drake changed or
    ignored part of the model (a negative mass replaced, an inertia that is not physical
    replaced, joint friction ignored, ...), so the simulated arm would not be the one
    the file describes.

    Raises:
        ConfigError: ``plant.model`` is missing, not a model Drake can parse, or one Drake
            parses only with a warning.
    """
    path = resolve_model_path(model)
    name = Path(path).name
    with _drake_warnings() as warnings:
        try:
            # (Any: the stub's AddModels wants a PathLike; Drake's takes a str as well)
            parser: typing.Any = Parser(plant, model_name_prefix)
            instances = parser.AddModels(path)
        except Exception as exc:
            raise ConfigError(field, f"could not parse {name}: {_first_line(exc)}") from None
    if warnings:
        text = warnings[0].getMessage().replace(path, name)
        raise ConfigError(
            field,
            f"Drake parses {name} only with a warning (it would simulate another model): "
            f"{_first_line(text)}",
        )
    return instances


def check_fully_actuated(plant: MultibodyPlant, field: str = "plant.model") -> np.ndarray:
    """Checks that every joint is a 1-dof joint with exactly one actuator.

    Returns:
        The (n, n) actuation matrix B (a permutation) mapping actuation to
        generalized force.

    Raises:
        ConfigError: the model is not fully actuated.
    """
    nq, nv, nu = plant.num_positions(), plant.num_velocities(), plant.num_actuators()
    if nv == 0:
        raise ConfigError(field, "the model has no moving joints")
    if nq != nv or nu != nv:
        raise ConfigError(
            field,
            f"must be fully actuated with 1-dof joints: it has "
            f"{nq} positions, {nv} velocities and {nu} actuators",
        )
    # (Any: pydrake's stubs spell their arrays in a form numpy's types do not match)
    B: typing.Any = plant.MakeActuationMatrix()
    if not np.array_equal(
        np.sort(B, axis=0), np.vstack([np.zeros((nv - 1, nv)), np.ones((1, nv))])
    ) or not np.array_equal(B.sum(axis=1), np.ones(nv)):
        raise ConfigError(field, "must have exactly one actuator on each joint")
    return B


def configure_plant(plant: MultibodyPlant, plant_config: typing.Any) -> None:
    """Sets gravity (before or after Finalize)."""
    g = check_fields(plant_config, "plant", names=("gravity",))["gravity"]  # its constraint
    # (Any: the stub wants an ndarray; Drake takes a list as well)
    gravity: typing.Any = plant.mutable_gravity_field()
    gravity.set_gravity_vector([0.0, 0.0, -g])


def moving_bodies(plant: MultibodyPlant) -> list[RigidBody]:
    """The bodies that are not welded to the world, in model order."""
    anchored = {plant.world_body().index()}
    # Bodies welded (directly or through welds) to the world do not move.
    for body in plant.GetBodiesWeldedTo(plant.world_body()):
        anchored.add(body.index())
    bodies = []
    for instance in range(plant.num_model_instances()):
        for index in plant.GetBodyIndices(ModelInstanceIndex(instance)):
            if index not in anchored:
                bodies.append(plant.get_body(index))
    return bodies


def apply_masses(
    plant: MultibodyPlant, plant_context: Context, masses: typing.Optional[npt.ArrayLike]
) -> None:
    """Overrides the mass of each moving body in ``plant_context`` (``plant.masses``).

    Raises:
        ConfigError: wrong number of masses or a mass that is not finite and > 0.
    """
    if masses is None:
        return
    bodies = moving_bodies(plant)
    arr = body_masses(masses, [b.name() for b in bodies], "plant.masses")
    for body, m in zip(bodies, arr):
        body.SetMass(plant_context, float(m))


@dataclasses.dataclass(frozen=True)
class ModelFacts:
    """What the resolve pass needs to know about a parsed model (arrays per joint, in the
    order of the generalized velocities).

    Attributes:
        path: the model file (absolute).
        num_joints: n.
        joint_names: the actuated joints.
        body_names: the moving bodies (``plant.masses`` lists one mass per body).
        masses: the bodies' masses in the file.
        position_lower: lower position limits (rad; -inf for none).
        position_upper: upper position limits (rad; inf for none).
        velocity_limit: velocity limits (rad/s; inf for none).
        effort_limit: the actuators' effort limits (N m; inf for none), where Drake
            clamps the actuation silently.
        num_constraints: constraints of the model (a URDF ``<mimic>`` becomes one).
    """

    path: str
    num_joints: int
    joint_names: tuple
    body_names: tuple
    masses: np.ndarray
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray
    num_constraints: int

    @property
    def name(self) -> str:
        """The model file's name."""
        return Path(self.path).name


def model_facts(plant: MultibodyPlant, path: typing.Any) -> ModelFacts:
    """The :class:`ModelFacts` of a finalized, fully actuated ``plant``.

    Args:
        plant: the MultibodyPlant.
        path: the model file it was parsed from.
    """
    n = plant.num_velocities()
    names = [""] * n
    lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
    vmax, effort = np.full(n, np.inf), np.full(n, np.inf)
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(JointActuatorIndex(i))
        joint = actuator.joint()
        k = joint.velocity_start()
        names[k] = joint.name()
        lower[k] = joint.position_lower_limits()[0]
        upper[k] = joint.position_upper_limits()[0]
        vmax[k] = min(-joint.velocity_lower_limits()[0], joint.velocity_upper_limits()[0])
        effort[k] = actuator.effort_limit()
    bodies = moving_bodies(plant)
    return ModelFacts(
        path=str(path),
        num_joints=n,
        joint_names=tuple(names),
        body_names=tuple(b.name() for b in bodies),
        masses=checks.frozen([b.default_mass() for b in bodies]),
        position_lower=checks.frozen(lower),
        position_upper=checks.frozen(upper),
        velocity_limit=checks.frozen(vmax),
        effort_limit=checks.frozen(effort),
        num_constraints=int(plant.num_constraints()),
    )


def _finish(plant: MultibodyPlant, plant_config: typing.Any, field: str = "plant.model") -> None:
    configure_plant(plant, plant_config)
    try:
        plant.Finalize()
    except Exception as exc:
        raise ConfigError(field, f"Drake cannot finalize the model: {_first_line(exc)}") from None
    check_fully_actuated(plant, field)


def make_plant(plant_config: typing.Any, time_step: float = 0.0) -> MultibodyPlant:
    """A finalized standalone MultibodyPlant of the arm (no SceneGraph), e.g. as a model
    for computing f(x) or inverse dynamics.

    Args:
        plant_config: :class:`~afsnc_drake.config.scenario.PlantConfig` (raw or resolved).
        time_step: 0 for a continuous plant.
    """
    plant = MultibodyPlant(time_step)
    load_arm_into(plant, plant_config.model)
    _finish(plant, plant_config)
    return plant


def add_arm_model(
    plant: MultibodyPlant, plant_config: typing.Any, model_name_prefix: str = ""
) -> ModelInstanceIndex:
    """Adds the arm of ``plant_config`` to an existing, unfinalized ``plant`` (one that
    holds other robots or objects too) as a model instance, and sets the plant's gravity
    from ``plant_config``. Finalize the plant yourself, then wire a controller to
    ``plant.get_state_output_port(instance)`` and
    ``plant.get_actuation_input_port(instance)``; :func:`check_fully_actuated_instance`
    checks the instance once the plant is finalized.

    Args:
        plant: an unfinalized MultibodyPlant.
        plant_config: :class:`~afsnc_drake.config.scenario.PlantConfig` (its model and gravity).
        model_name_prefix: a scope for the arm's names.

    Returns:
        The arm's ModelInstanceIndex.

    Raises:
        ConfigError: the model cannot be parsed or holds more than one model.
    """
    instances = load_arm_into(plant, plant_config.model, model_name_prefix=model_name_prefix)
    if len(instances) != 1:
        raise ConfigError("plant.model", f"must hold one model, holds {len(instances)}")
    configure_plant(plant, plant_config)
    return instances[0]


def check_fully_actuated_instance(
    plant: MultibodyPlant, instance: ModelInstanceIndex, field: str = "plant.model"
) -> int:
    """Checks that a model instance of a finalized ``plant`` is a fully actuated arm:
    its joints are 1-dof joints with one actuator each.

    Args:
        plant: a finalized MultibodyPlant.
        instance: the arm's ModelInstanceIndex.
        field: the field named in errors.

    Returns:
        n, the arm's number of joints.

    Raises:
        ConfigError: the instance is not a fully actuated arm.
    """
    nq, nv = plant.num_positions(instance), plant.num_velocities(instance)
    nu = plant.num_actuated_dofs(instance)
    if nv == 0 or nq != nv or nu != nv:
        raise ConfigError(
            field,
            f"model instance {plant.GetModelInstanceName(instance)!r} must be fully actuated "
            f"with 1-dof joints: it has {nq} positions, {nv} velocities and {nu} actuated "
            "degrees of freedom",
        )
    return nv


def add_arm(
    builder: DiagramBuilder, plant_config: typing.Any, time_step: float = 0.0
) -> tuple[MultibodyPlant, SceneGraph]:
    """Adds the arm (with a SceneGraph for visualization) to ``builder``.

    Args:
        builder: a DiagramBuilder.
        plant_config: :class:`~afsnc_drake.config.scenario.PlantConfig` (raw or resolved).
        time_step: 0 (default) for the continuous plant of THEORY.md section 1.

    Returns:
        (plant, scene_graph), the plant finalized and checked to be fully actuated.
    """
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    plant.set_name("plant")
    load_arm_into(plant, plant_config.model)
    _finish(plant, plant_config)
    return plant, scene_graph


#: Most evaluations of the friction force per simulated second (plus a start allowance of
#: :data:`FRICTION_EVALUATION_ALLOWANCE`): a joint that sticks under Coulomb friction makes
#: sgn(v) switch at every integrator step, and the error control then crawls (20 N m on
#: the paper arm: about 1e6 evaluations per simulated second, 30-60 times slower than real
#: time; 1000 N m: 2e8, a run that never ends). Above this rate the run stops with an
#: error naming the friction field instead of running for hours.
MAX_FRICTION_EVALUATIONS_PER_SECOND = 2_000_000
#: Evaluations allowed before the rate is checked.
FRICTION_EVALUATION_ALLOWANCE = 100_000


class ExternalForce(LeafSystem):
    """Generalized force ``-(lambda_d + Fv v + Fc sgn(v))`` for the plant's
    ``applied_generalized_force`` input: the disturbance and friction of eq. (1).

    It also bounds the work of the integrator: more than
    :data:`MAX_FRICTION_EVALUATIONS_PER_SECOND` evaluations per simulated second (a joint
    sticking under Coulomb friction on a continuous plant) stops the run with a
    ConfigError naming the friction field.

    Ports:
        inputs: ``disturbance`` lambda_d (n), ``state`` [q, v] (2n).
        output: ``generalized_force`` (n).

    Args:
        num_joints: n.
        viscous_friction: Fv, scalar or n values (>= 0).
        coulomb_friction: Fc, scalar or n values (>= 0).
    """

    def __init__(
        self, num_joints: int, viscous_friction: npt.ArrayLike, coulomb_friction: npt.ArrayLike
    ) -> None:
        LeafSystem.__init__(self)
        n = num_joints
        self._fv = checks.per_joint(viscous_friction, n, "plant.viscous_friction", low=0.0)
        self._fc = checks.per_joint(coulomb_friction, n, "plant.coulomb_friction", low=0.0)
        self._n = n
        self._evaluations = 0
        self._field = "plant.coulomb_friction" if self._fc.any() else "plant.viscous_friction"
        self.DeclareVectorInputPort("disturbance", n)
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorOutputPort("generalized_force", n, self._calc)
        self._last_check = 0.0

    def _calc(self, context: Context, output: BasicVector) -> None:
        self._evaluations += 1
        if self._evaluations % 4096 == 0:
            self._check_rate(context.get_time())
        # (Any: the stubs' Eval returns object)
        state: typing.Any = self.get_input_port(1).Eval(context)
        v = state[self._n :]
        lam: typing.Any = self.get_input_port(0).Eval(context)
        output.SetFromVector(-(lam + self._fv * v + self._fc * np.sign(v)))

    def _check_rate(self, t: float) -> None:
        if t < self._last_check:  # a new run (the time went back)
            self._evaluations = 0
        self._last_check = t
        allowed = FRICTION_EVALUATION_ALLOWANCE + MAX_FRICTION_EVALUATIONS_PER_SECOND * t
        if self._evaluations > allowed:
            raise ConfigError(
                self._field,
                f"the integrator stalled at t = {t:.4f} s ({self._evaluations} friction "
                f"evaluations; a joint that sticks makes sgn(v) switch at every step): lower "
                "the friction, or use a discrete plant (plant.time_step, e.g. 0.001 s), "
                "which applies friction once per step",
            )


def add_external_force(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    disturbance_port: OutputPort,
    plant_config: typing.Any,
) -> System:
    """Connects ``-(lambda_d + F(v))`` to the plant's applied generalized force.

    Without friction (the default) this is a C++ Gain(-1), so no Python runs in the
    integrator's derivative evaluations.

    Args:
        builder: a DiagramBuilder.
        plant: the arm's MultibodyPlant.
        disturbance_port: the output port of lambda_d (n).
        plant_config: a :class:`~afsnc_drake.config.scenario.PlantConfig` (raw or
            resolved; its friction checked here by the fields' constraints).
    """
    n = plant.num_velocities()
    fv, fc = resolve_friction(plant_config, n)
    if not fv.any() and not fc.any():
        neg = builder.AddNamedSystem("external_force", Gain(-1.0, n))
        builder.Connect(disturbance_port, neg.get_input_port())
    else:
        neg = builder.AddNamedSystem("external_force", ExternalForce(n, fv, fc))
        builder.Connect(disturbance_port, neg.get_input_port(0))
        builder.Connect(plant.get_state_output_port(), neg.get_input_port(1))
    builder.Connect(neg.get_output_port(), plant.get_applied_generalized_force_input_port())
    return neg
