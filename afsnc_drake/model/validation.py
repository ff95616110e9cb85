"""The resolve pass (THEORY.md section 6): a scenario is checked once, against the model it
names, into a :class:`ResolvedScenario` (frozen dataclasses of read-only numpy arrays per
joint, ints and the facts of the parsed model) that the builders consume. Bad input gives
one :class:`~afsnc_drake.errors.ConfigError` naming the field path and what is accepted,
never a traceback from deep inside Drake or numpy, a silent NaN, a hang or a half-written
file.

:func:`resolve_scenario` is called by :func:`afsnc_drake.loop.assembly.add_closed_loop` with the
diagram's own plant (the model is parsed once per run: into that plant, and validated
against it before anything else is added); :func:`validate_scenario` is the same on a
standalone plant. Both check all four controllers' parameters, not only the one about to
run, so a comparison fails before it runs anything.

What is checked beyond each field's own range (the numbers are the module's constants):

- periods against each other and the duration: the duration is a whole number of control
  periods (at most :data:`MAX_SAMPLES`, and logs of at most :data:`MAX_LOG_BYTES`); a
  discrete plant steps no slower than the controller samples and at most
  :data:`MAX_EVENTS` times per run; a uniform disturbance is redrawn at most
  :data:`MAX_EVENTS` times and a sinusoidal one oscillates at most that many times per
  run; a fault starts, and a delayed torque arrives, within the run;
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
  uniform bounds, the sensor noise (at most :data:`NOISE_SHARE` of the limits the noisy
  measurement is checked against).
"""

import dataclasses
import math
import os
import types
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.config import checks
from afsnc_drake.config.params import (
    CONTROLLER_KINDS,
    ResolvedParams,
    resolve_params,
    with_actuator_limit,
)
from afsnc_drake.config.scenario import (
    INTERFACE_KINDS,
    ControllersConfig,
    FaultsConfig,
    InitialState,
    InterfaceConfig,
    MinimumJerk,
    NoDisturbance,
    PayloadChange,
    PlantConfig,
    ReferenceConfig,
    Scenario,
    Sinusoidal,
    Step,
    Uniform,
    check_joint_counts,
)
from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.plant import ModelFacts

#: Upper bound on the number of control periods in one run (duration / control_period).
MAX_SAMPLES = 1_000_000
#: Upper bound on the memory of a run's logs (bytes): about (7 n + 1) floats per sample
#: are logged, then copied into the result.
MAX_LOG_BYTES = 512 << 20
#: Upper bound on other events per run: the steps of a discrete plant, the redraws of a
#: uniform disturbance, the cycles of a sinusoidal one. Each step or redraw stops the
#: integrator and costs 30-60 us (measured), so 10^6 of them take up to a minute.
MAX_EVENTS = 1_000_000
#: Upper bound on ``plant.time_step`` (s): a discrete plant stepping slower than this
#: is not a model of an arm.
MAX_TIME_STEP = 0.1
#: Upper bound on ``faults.actuation_delay`` (samples).
MAX_DELAY = 1000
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
#: Largest sensor-noise std, as a share of the divergence limits the noisy measurement is
#: checked against (a larger std trips the check by itself).
NOISE_SHARE = 0.1
#: Relative tolerance of "duration is a whole number of control periods".
PERIOD_TOLERANCE = 1e-9


def _frozen_dataclass(cls):
    return dataclasses.dataclass(frozen=True)(cls)


@_frozen_dataclass
class ResolvedPlant:
    """The ``plant`` section, checked.

    Attributes:
        model: the model file (absolute path).
        gravity: m/s^2.
        masses: the mass overrides per moving body, or None.
        viscous_friction: Fv per joint (n,).
        coulomb_friction: Fc per joint (n,).
        time_step: 0 (continuous) or the discrete plant's period (s).
    """

    model: str
    gravity: float
    masses: typing.Optional[np.ndarray]
    viscous_friction: np.ndarray
    coulomb_friction: np.ndarray
    time_step: float


@_frozen_dataclass
class ResolvedInitialState:
    """q(0) and v(0), one value per joint."""

    q: np.ndarray
    v: np.ndarray


@_frozen_dataclass
class ResolvedReference:
    """``qd = offset + amplitude sin(frequency t + phase)``, one value per joint."""

    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    offset: np.ndarray


@_frozen_dataclass
class ResolvedSinusoidal:
    """A sinusoidal disturbance, one value per joint."""

    offset: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray


@_frozen_dataclass
class ResolvedUniform:
    """A uniform disturbance in [low, high), redrawn every ``period`` s from ``seed``."""

    low: np.ndarray
    high: np.ndarray
    period: float
    seed: int


@_frozen_dataclass
class ResolvedNoDisturbance:
    """No disturbance."""


@_frozen_dataclass
class ResolvedFaults:
    """The ``faults`` section, checked (arrays per joint; ``sensor_noise_std`` per
    coordinate of [q, v])."""

    effectiveness: np.ndarray
    fault_time: float
    torque_limit: typing.Optional[np.ndarray]
    sensor_noise_std: typing.Optional[np.ndarray]
    seed: int
    actuation_delay: int


@_frozen_dataclass
class ResolvedInterface:
    """The ``interface`` section, checked."""

    kind: str
    lcm_url: str
    watchdog: float


@_frozen_dataclass
class ResolvedScenario:
    """A scenario checked against its model: what the builders consume.

    Attributes:
        name: the label written into metrics.json.
        duration: simulated time (s), a whole number of control periods.
        control_period: T (s).
        num_samples: N = duration / T.
        plant: :class:`ResolvedPlant`.
        initial_state: :class:`ResolvedInitialState`.
        reference: :class:`ResolvedReference`.
        disturbance: :class:`ResolvedSinusoidal`, :class:`ResolvedUniform` or
            :class:`ResolvedNoDisturbance`.
        faults: :class:`ResolvedFaults`.
        controllers: kind -> :class:`~afsnc_drake.config.params.ResolvedParams` for all four
            kinds (with the actuator's torque limit for a controller without one of its
            own, THEORY.md section 10).
        interface: :class:`ResolvedInterface`.
        model: :class:`~afsnc_drake.model.plant.ModelFacts` of the parsed model.
        source: the :class:`~afsnc_drake.config.scenario.Scenario` it was resolved from.
    """

    name: str
    duration: float
    control_period: float
    num_samples: int
    plant: ResolvedPlant
    initial_state: ResolvedInitialState
    reference: ResolvedReference
    disturbance: object
    faults: ResolvedFaults
    controllers: typing.Mapping[str, ResolvedParams]
    interface: ResolvedInterface
    model: ModelFacts
    source: Scenario

    @property
    def num_joints(self):
        """n, the number of joints of the model."""
        return self.model.num_joints

    def with_initial_state(self, q=None, v=None):
        """A copy with another q(0) and/or v(0) (checked as the scenario's are).

        Args:
            q: positions (n) or None to keep them.
            v: velocities (n) or None to keep them.
        """
        init = InitialState(
            q=self.initial_state.q if q is None else q, v=self.initial_state.v if v is None else v
        )
        resolved = _resolve_initial_state(init, self.model)
        return dataclasses.replace(self, initial_state=resolved)


# --- the sections that need no model --------------------------------------------------------
def _timing(scenario):
    """name, T, duration and N (checked against each other)."""
    checks.instance(scenario, Scenario, "scenario")
    name = checks.text(scenario.name, "name")
    T = checks.period(scenario.control_period, "control_period")
    duration = checks.period(scenario.duration, "duration")
    samples = duration / T
    if samples > MAX_SAMPLES:
        raise ConfigError(
            "control_period",
            f"duration / control_period must be at most {MAX_SAMPLES:.0e} samples, got "
            f"{duration:g} / {T:g} = {samples:.3g}",
        )
    N = round(samples)
    if N < 1:
        raise ConfigError(
            "duration",
            f"must be at least one control period (control_period = {T:g} s), got {duration:g}",
        )
    if abs(samples - N) > PERIOD_TOLERANCE * max(1.0, samples):
        lower, upper = math.floor(samples) * T, math.ceil(samples) * T
        options = " or ".join(f"{d:.10g}" for d in (lower, upper) if d > 0)
        raise ConfigError(
            "duration",
            f"must be a whole number of control periods ({T:g} s): {duration:g} s is "
            f"{samples:.6g} periods; use {options}",
        )
    return name, T, duration, N


def _plant_fields(plant_config, T, duration):
    """The plant fields that need no model: model path, gravity, time step."""
    checks.instance(plant_config, PlantConfig, "plant")
    model = plant_config.model
    if not isinstance(model, (str, os.PathLike)) or not str(model):
        raise ConfigError("plant.model", f"must be a URDF file path, got {checks.describe(model)}")
    gravity = checks.number(plant_config.gravity, "plant.gravity", low=0.0)
    h = checks.number(plant_config.time_step, "plant.time_step", low=0.0, high=MAX_TIME_STEP)
    if h > 0:
        if h > T * (1 + PERIOD_TOLERANCE):
            raise ConfigError(
                "plant.time_step",
                f"must be <= control_period ({T:g} s): a discrete plant stepping slower than "
                f"its controller samples would hold the state between samples, got {h:g}",
            )
        if duration / h > MAX_EVENTS:
            raise ConfigError(
                "plant.time_step",
                f"must be >= duration / {MAX_EVENTS:.0e} = {duration / MAX_EVENTS:.3g} s "
                f"({duration:g} s in steps of {h:g} s would take {duration / h:.3g} steps)",
            )
    return str(model), gravity, h


def _interface(interface, T):
    checks.instance(interface, InterfaceConfig, "interface")
    kind = checks.choice(interface.kind, "interface.kind", INTERFACE_KINDS)
    url = checks.text(
        interface.lcm_url, "interface.lcm_url", "an LCM URL such as memq://", allow_empty=False
    )
    watchdog = checks.number(interface.watchdog, "interface.watchdog", low=2 * T, high=60.0)
    return ResolvedInterface(kind, url, watchdog)


# --- the sections that need n ---------------------------------------------------------------
def resolve_friction(plant_config, n):
    """(Fv, Fc) per joint of a plant section (>= 0, finite); a resolved section's own.

    Args:
        plant_config: :class:`ResolvedPlant` or :class:`~afsnc_drake.config.scenario.PlantConfig`.
        n: number of joints.
    """
    if isinstance(plant_config, ResolvedPlant):
        return plant_config.viscous_friction, plant_config.coulomb_friction
    return (
        checks.per_joint(plant_config.viscous_friction, n, "plant.viscous_friction", low=0.0),
        checks.per_joint(plant_config.coulomb_friction, n, "plant.coulomb_friction", low=0.0),
    )


def _masses(plant_config, facts):
    if plant_config.masses is None:
        return None
    return checks.vector(
        plant_config.masses,
        len(facts.body_names),
        "plant.masses",
        f"one per moving body: {', '.join(facts.body_names)}",
        low=0.0,
        low_open=True,
        scalar=False,
    )


def _resolve_initial_state(init, facts):
    checks.instance(init, InitialState, "initial_state")
    n = facts.num_joints
    q = checks.per_joint(init.q, n, "initial_state.q", low=-ANGLE_LIMIT, high=ANGLE_LIMIT)
    v = checks.per_joint(init.v, n, "initial_state.v", low=-VELOCITY_LIMIT, high=VELOCITY_LIMIT)
    for k in range(n):
        if not facts.position_lower[k] <= q[k] <= facts.position_upper[k]:
            raise ConfigError(
                "initial_state.q",
                f"{q[k]:g} rad for {facts.joint_names[k]} is outside its limits "
                f"[{facts.position_lower[k]:g}, {facts.position_upper[k]:g}] rad in {facts.name}",
            )
        if abs(v[k]) > facts.velocity_limit[k]:
            raise ConfigError(
                "initial_state.v",
                f"{v[k]:g} rad/s for {facts.joint_names[k]} is beyond its velocity limit "
                f"{facts.velocity_limit[k]:g} rad/s in {facts.name}",
            )
    return ResolvedInitialState(q, v)


def resolve_reference(reference, n, facts=None, path="reference"):
    """The reference section, checked: finite, frequency >= 0, and a trajectory whose
    peak position, velocity and acceleration stay within the divergence limits (and within
    the model's position and velocity limits when ``facts`` are given).

    Args:
        reference: :class:`~afsnc_drake.config.scenario.ReferenceConfig` or
            :class:`~afsnc_drake.config.scenario.MinimumJerk`.
        n: number of joints.
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`, or None.
        path: field-path prefix.

    Returns:
        A :class:`ResolvedReference`, or the (checked) ``!MinimumJerk`` reference itself.
    """
    if isinstance(reference, MinimumJerk):
        resolve_minimum_jerk(reference, n, path)
        return reference
    checks.instance(reference, ReferenceConfig, path)
    amp = checks.per_joint(reference.amplitude, n, f"{path}.amplitude")
    freq = checks.per_joint(reference.frequency, n, f"{path}.frequency", low=0.0)
    phase = checks.per_joint(reference.phase, n, f"{path}.phase")
    offset = checks.per_joint(
        reference.offset, n, f"{path}.offset", low=-ANGLE_LIMIT, high=ANGLE_LIMIT
    )
    a = np.abs(amp)
    with np.errstate(over="ignore", invalid="ignore"):
        peak_q, peak_v, peak_a = np.abs(offset) + a, a * freq, a * freq * freq
    for k in range(n):
        if not peak_q[k] <= ANGLE_LIMIT:
            raise ConfigError(
                f"{path}.amplitude",
                f"the desired position of joint {k + 1} reaches |offset| + |amplitude| = "
                f"{peak_q[k]:.3g} rad, beyond the divergence limit {ANGLE_LIMIT:g} rad",
            )
        if not peak_v[k] <= VELOCITY_LIMIT:
            raise ConfigError(
                f"{path}.frequency",
                f"the desired velocity of joint {k + 1} reaches |amplitude| * frequency = "
                f"{peak_v[k]:.3g} rad/s, beyond the divergence limit {VELOCITY_LIMIT:g} rad/s",
            )
        if not np.isfinite(peak_a[k]):
            raise ConfigError(
                f"{path}.frequency",
                "amplitude * frequency^2 (the peak desired acceleration) must be finite: "
                "lower the frequency or amplitude",
            )
        if facts is None:
            continue
        low, high, name = facts.position_lower[k], facts.position_upper[k], facts.joint_names[k]
        if not low <= offset[k] <= high:
            raise ConfigError(
                f"{path}.offset",
                f"{offset[k]:g} rad for {name} is outside its limits [{low:g}, {high:g}] rad "
                f"in {facts.name}",
            )
        if offset[k] - a[k] < low or offset[k] + a[k] > high:
            raise ConfigError(
                f"{path}.amplitude",
                f"the desired position of {name} spans [{offset[k] - a[k]:g}, "
                f"{offset[k] + a[k]:g}] rad, outside its limits [{low:g}, {high:g}] rad in "
                f"{facts.name}",
            )
        if peak_v[k] > facts.velocity_limit[k]:
            raise ConfigError(
                f"{path}.frequency",
                f"the desired velocity of {name} reaches {peak_v[k]:g} rad/s, beyond its "
                f"velocity limit {facts.velocity_limit[k]:g} rad/s in {facts.name}",
            )
    return ResolvedReference(amp, freq, phase, offset)


def resolve_disturbance(cfg, n, duration=None, path="disturbance"):
    """The disturbance of THEORY.md section 3, checked: finite, a peak within the
    divergence check's torque limit, and (given the duration) at most
    :data:`MAX_EVENTS` redraws or cycles per run.

    Args:
        cfg: ``Sinusoidal``, ``Uniform``, ``NoDisturbance`` or ``Step`` (of the scenario).
        n: number of joints.
        duration: the run's duration (s), or None not to bound the events.
        path: field-path prefix.

    Returns:
        The resolved disturbance (a ``!Step`` is returned itself, checked).
    """
    if isinstance(cfg, Step):
        resolve_step(cfg, n, path)
        return cfg
    if isinstance(cfg, Sinusoidal):
        offset = checks.per_joint(
            cfg.offset, n, f"{path}.offset", low=-TORQUE_LIMIT, high=TORQUE_LIMIT
        )
        amp = checks.per_joint(
            cfg.amplitude, n, f"{path}.amplitude", low=-TORQUE_LIMIT, high=TORQUE_LIMIT
        )
        freq = checks.per_joint(cfg.frequency, n, f"{path}.frequency", low=0.0)
        phase = checks.per_joint(cfg.phase, n, f"{path}.phase")
        peak = np.abs(offset) + np.abs(amp)
        if np.any(peak > TORQUE_LIMIT):
            raise ConfigError(
                f"{path}.amplitude",
                f"|offset| + |amplitude| reaches {peak.max():.3g} N m, beyond the "
                f"divergence check's torque limit {TORQUE_LIMIT:g} N m",
            )
        if duration is not None and np.any(freq * duration / (2 * np.pi) > MAX_EVENTS):
            raise ConfigError(
                f"{path}.frequency",
                f"must be <= {2 * np.pi * MAX_EVENTS / duration:.3g} rad/s: at most "
                f"{MAX_EVENTS:.0e} cycles in the {duration:g} s run (each bounds the "
                f"integrator's step), got {checks.describe(freq.tolist())}",
            )
        return ResolvedSinusoidal(offset, amp, freq, phase)
    if isinstance(cfg, Uniform):
        low = checks.per_joint(cfg.low, n, f"{path}.low", low=-TORQUE_LIMIT, high=TORQUE_LIMIT)
        high = checks.per_joint(cfg.high, n, f"{path}.high", low=-TORQUE_LIMIT, high=TORQUE_LIMIT)
        if np.any(high <= low):
            raise ConfigError(
                f"{path}.high",
                f"must be > low per joint, got low = {checks.describe(low.tolist())}, "
                f"high = {checks.describe(high.tolist())}",
            )
        period = checks.period(cfg.period, f"{path}.period")
        if duration is not None and duration / period > MAX_EVENTS:
            raise ConfigError(
                f"{path}.period",
                f"must be >= duration / {MAX_EVENTS:.0e} = {duration / MAX_EVENTS:.3g} s: "
                f"redrawn every {period:g} s, the {duration:g} s run would stop the "
                f"integrator {duration / period:.3g} times",
            )
        return ResolvedUniform(low, high, period, checks.seed(cfg.seed, f"{path}.seed"))
    if isinstance(cfg, NoDisturbance):
        return ResolvedNoDisturbance()
    raise ConfigError(
        path,
        f"must be !Sinusoidal, !Uniform, !NoDisturbance or !Step, got {checks.describe(cfg)}",
    )


def resolve_faults(faults, n, T=None, duration=None, path="faults"):
    """The ``faults`` section for an n-joint arm, checked.

    Accepted: ``effectiveness`` in [0, 1] per joint; ``fault_time`` >= 0 (and within the
    run when the effectiveness is below 1); ``torque_limit`` null or > 0 per joint;
    ``sensor_noise_std`` null or >= 0 for each of the 2n coordinates of [q, v], at most
    :data:`NOISE_SHARE` of the divergence limits; ``seed`` an integer in [0, 2^32 - 1];
    ``actuation_delay`` an integer in [0, :data:`MAX_DELAY`] whose delay ends within the
    run.

    Args:
        faults: :class:`~afsnc_drake.config.scenario.FaultsConfig`.
        n: number of joints.
        T: the control period (s), or None not to check against the run.
        duration: the run's duration (s), or None.
        path: field-path prefix.

    Returns:
        A :class:`ResolvedFaults`.
    """
    checks.instance(faults, FaultsConfig, path)
    eff = checks.per_joint(faults.effectiveness, n, f"{path}.effectiveness", low=0.0, high=1.0)
    fault_time = checks.number(faults.fault_time, f"{path}.fault_time", low=0.0)
    if duration is not None and np.any(eff != 1.0) and fault_time >= duration:
        raise ConfigError(
            f"{path}.fault_time",
            f"must be < duration ({duration:g} s) when effectiveness is below 1: a fault at "
            f"{fault_time:g} s would never act",
        )
    limit = None
    if faults.torque_limit is not None:
        limit = checks.vector(
            faults.torque_limit,
            n,
            f"{path}.torque_limit",
            "one per joint",
            0.0,
            None,
            True,
            scalar=False,
        )
    noise = None
    if faults.sensor_noise_std is not None:
        noise = checks.vector(
            faults.sensor_noise_std,
            2 * n,
            f"{path}.sensor_noise_std",
            f"one per coordinate of [q, v] for {n} joints",
            low=0.0,
            scalar=False,
        )
        caps = np.r_[np.full(n, ANGLE_LIMIT), np.full(n, VELOCITY_LIMIT)] * NOISE_SHARE
        if np.any(noise > caps):
            raise ConfigError(
                f"{path}.sensor_noise_std",
                f"must be <= {NOISE_SHARE * ANGLE_LIMIT:g} rad (q) and "
                f"{NOISE_SHARE * VELOCITY_LIMIT:g} rad/s (v), a tenth of the divergence limits "
                f"the noisy measurement is checked against, got {checks.describe(noise.tolist())}",
            )
    seed = checks.seed(faults.seed, f"{path}.seed")
    delay = checks.integer(faults.actuation_delay, f"{path}.actuation_delay", low=0, high=MAX_DELAY)
    if T is not None and duration is not None and delay > 0 and delay * T >= duration:
        raise ConfigError(
            f"{path}.actuation_delay",
            f"{delay} samples ({delay * T:g} s) is the whole {duration:g} s run: no torque "
            f"would reach the plant; must be < {round(duration / T)}",
        )
    return ResolvedFaults(eff, fault_time, limit, noise, seed, delay)


def resolve_controllers(
    controllers, n, actuator_limit=None, path="controllers", control_period=None
):
    """The parameters of all four kinds, checked
    (:func:`~afsnc_drake.config.params.resolve_params`).

    Args:
        controllers: :class:`~afsnc_drake.config.scenario.ControllersConfig`.
        n: number of joints.
        actuator_limit: ``faults.torque_limit`` (None: none), which a controller without
            a ``torque_limit`` of its own is given (THEORY.md section 10).
        path: field-path prefix.
        control_period: T in seconds, for the leak's bound (None: not checked).

    Returns:
        A read-only mapping kind -> ResolvedParams.
    """
    checks.instance(controllers, ControllersConfig, path)
    out = {}
    for kind in CONTROLLER_KINDS:
        params = getattr(controllers, kind)
        out[kind] = resolve_params(
            with_actuator_limit(params, actuator_limit), n, f"{path}.{kind}", control_period
        )
    return types.MappingProxyType(out)


# --- the model ------------------------------------------------------------------------------
def _check_model(plant, facts, rp, q0):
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


def _model_context(plant, masses, q0):
    from afsnc_drake.model.plant import apply_masses

    context = plant.CreateDefaultContext()
    if masses is not None:
        apply_masses(plant, context, masses)
    plant.SetPositions(context, q0)
    return context


def _dynamics_problem(plant, masses, q0, facts):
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


def _check_friction(plant, facts, rp, q0):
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


def resolve_against(scenario, plant, model_path=None):
    """Resolves ``scenario`` against a finalized, fully actuated ``plant`` of its model.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.
        plant: the MultibodyPlant parsed from ``scenario.plant.model`` (the diagram's
            own, or a standalone one).
        model_path: the model file (default: ``scenario.plant.model``).

    Returns:
        A :class:`ResolvedScenario`.
    """
    from afsnc_drake.model.plant import model_facts

    name, T, duration, N = _timing(scenario)
    model, gravity, h = _plant_fields(scenario.plant, T, duration)
    facts = model_facts(plant, model_path or model)
    n = facts.num_joints
    check_joint_counts(scenario, n)  # list lengths, with a hint for 2-joint defaults
    fv, fc = resolve_friction(scenario.plant, n)
    rp = ResolvedPlant(model, gravity, _masses(scenario.plant, facts), fv, fc, h)
    log_bytes = (N + 2) * (7 * n + 2) * 8 * 2
    if log_bytes > MAX_LOG_BYTES:
        raise ConfigError(
            "duration",
            f"{N} samples of the {n}-joint arm would log about {log_bytes / 2**20:.0f} MB "
            f"(the limit is {MAX_LOG_BYTES / 2**20:.0f} MB): shorten the run or lengthen "
            "control_period",
        )
    init = _resolve_initial_state(scenario.initial_state, facts)
    _check_model(plant, facts, rp, init.q)
    if scenario.plant.payload_change is not None:
        resolve_payload_change(scenario.plant.payload_change, facts)
    reference = resolve_reference(scenario.reference, n, facts)
    disturbance = resolve_disturbance(scenario.disturbance, n, duration)
    faults = resolve_faults(scenario.faults, n, T, duration)
    controllers = resolve_controllers(
        scenario.controllers, n, faults.torque_limit, control_period=T
    )
    interface = _interface(scenario.interface, T)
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


def check_unmodelled(scenario):
    """The checks that need no model (name, periods, the plant's path, gravity and time
    step, the interface), so that they run before the model is parsed.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.
    """
    _, T, duration, _ = _timing(scenario)
    _plant_fields(scenario.plant, T, duration)
    _interface(scenario.interface, T)


def resolve_scenario(scenario, plant=None):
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
    from afsnc_drake.model.plant import make_plant

    check_unmodelled(scenario)
    if plant is None:
        plant = make_plant(scenario.plant)  # model exists, parses, is fully actuated
    return resolve_against(scenario, plant)


def validate_scenario(scenario, plant=None):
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


# --- output paths ---------------------------------------------------------------------------
def validate_output_folder(out_dir, field="--out", files=()):
    """Checks, before a run, that its results can be written to ``out_dir``: a non-empty
    path, not an existing file, whose nearest existing ancestor is a writable folder, and
    in which none of ``files`` (the names the command writes) is a folder.

    Args:
        out_dir: the output folder (need not exist yet).
        field: the option named in the error.
        files: relative paths of the files the command will write there.

    Raises:
        ConfigError: ``out_dir`` cannot receive the results.
    """
    if out_dir is None or not str(out_dir).strip():
        raise ConfigError(field, "must name a folder, got an empty path")
    path = Path(out_dir)
    if path.exists() and not path.is_dir():
        raise ConfigError(field, f"{out_dir} is a file; give a folder (created if missing)")
    ancestor = path.absolute()
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ConfigError(field, f"{ancestor} is a file, so {out_dir} cannot be created")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ConfigError(field, f"cannot write into {ancestor}")
    for name in files:
        target = path / name
        if target.is_dir():
            raise ConfigError(
                field, f"{target} is a folder, where the file {name} is to be written"
            )
        for parent in Path(name).parents:
            if str(parent) != "." and (path / parent).exists() and not (path / parent).is_dir():
                raise ConfigError(field, f"{path / parent} is a file, where a folder is needed")


def validate_output_file(path, field, suffixes=None):
    """Checks, before a run, that a file can be written at ``path``: a non-empty path with
    one of ``suffixes``, not a folder, in an existing writable folder.

    Args:
        path: the file to be written.
        field: the option named in the error.
        suffixes: accepted endings (lower case), or None for any.

    Raises:
        ConfigError: the file cannot be written there.
    """
    if path is None or not str(path).strip():
        raise ConfigError(field, "must name a file, got an empty path")
    p = Path(path)
    if suffixes and not str(path).lower().endswith(tuple(suffixes)):
        raise ConfigError(
            field, f"must be a {' or '.join(suffixes)} file name, got {checks.describe(str(path))}"
        )
    if p.is_dir():
        raise ConfigError(field, f"{path} is a folder; give a file name")
    parent = p.absolute().parent
    if not parent.is_dir():
        raise ConfigError(field, f"the folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(field, f"cannot write into {parent}")
    if p.exists() and not os.access(p, os.W_OK):
        raise ConfigError(field, f"{path} exists and is not writable")


# --- errors during a run ----------------------------------------------------------------------
#: Drake's messages during a run and the field that causes them (a check up front should
#: have caught each; this maps what slips through to the field rather than a traceback).
_DRAKE_RUN_ERRORS = (
    ("articulated body", "plant.model"),
    ("mass matrix", "plant.model"),
    ("positive definite", "plant.model"),
    ("coupler", "plant.model"),
    ("constraint", "plant.model"),
    ("joint limit", "plant.model"),
    ("RandomSource", "disturbance"),
)


def map_run_error(exc, loop=None):
    """The :class:`~afsnc_drake.errors.ConfigError` for a Drake error raised during a
    run that a scenario field causes, or None if it is not one of those.

    Args:
        exc: the exception (a RuntimeError from ``Simulator.AdvanceTo``).
        loop: the ClosedLoop that ran (for the model's name), or None.
    """
    text = str(exc)
    first = next((line.strip() for line in text.splitlines() if line.strip()), "")[:200]
    for needle, field in _DRAKE_RUN_ERRORS:
        if needle.lower() in text.lower():
            model = ""
            if loop is not None and getattr(loop, "resolved", None) is not None:
                model = f"{loop.resolved.model.name}: "
            return ConfigError(field, f"{model}Drake stopped the run: {first}")
    return None


def limit_warnings(facts, result, kind=None):
    """What a finished run did beyond the URDF's limits, which Drake's plant does not
    report: the commanded torque above an effort limit (Drake clamps the actuation there
    silently, so the torque in the logs is not the one applied), and positions or
    velocities beyond the joint limits (a continuous plant does not enforce them).

    Args:
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`.
        result: the run's SimulationResult (tau, q, v are read).
        kind: the controller kind, named in the messages.

    Returns:
        A list of :class:`~afsnc_drake.config.checks.InputWarning` (empty when within limits).
    """
    out = []
    who = f"{kind}: " if kind else ""
    pairs = (
        ("commanded torque", np.abs(result.tau), facts.effort_limit, "Drake clamped it"),
        ("position", result.q, None, "the plant does not enforce joint limits"),
        ("velocity", np.abs(result.v), facts.velocity_limit, "not enforced"),
    )
    for what, values, limit, consequence in pairs:
        if what == "position":
            outside = (values < facts.position_lower) | (values > facts.position_upper)
        else:
            outside = values > limit
        joints = np.flatnonzero(outside.any(axis=0)) if outside.size else []
        if len(joints) == 0:
            continue
        share = 100.0 * outside.any(axis=1).mean()
        names = ", ".join(facts.joint_names[j] for j in joints)
        out.append(
            checks.InputWarning(
                "plant.model",
                f"{who}the {what} of {names} went beyond the limits in {facts.name} "
                f"in {share:.1f}% of the samples ({consequence})",
            )
        )
    return out


# --- THEORY.md section 13: the minimum-jerk reference, the step disturbance, the payload change
def resolve_minimum_jerk(cfg, n, path="reference"):
    """Checks a ``!MinimumJerk`` reference for an n-joint arm: ``start`` and ``goal``
    finite, one per joint, within the divergence monitor's angle limit; ``start_time``
    >= 0; ``move_time`` > 0.

    Args:
        cfg: :class:`~afsnc_drake.config.scenario.MinimumJerk`.
        n: number of joints.
        path: field-path prefix.

    Returns:
        (start, goal, start_time, move_time), checked.
    """
    checks.instance(cfg, MinimumJerk, path)
    t0 = checks.number(cfg.start_time, f"{path}.start_time", low=0.0)
    move = checks.number(cfg.move_time, f"{path}.move_time", low=0.0, low_open=True)
    start, goal = (
        checks.per_joint(
            getattr(cfg, name), n, f"{path}.{name}", low=-ANGLE_LIMIT, high=ANGLE_LIMIT
        )
        for name in ("start", "goal")
    )
    return start, goal, t0, move


def resolve_step(cfg, n, path="disturbance"):
    """Checks a ``!Step`` disturbance for an n-joint arm: ``before`` and ``after`` finite,
    one per joint, within the divergence check's torque limit; ``time`` >= 0.

    Args:
        cfg: :class:`~afsnc_drake.config.scenario.Step`.
        n: number of joints.
        path: field-path prefix.

    Returns:
        (before, after, time), checked.
    """
    checks.instance(cfg, Step, path)
    time_ = checks.number(cfg.time, f"{path}.time", low=0.0)
    before, after = (
        checks.per_joint(
            getattr(cfg, name), n, f"{path}.{name}", low=-TORQUE_LIMIT, high=TORQUE_LIMIT
        )
        for name in ("before", "after")
    )
    return before, after, time_


def resolve_payload_change(change, facts, path="plant.payload_change"):
    """Checks ``plant.payload_change``: ``time`` >= 0 and ``masses`` > 0, one per moving
    body of the model.

    Args:
        change: :class:`~afsnc_drake.config.scenario.PayloadChange`.
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`.
        path: field-path prefix.

    Returns:
        (time, masses), checked.
    """
    checks.instance(change, PayloadChange, path)
    time_ = checks.number(change.time, f"{path}.time", low=0.0)
    bodies = facts.body_names
    masses = checks.vector(
        change.masses,
        len(bodies),
        f"{path}.masses",
        what=f"one per moving body: {', '.join(bodies)}",
        low=0.0,
        low_open=True,
        scalar=False,
    )
    return time_, masses
