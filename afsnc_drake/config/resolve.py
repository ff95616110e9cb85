"""The field checks of the resolve pass (THEORY.md section 6) that need no parsed model:
each section of a scenario checked into its :mod:`afsnc_drake.config.resolved` dataclass.
Bad input gives one :class:`~afsnc_drake.errors.ConfigError` naming the field path and what
is accepted. The checks against the model itself are in :mod:`afsnc_drake.model.resolve`.

Where a check needs the model's joint limits or body names, it takes the model's facts
(:class:`~afsnc_drake.model.plant.ModelFacts`) as an argument.
"""

import math
import os
import types
import typing

import numpy as np
import numpy.typing as npt

from afsnc_drake.config import checks
from afsnc_drake.config.constraints import check_fields
from afsnc_drake.config.params import (
    CONTROLLER_KINDS,
    ResolvedParams,
    resolve_params,
    with_actuator_limit,
)
from afsnc_drake.config.resolved import (
    ResolvedFaults,
    ResolvedInterface,
    ResolvedNoDisturbance,
    ResolvedPlant,
    ResolvedReference,
    ResolvedSinusoidal,
    ResolvedUniform,
)
from afsnc_drake.config.scenario import (
    ControllersConfig,
    FaultsConfig,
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
)
from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT
from afsnc_drake.errors import ConfigError

#: Upper bound on the number of control periods in one run (duration / control_period).
MAX_SAMPLES = 1_000_000
#: Upper bound on other events per run: the steps of a discrete plant, the redraws of a
#: uniform disturbance, the cycles of a sinusoidal one. Each step or redraw stops the
#: integrator and costs 30-60 us (measured), so 10^6 of them take up to a minute.
MAX_EVENTS = 1_000_000
#: Upper bound on ``plant.time_step`` (s): a discrete plant stepping slower than this
#: is not a model of an arm.
MAX_TIME_STEP = 0.1
#: Upper bound on ``faults.actuation_delay`` (samples).
MAX_DELAY = 1000
#: Largest sensor-noise std, as a share of the divergence limits the noisy measurement is
#: checked against (a larger std trips the check by itself).
NOISE_SHARE = 0.1
#: Relative tolerance of "duration is a whole number of control periods".
PERIOD_TOLERANCE = 1e-9


# --- the sections that need no model --------------------------------------------------------
def resolve_timing(scenario: Scenario) -> tuple[str, float, float, int]:
    """name, T, duration and N (checked against each other).

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.

    Returns:
        (name, control period T in s, duration in s, number of samples N).
    """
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


def resolve_plant_fields(
    plant_config: PlantConfig, T: float, duration: float
) -> tuple[str, float, float]:
    """The plant fields that need no model: model path, gravity, time step.

    Args:
        plant_config: :class:`~afsnc_drake.config.scenario.PlantConfig`.
        T: the control period (s).
        duration: the run's duration (s).

    Returns:
        (model path, gravity in m/s^2, time step in s: 0 for a continuous plant).
    """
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


def resolve_interface(interface: InterfaceConfig, T: float) -> ResolvedInterface:
    """The ``interface`` section, checked (the watchdog in [2 T, 60] s).

    Args:
        interface: :class:`~afsnc_drake.config.scenario.InterfaceConfig`.
        T: the control period (s).

    Returns:
        A :class:`~afsnc_drake.config.resolved.ResolvedInterface`.
    """
    checks.instance(interface, InterfaceConfig, "interface")
    fields = check_fields(interface, "interface")  # kind, lcm_url (their own constraints)
    kind, url = fields["kind"], fields["lcm_url"]
    watchdog = checks.number(interface.watchdog, "interface.watchdog", low=2 * T, high=60.0)
    return ResolvedInterface(kind, url, watchdog)


def check_unmodelled(scenario: Scenario) -> None:
    """The checks that need no model (name, periods, the plant's path, gravity and time
    step, the interface), so that they run before the model is parsed.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.
    """
    _, T, duration, _ = resolve_timing(scenario)
    resolve_plant_fields(scenario.plant, T, duration)
    resolve_interface(scenario.interface, T)


# --- the sections that need n ---------------------------------------------------------------
def resolve_friction(
    plant_config: typing.Union[ResolvedPlant, PlantConfig], n: int
) -> tuple[np.ndarray, np.ndarray]:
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


def resolve_masses(plant_config: PlantConfig, facts: typing.Any) -> typing.Optional[np.ndarray]:
    """``plant.masses``, checked: None, or > 0 for each moving body of the model.

    Args:
        plant_config: :class:`~afsnc_drake.config.scenario.PlantConfig`.
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`.

    Returns:
        The masses (one per moving body), or None.
    """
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


def resolve_reference(
    reference: typing.Any, n: int, facts: typing.Any = None, path: str = "reference"
) -> typing.Union[ResolvedReference, MinimumJerk]:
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


def resolve_disturbance(
    cfg: typing.Any,
    n: int,
    duration: typing.Optional[float] = None,
    path: str = "disturbance",
) -> typing.Union[ResolvedSinusoidal, ResolvedUniform, ResolvedNoDisturbance, Step]:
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


def resolve_faults(
    faults: typing.Any,
    n: int,
    T: typing.Optional[float] = None,
    duration: typing.Optional[float] = None,
    path: str = "faults",
) -> ResolvedFaults:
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
    controllers: typing.Any,
    n: int,
    actuator_limit: typing.Optional[npt.ArrayLike] = None,
    path: str = "controllers",
    control_period: typing.Optional[float] = None,
) -> typing.Mapping[str, ResolvedParams]:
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
    out: dict[str, ResolvedParams] = {}
    for kind in CONTROLLER_KINDS:
        params = getattr(controllers, kind)
        out[kind] = resolve_params(
            with_actuator_limit(params, actuator_limit), n, f"{path}.{kind}", control_period
        )
    return types.MappingProxyType(out)


# --- THEORY.md section 13: the minimum-jerk reference, the step disturbance, the payload change
def resolve_minimum_jerk(
    cfg: typing.Any, n: int, path: str = "reference"
) -> tuple[np.ndarray, np.ndarray, float, float]:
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


def resolve_step(
    cfg: typing.Any, n: int, path: str = "disturbance"
) -> tuple[np.ndarray, np.ndarray, float]:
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


def resolve_payload_change(
    change: typing.Any, facts: typing.Any, path: str = "plant.payload_change"
) -> tuple[float, np.ndarray]:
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
