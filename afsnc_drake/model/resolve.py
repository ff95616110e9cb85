"""The resolve pass (THEORY.md section 6): a scenario is checked once, against the model it
names, into a :class:`~afsnc_drake.config.resolved.ResolvedScenario` (frozen dataclasses of
read-only numpy arrays per joint, ints and the facts of the parsed model) that the builders
consume. Bad input gives one :class:`~afsnc_drake.errors.ConfigError` naming the field path
and what is accepted, never a traceback from deep inside Drake or numpy, a silent NaN, a
hang or a half-written file.

:func:`resolve_scenario` is called by :func:`afsnc_drake.loop.assembly.add_closed_loop` with the
diagram's own plant (the model is parsed once per run: into that plant, and validated
against it before anything else is added); :func:`validate_scenario` is the same on a
standalone plant. Both check all four controllers' parameters, not only the one about to
run, so a comparison fails before it runs anything. The checks of each section that need
no MultibodyPlant are in :mod:`afsnc_drake.config.resolve`; this module adds the model's.

What is checked beyond each field's own range (the numbers are the constants of this
module and of :mod:`afsnc_drake.config.resolve`):

- periods against each other and the duration: the duration is a whole number of control
  periods (at most :data:`~afsnc_drake.config.resolve.MAX_SAMPLES`, and logs of at most
  :data:`MAX_LOG_BYTES`); a discrete plant steps no slower than the controller samples and
  at most :data:`~afsnc_drake.config.resolve.MAX_EVENTS` times per run; a uniform
  disturbance is redrawn at most that many times and a sinusoidal one oscillates at most
  that many times per run; a fault starts, and a delayed torque arrives, within the run;
- the model itself: parsed by Drake without a warning (a negative mass or an inertia that
  is not physical is replaced by Drake, joint friction ignored), fully actuated, without
  constraints (a ``<mimic>`` joint), a mass matrix at q(0) whose smallest eigenvalue is at
  least :data:`MIN_INERTIA` (a link of zero mass driven by its own joint cannot be
  accelerated), a weight at q(0) within the divergence check's torque limit, friction
  the integrator can step through (:data:`MAX_DAMPING_RATE`,
  :data:`MAX_COULOMB_ACCELERATION`); q(0) and the reference within the URDF's position
  and velocity limits;
- ranges whose arithmetic would overflow or trip the divergence check by themselves: the
  reference's peak position, velocity and acceleration, the disturbance's peak, the
  uniform bounds, the sensor noise (at most
  :data:`~afsnc_drake.config.resolve.NOISE_SHARE` of the limits the noisy measurement is
  checked against).
"""

import dataclasses
import typing

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from afsnc_drake.config.resolve import (
    check_unmodelled,
    resolve_controllers,
    resolve_disturbance,
    resolve_faults,
    resolve_friction,
    resolve_interface,
    resolve_masses,
    resolve_payload_change,
    resolve_plant_fields,
    resolve_reference,
    resolve_timing,
)
from afsnc_drake.config.resolved import ResolvedScenario, resolve_initial_state
from afsnc_drake.config.scenario import PlantConfig, Scenario, check_joint_counts
from afsnc_drake.core.limits import TORQUE_LIMIT
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.plant import ModelFacts, apply_masses, make_plant, model_facts

#: Upper bound on the memory of a run's logs (bytes): about (7 n + 1) floats per sample
#: are logged, then copied into the result.
MAX_LOG_BYTES = 512 << 20
#: Smallest eigenvalue of the mass matrix at q(0) accepted (kg m^2): 1 g at 3 cm from its
#: axis. The smallest in the shipped models is the iiwa's bare flange, 2.8e-4 kg m^2.
MIN_INERTIA = 1e-6
#: Largest viscous damping rate Fv / I (1/s) on a continuous plant: a faster decay needs
#: integrator steps below 10 us (and a run of 10^5 steps per simulated second).
MAX_DAMPING_RATE = 1e5
#: Largest Coulomb friction per unit of effective inertia (rad/s^2) on a continuous plant:
#: on the paper arm the integrator's error control fails (steps below 1e-8 s) from about
#: 1.5e4 (measured), so half of that; between this and the friction's evaluation budget
#: (:data:`afsnc_drake.model.plant.MAX_FRICTION_EVALUATIONS_PER_SECOND`) a run stops there.
MAX_COULOMB_ACCELERATION = 5e3


# --- the model ------------------------------------------------------------------------------
def _check_model(plant: MultibodyPlant, facts: ModelFacts, rp: PlantConfig, q0: np.ndarray) -> None:
    """The dynamics of the model at q(0): no constraints, a mass matrix every joint can
    accelerate, a weight within the torque limit, damping the integrator can step."""
    if facts.num_constraints:
        raise ConfigError(
            "plant.model",
            f"{facts.name} has {facts.num_constraints} constraint(s) (a <mimic> joint or a "
            "coupler): every joint must be actuated on its own",
        )
    problem = _dynamics_problem(plant, rp.masses, q0, facts)
    if problem is not None:
        kind, message = problem
        field = "plant.model"
        if rp.masses is not None and _dynamics_problem(plant, None, q0, facts) is None:
            field = "plant.masses"  # the model passes without the overrides
        elif kind == "weight" and rp.gravity > 9.81:
            field = "plant.gravity"
        raise ConfigError(field, message)
    _check_friction(plant, facts, rp, q0)


# The private helpers take the plant as Any: pydrake's stubs spell the arrays its methods
# take and give in a form numpy's types do not match.
def _model_context(
    plant: typing.Any, masses: typing.Optional[np.ndarray], q0: np.ndarray
) -> Context:
    context = plant.CreateDefaultContext()
    if masses is not None:
        apply_masses(plant, context, masses)
    plant.SetPositions(context, q0)
    return context


def _dynamics_problem(
    plant: typing.Any, masses: typing.Optional[np.ndarray], q0: np.ndarray, facts: ModelFacts
) -> typing.Optional[tuple[str, str]]:
    """(kind, message) of the first problem of M(q0) and g(q0) with ``masses``, or None."""
    context = _model_context(plant, masses, q0)
    M = plant.CalcMassMatrix(context)
    gravity = -plant.CalcGravityGeneralizedForces(context)
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(gravity))):
        return "finite", f"{facts.name}: the mass matrix or the weight at q(0) is not finite"
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    if w[0] < MIN_INERTIA:
        k = int(np.argmax(np.abs(V[:, 0])))
        return "inertia", (
            f"{facts.name}: {facts.joint_names[k]} moves (almost) no inertia: the mass matrix "
            f"at q(0) has the eigenvalue {w[0]:.3g} kg m^2 (mostly joint {k + 1}); every joint "
            f"must move at least {MIN_INERTIA:g} kg m^2 (a link of zero mass, or of all its "
            "mass on its own axis, cannot be accelerated by a torque)"
        )
    k = int(np.argmax(np.abs(gravity)))
    if abs(gravity[k]) > TORQUE_LIMIT:
        return "weight", (
            f"the arm's weight alone needs {abs(gravity[k]):.3g} N m on {facts.joint_names[k]} "
            f"at q(0), beyond the divergence check's torque limit {TORQUE_LIMIT:g} N m"
        )
    return None


def _check_friction(plant: typing.Any, facts: ModelFacts, rp: PlantConfig, q0: np.ndarray) -> None:
    """Friction the integrator can step through: viscous damping decaying at most at
    :data:`MAX_DAMPING_RATE` (1 / the discrete step), Coulomb friction within the torque
    limit and, on a continuous plant, at most :data:`MAX_COULOMB_ACCELERATION` per unit of
    effective inertia (beyond it a sticking joint makes the error control want steps below
    the integrator's minimum)."""
    fv, fc = rp.viscous_friction, rp.coulomb_friction
    if not fv.any() and not fc.any():
        return
    M = plant.CalcMassMatrix(_model_context(plant, rp.masses, q0))
    inertia = 1.0 / np.diag(np.linalg.inv(M))
    continuous = rp.time_step == 0
    rate = fv / inertia
    cap = MAX_DAMPING_RATE if continuous else min(MAX_DAMPING_RATE, 1.0 / rp.time_step)
    k = int(np.argmax(rate))
    if rate[k] > cap:
        why = (
            "the continuous plant's integrator would need steps below 10 us"
            if continuous
            else "the discrete plant applies friction once per step"
        )
        raise ConfigError(
            "plant.viscous_friction",
            f"{fv[k]:g} N m s/rad on joint {k + 1} (effective inertia {inertia[k]:.3g} kg m^2) "
            f"decays at {rate[k]:.3g}/s, faster than {cap:g}/s ({why}): at most "
            f"{cap * inertia[k]:.3g} N m s/rad there",
        )
    k = int(np.argmax(fc))
    if fc[k] > TORQUE_LIMIT:
        raise ConfigError(
            "plant.coulomb_friction",
            f"{fc[k]:g} N m on joint {k + 1} is beyond the divergence check's torque limit "
            f"{TORQUE_LIMIT:g} N m",
        )
    accel = fc / inertia
    k = int(np.argmax(accel))
    if continuous and accel[k] > MAX_COULOMB_ACCELERATION:
        raise ConfigError(
            "plant.coulomb_friction",
            f"{fc[k]:g} N m on joint {k + 1} (effective inertia {inertia[k]:.3g} kg m^2) is "
            f"too stiff for the continuous plant's integrator (a sticking joint makes sgn(v) "
            f"switch at every step): at most {MAX_COULOMB_ACCELERATION * inertia[k]:.3g} N m "
            "there, or use a discrete plant (plant.time_step, e.g. 0.001 s)",
        )


def resolve_against(
    scenario: Scenario, plant: MultibodyPlant, model_path: typing.Optional[str] = None
) -> ResolvedScenario:
    """Resolves ``scenario`` against a finalized, fully actuated ``plant`` of its model.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.
        plant: the MultibodyPlant parsed from ``scenario.plant.model`` (the diagram's
            own, or a standalone one).
        model_path: the model file (default: ``scenario.plant.model``).

    Returns:
        A :class:`ResolvedScenario`.
    """
    name, T, duration, N = resolve_timing(scenario)
    model, gravity, h = resolve_plant_fields(scenario.plant, T, duration)
    facts = model_facts(plant, model_path or model)
    n = facts.num_joints
    check_joint_counts(scenario, n)  # list lengths, with a hint for 2-joint defaults
    fv, fc = resolve_friction(scenario.plant, n)
    rp = dataclasses.replace(
        scenario.plant,
        model=model,
        gravity=gravity,
        masses=resolve_masses(scenario.plant, facts),
        viscous_friction=fv,
        coulomb_friction=fc,
        time_step=h,
        payload_change=None,
    )
    log_bytes = (N + 2) * (7 * n + 2) * 8 * 2
    if log_bytes > MAX_LOG_BYTES:
        raise ConfigError(
            "duration",
            f"{N} samples of the {n}-joint arm would log about {log_bytes / 2**20:.0f} MB "
            f"(the limit is {MAX_LOG_BYTES / 2**20:.0f} MB): shorten the run or lengthen "
            "control_period",
        )
    init = resolve_initial_state(scenario.initial_state, facts)
    _check_model(plant, facts, rp, init.q)
    if scenario.plant.payload_change is not None:
        change = resolve_payload_change(scenario.plant.payload_change, facts)
        rp = dataclasses.replace(rp, payload_change=change)
    reference = resolve_reference(scenario.reference, n, facts)
    disturbance = resolve_disturbance(scenario.disturbance, n, duration)
    faults = resolve_faults(scenario.faults, n, T, duration)
    controllers = resolve_controllers(
        scenario.controllers, n, faults.torque_limit, control_period=T
    )
    interface = resolve_interface(scenario.interface, T)
    return ResolvedScenario(
        name=name,
        duration=duration,
        control_period=T,
        num_samples=N,
        plant=rp,
        initial_state=init,
        reference=reference,
        disturbance=disturbance,
        faults=faults,
        controllers=controllers,
        interface=interface,
        model=facts,
        source=scenario,
    )


def resolve_scenario(
    scenario: Scenario, plant: typing.Optional[MultibodyPlant] = None
) -> ResolvedScenario:
    """Checks every field of ``scenario`` against its model and returns the resolved values.

    Checked: ``name`` a string; ``duration`` and ``control_period`` finite and > 0, the
    duration a whole number (1 to :data:`MAX_SAMPLES`) of control periods; the plant
    (the model file exists and Drake parses it without a warning, fully actuated, no
    constraints, a mass matrix at q(0) of smallest eigenvalue >= :data:`MIN_INERTIA`, a
    weight within the torque limit; gravity >= 0; friction >= 0 per joint; ``masses``
    > 0, one per moving body; ``time_step`` 0 or in (0, control_period]);
    ``initial_state`` finite within the divergence limits and the model's joint limits;
    the reference, the disturbance, the faults and the interface; the parameters of all
    four controllers. Every list must have one entry per joint of the model. The module
    docstring lists the checks between fields.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.
        plant: optionally the finalized MultibodyPlant already built from
            ``scenario.plant`` (the diagram's own: the model is then not parsed again).

    Returns:
        The :class:`ResolvedScenario` (``.num_joints`` is n).

    Raises:
        ConfigError: naming the first bad field (e.g. ``controllers.afsnc.width``) and
            what is accepted.
    """
    check_unmodelled(scenario)
    if plant is None:
        plant = make_plant(scenario.plant)  # model exists, parses, is fully actuated
    return resolve_against(scenario, plant)


def validate_scenario(
    scenario: Scenario, plant: typing.Optional[MultibodyPlant] = None
) -> ResolvedScenario:
    """Checks every field of ``scenario`` (:func:`resolve_scenario`, which see).

    Kept under this name for scripts written before the resolve pass; it used to return n,
    which is now ``validate_scenario(scenario).num_joints``.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.
        plant: optionally the finalized MultibodyPlant already built from it.

    Returns:
        The :class:`ResolvedScenario`.
    """
    return resolve_scenario(scenario, plant)
