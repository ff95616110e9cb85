"""The field checks of the resolve pass (THEORY.md section 6) that need no parsed model:
each section of a scenario checked into a copy of its own dataclass
(:mod:`afsnc_drake.config.scenario`) holding the checked values (floats, ints, read-only
arrays of one value per joint). Each field's constraint is declared beside the field
(:func:`~afsnc_drake.config.constraints.spec`) and checked by the one walker
(:func:`~afsnc_drake.config.constraints.check_fields`); what is written here by hand is
only the checks between fields and against the run. Bad input gives one
:class:`~afsnc_drake.errors.ConfigError` naming the field path and what is accepted. The
checks against the model itself are in :mod:`afsnc_drake.model.resolve`.

Where a check needs the model's joint limits or body names, it takes the model's facts
(:class:`~afsnc_drake.model.plant.ModelFacts`) as an argument.
"""

import dataclasses
import math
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
from afsnc_drake.config.resolved import ResolvedInterface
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

if typing.TYPE_CHECKING:
    from _typeshed import DataclassInstance

_S = typing.TypeVar("_S", bound="DataclassInstance")

#: The longest watchdog (s): the longest gap between the robot's status messages.
MAX_WATCHDOG = 60.0
#: Upper bound on the number of control periods in one run (duration / control_period).
MAX_SAMPLES = 1_000_000
#: Upper bound on other events per run: the steps of a discrete plant, the redraws of a
#: uniform disturbance, the cycles of a sinusoidal one. Each step or redraw stops the
#: integrator and costs 30-60 us (measured), so 10^6 of them take up to a minute.
MAX_EVENTS = 1_000_000
#: Largest sensor-noise std, as a share of the divergence limits the noisy measurement is
#: checked against (a larger std trips the check by itself).
NOISE_SHARE = 0.1
#: Relative tolerance of "duration is a whole number of control periods".
PERIOD_TOLERANCE = 1e-9


def checked(
    section: _S,
    path: str,
    n: typing.Optional[int] = None,
    names: typing.Optional[typing.Collection[str]] = None,
) -> _S:
    """A copy of the dataclass ``section`` holding its checked values: each field's own
    constraint (:func:`~afsnc_drake.config.constraints.check_fields`), nothing more.

    Args:
        section: a section of a scenario (e.g. a ``ReferenceConfig``).
        path: its field path, named in the errors.
        n: the number of joints (for per-joint fields).
        names: only the fields of these names (None: every field).
    """
    return dataclasses.replace(section, **check_fields(section, path, n, names))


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
    fields = check_fields(plant_config, "plant", names=("model", "gravity", "time_step"))
    model, gravity, h = fields["model"], fields["gravity"], fields["time_step"]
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
    return model, gravity, h


def resolve_interface(interface: InterfaceConfig, T: float) -> ResolvedInterface:
    """The ``interface`` section, checked (the watchdog in [2 T, 60] s).

    Args:
        interface: :class:`~afsnc_drake.config.scenario.InterfaceConfig`.
        T: the control period (s).

    Returns:
        A :class:`~afsnc_drake.config.resolved.ResolvedInterface`.
    """
    checks.instance(interface, InterfaceConfig, "interface")
    fields = check_fields(interface, "interface")  # each declared field's own constraint
    kind, url = fields["kind"], fields["lcm_url"]
    if 2 * T > MAX_WATCHDOG:
        raise ConfigError(
            "control_period",
            f"must be at most {MAX_WATCHDOG / 2:g} s (the watchdog, interface.watchdog, is "
            f"2 control periods to {MAX_WATCHDOG:g} s), got {T:g}",
        )
    watchdog = checks.number(interface.watchdog, "interface.watchdog", low=2 * T, high=MAX_WATCHDOG)
    return ResolvedInterface(
        kind,
        url,
        watchdog,
        safety_margin=fields["safety_margin"],
        supervisor=fields["supervisor"],
        settle_time=fields["settle_time"],
    )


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
def resolve_friction(plant_config: PlantConfig, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(Fv, Fc) per joint of a plant section (>= 0, finite): the friction fields'
    constraints (a resolved section passes them unchanged).

    Args:
        plant_config: :class:`~afsnc_drake.config.scenario.PlantConfig` (raw or resolved).
        n: number of joints.
    """
    names = ("viscous_friction", "coulomb_friction")
    fields = check_fields(plant_config, "plant", n, names=names)
    return fields["viscous_friction"], fields["coulomb_friction"]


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
    return body_masses(plant_config.masses, facts.body_names, "plant.masses")


def body_masses(masses: typing.Any, body_names: typing.Sequence[str], path: str) -> np.ndarray:
    """Masses of the moving bodies, checked: a list of one finite mass > 0 (kg) per body.

    Args:
        masses: the field's value.
        body_names: the model's moving bodies, in model order.
        path: the field path named in the error (``plant.masses``, ...).

    Returns:
        A read-only array, one mass per body.
    """
    return checks.vector(
        masses,
        len(body_names),
        path,
        f"one per moving body: {', '.join(body_names)}",
        low=0.0,
        low_open=True,
        scalar=False,
    )


def resolve_reference(
    reference: typing.Any, n: int, facts: typing.Any = None, path: str = "reference"
) -> typing.Union[ReferenceConfig, MinimumJerk]:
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
        A copy of the section holding the checked values (a ``ReferenceConfig`` or a
        ``MinimumJerk``).
    """
    if isinstance(reference, MinimumJerk):
        return resolve_minimum_jerk(reference, n, path)
    checks.instance(reference, ReferenceConfig, path)
    reference = checked(reference, path, n)
    amp, freq, offset = reference.amplitude, reference.frequency, reference.offset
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
    return reference


def resolve_disturbance(
    cfg: typing.Any,
    n: int,
    duration: typing.Optional[float] = None,
    path: str = "disturbance",
) -> typing.Union[Sinusoidal, Uniform, NoDisturbance, Step]:
    """The disturbance of THEORY.md section 3, checked: finite, a peak within the
    divergence check's torque limit, and (given the duration) at most
    :data:`MAX_EVENTS` redraws or cycles per run.

    Args:
        cfg: ``Sinusoidal``, ``Uniform``, ``NoDisturbance`` or ``Step`` (of the scenario).
        n: number of joints.
        duration: the run's duration (s), or None not to bound the events.
        path: field-path prefix.

    Returns:
        A copy of the section holding the checked values.
    """
    if isinstance(cfg, Step):
        return resolve_step(cfg, n, path)
    if isinstance(cfg, Sinusoidal):
        cfg = checked(cfg, path, n)
        freq = cfg.frequency
        peak = np.abs(cfg.offset) + np.abs(cfg.amplitude)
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
        return cfg
    if isinstance(cfg, Uniform):
        cfg = checked(cfg, path, n)
        low, high, period = cfg.low, cfg.high, cfg.period
        if np.any(high <= low):
            raise ConfigError(
                f"{path}.high",
                f"must be > low per joint, got low = {checks.describe(low.tolist())}, "
                f"high = {checks.describe(high.tolist())}",
            )
        if duration is not None and duration / period > MAX_EVENTS:
            raise ConfigError(
                f"{path}.period",
                f"must be >= duration / {MAX_EVENTS:.0e} = {duration / MAX_EVENTS:.3g} s: "
                f"redrawn every {period:g} s, the {duration:g} s run would stop the "
                f"integrator {duration / period:.3g} times",
            )
        return cfg
    if isinstance(cfg, NoDisturbance):
        return NoDisturbance()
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
) -> FaultsConfig:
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
        A copy of the section holding the checked values.
    """
    checks.instance(faults, FaultsConfig, path)
    faults = checked(faults, path, n)
    eff, fault_time, noise = faults.effectiveness, faults.fault_time, faults.sensor_noise_std
    if duration is not None and np.any(eff != 1.0) and fault_time >= duration:
        raise ConfigError(
            f"{path}.fault_time",
            f"must be < duration ({duration:g} s) when effectiveness is below 1: a fault at "
            f"{fault_time:g} s would never act",
        )
    if noise is not None:
        caps = np.r_[np.full(n, ANGLE_LIMIT), np.full(n, VELOCITY_LIMIT)] * NOISE_SHARE
        if np.any(noise > caps):
            raise ConfigError(
                f"{path}.sensor_noise_std",
                f"must be <= {NOISE_SHARE * ANGLE_LIMIT:g} rad (q) and "
                f"{NOISE_SHARE * VELOCITY_LIMIT:g} rad/s (v), a tenth of the divergence limits "
                f"the noisy measurement is checked against, got {checks.describe(noise.tolist())}",
            )
    delay = faults.actuation_delay
    if T is not None and duration is not None and delay > 0 and delay * T >= duration:
        raise ConfigError(
            f"{path}.actuation_delay",
            f"{delay} samples ({delay * T:g} s) is the whole {duration:g} s run: no torque "
            f"would reach the plant; must be < {round(duration / T)}",
        )
    return faults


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
def resolve_minimum_jerk(cfg: typing.Any, n: int, path: str = "reference") -> MinimumJerk:
    """Checks a ``!MinimumJerk`` reference for an n-joint arm: ``start`` and ``goal``
    finite, one per joint, within the divergence monitor's angle limit; ``start_time``
    >= 0; ``move_time`` > 0.

    Args:
        cfg: :class:`~afsnc_drake.config.scenario.MinimumJerk`.
        n: number of joints.
        path: field-path prefix.

    Returns:
        A copy holding the checked values.
    """
    checks.instance(cfg, MinimumJerk, path)
    return checked(cfg, path, n)


def resolve_step(cfg: typing.Any, n: int, path: str = "disturbance") -> Step:
    """Checks a ``!Step`` disturbance for an n-joint arm: ``before`` and ``after`` finite,
    one per joint, within the divergence check's torque limit; ``time`` >= 0.

    Args:
        cfg: :class:`~afsnc_drake.config.scenario.Step`.
        n: number of joints.
        path: field-path prefix.

    Returns:
        A copy holding the checked values.
    """
    checks.instance(cfg, Step, path)
    return checked(cfg, path, n)


def resolve_payload_change(
    change: typing.Any, facts: typing.Any, path: str = "plant.payload_change"
) -> PayloadChange:
    """Checks ``plant.payload_change``: ``time`` >= 0 and ``masses`` > 0, one per moving
    body of the model.

    Args:
        change: :class:`~afsnc_drake.config.scenario.PayloadChange`.
        facts: the model's :class:`~afsnc_drake.model.plant.ModelFacts`.
        path: field-path prefix.

    Returns:
        A copy holding the checked values.
    """
    checks.instance(change, PayloadChange, path)
    change = checked(change, path)
    masses = body_masses(change.masses, facts.body_names, f"{path}.masses")
    return dataclasses.replace(change, masses=masses)
