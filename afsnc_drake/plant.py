"""The simulated arm: a MultibodyPlant loaded from URDF (THEORY.md section 1), and the
external generalized force of eq. (1), ``-(lambda_d + F(v))``."""

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import Gain

from .errors import ConfigError
from .params import per_joint
from .scenario import resolve_model_path


def load_arm_into(plant, model, model_name_prefix=""):
    """Parses the URDF ``model`` into an unfinalized ``plant``.

    Args:
        plant: an unfinalized MultibodyPlant (it may hold other models).
        model: the URDF path.
        model_name_prefix: a scope for the model's names (e.g. ``left``), so that the
            same URDF can be loaded twice.

    Returns:
        The list of model instances added.

    Raises:
        ConfigError: ``plant.model`` is missing or not a URDF Drake can parse.
    """
    path = resolve_model_path(model)
    try:
        return Parser(plant, model_name_prefix).AddModels(path)
    except Exception as exc:
        raise ConfigError(
            "plant.model", f"could not parse {path}: {str(exc).splitlines()[0]}"
        ) from None


def check_fully_actuated(plant, field="plant.model"):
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
    B = plant.MakeActuationMatrix()
    if not np.array_equal(
        np.sort(B, axis=0), np.vstack([np.zeros((nv - 1, nv)), np.ones((1, nv))])
    ) or not np.array_equal(B.sum(axis=1), np.ones(nv)):
        raise ConfigError(field, "must have exactly one actuator on each joint")
    return B


def configure_plant(plant, plant_config):
    """Sets gravity (before or after Finalize)."""
    g = float(plant_config.gravity)
    if not np.isfinite(g) or g < 0:
        raise ConfigError("plant.gravity", f"must be a finite number >= 0, got {g}")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -g])


def moving_bodies(plant):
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


def apply_masses(plant, plant_context, masses):
    """Overrides the mass of each moving body in ``plant_context`` (``plant.masses``).

    Raises:
        ConfigError: wrong number of masses or a mass that is not finite and > 0.
    """
    if masses is None:
        return
    bodies = moving_bodies(plant)
    arr = np.asarray(masses, dtype=float)
    if arr.shape != (len(bodies),):
        raise ConfigError(
            "plant.masses",
            f"must list {len(bodies)} masses (one per moving "
            f"body: {', '.join(b.name() for b in bodies)}), got {arr.size}",
        )
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ConfigError("plant.masses", f"must be finite and > 0, got {arr.tolist()}")
    for body, m in zip(bodies, arr):
        body.SetMass(plant_context, float(m))


def make_plant(plant_config, time_step=0.0):
    """A finalized standalone MultibodyPlant of the arm (no SceneGraph), e.g. as a model
    for computing f(x) or inverse dynamics.

    Args:
        plant_config: :class:`~afsnc_drake.scenario.PlantConfig`.
        time_step: 0 for a continuous plant.
    """
    plant = MultibodyPlant(time_step)
    load_arm_into(plant, plant_config.model)
    configure_plant(plant, plant_config)
    plant.Finalize()
    check_fully_actuated(plant)
    return plant


def add_arm_model(plant, plant_config, model_name_prefix=""):
    """Adds the arm of ``plant_config`` to an existing, unfinalized ``plant`` (one that
    holds other robots or objects too) as a model instance, and sets the plant's gravity
    from ``plant_config``. Finalize the plant yourself, then wire a controller to
    ``plant.get_state_output_port(instance)`` and
    ``plant.get_actuation_input_port(instance)``; :func:`check_fully_actuated_instance`
    checks the instance once the plant is finalized.

    Args:
        plant: an unfinalized MultibodyPlant.
        plant_config: :class:`~afsnc_drake.scenario.PlantConfig` (its model and gravity).
        model_name_prefix: a scope for the arm's names.

    Returns:
        The arm's ModelInstanceIndex.

    Raises:
        ConfigError: the model cannot be parsed or holds more than one model.
    """
    instances = load_arm_into(plant, plant_config.model, model_name_prefix)
    if len(instances) != 1:
        raise ConfigError("plant.model", f"must hold one model, holds {len(instances)}")
    configure_plant(plant, plant_config)
    return instances[0]


def check_fully_actuated_instance(plant, instance, field="plant.model"):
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


def add_arm(builder, plant_config, time_step=0.0):
    """Adds the arm (with a SceneGraph for visualization) to ``builder``.

    Args:
        builder: a DiagramBuilder.
        plant_config: :class:`~afsnc_drake.scenario.PlantConfig`.
        time_step: 0 (default) for the continuous plant of THEORY.md section 1.

    Returns:
        (plant, scene_graph), the plant finalized and checked to be fully actuated.
    """
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    plant.set_name("plant")
    load_arm_into(plant, plant_config.model)
    configure_plant(plant, plant_config)
    plant.Finalize()
    check_fully_actuated(plant)
    return plant, scene_graph


class ExternalForce(LeafSystem):
    """Generalized force ``-(lambda_d + Fv v + Fc sgn(v))`` for the plant's
    ``applied_generalized_force`` input: the disturbance and friction of eq. (1).

    Ports:
        inputs: ``disturbance`` lambda_d (n), ``state`` [q, v] (2n).
        output: ``generalized_force`` (n).

    Args:
        num_joints: n.
        viscous_friction: Fv, scalar or n values (>= 0).
        coulomb_friction: Fc, scalar or n values (>= 0).
    """

    def __init__(self, num_joints, viscous_friction, coulomb_friction):
        LeafSystem.__init__(self)
        n = num_joints
        self._fv = per_joint(viscous_friction, n, "plant.viscous_friction", inclusive=True)
        self._fc = per_joint(coulomb_friction, n, "plant.coulomb_friction", inclusive=True)
        self._n = n
        self.DeclareVectorInputPort("disturbance", n)
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorOutputPort("generalized_force", n, self._calc)

    def _calc(self, context, output):
        v = self.get_input_port(1).Eval(context)[self._n :]
        lam = self.get_input_port(0).Eval(context)
        output.SetFromVector(-(lam + self._fv * v + self._fc * np.sign(v)))


def add_external_force(builder, plant, disturbance_port, plant_config):
    """Connects ``-(lambda_d + F(v))`` to the plant's applied generalized force.

    Without friction (the default) this is a C++ Gain(-1), so no Python runs in the
    integrator's derivative evaluations.
    """
    n = plant.num_velocities()
    fv = per_joint(plant_config.viscous_friction, n, "plant.viscous_friction", inclusive=True)
    fc = per_joint(plant_config.coulomb_friction, n, "plant.coulomb_friction", inclusive=True)
    if not fv.any() and not fc.any():
        neg = builder.AddNamedSystem("external_force", Gain(-1.0, n))
        builder.Connect(disturbance_port, neg.get_input_port())
    else:
        neg = builder.AddNamedSystem("external_force", ExternalForce(n, fv, fc))
        builder.Connect(disturbance_port, neg.get_input_port(0))
        builder.Connect(plant.get_state_output_port(), neg.get_input_port(1))
    builder.Connect(neg.get_output_port(), plant.get_applied_generalized_force_input_port())
    return neg
