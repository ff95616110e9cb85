"""Up-front validation of a whole scenario (THEORY.md section 6): every field is checked
before any Drake system is built, so that bad input gives one
:class:`~afsnc_drake.errors.ConfigError` naming the field path and what is accepted,
never a traceback from deep inside Drake or numpy, a silent NaN or a half-written file.

:func:`validate_scenario` is called by :func:`afsnc_drake.diagram.add_closed_loop` (so
``simulate``, ``run`` and ``compare`` all go through it) and may be called directly.
It checks all four controllers' parameters, not only the one about to run, so a
comparison fails before it runs anything.
"""

import numbers

import numpy as np

from .errors import ConfigError
from .monitor import ANGLE_LIMIT, VELOCITY_LIMIT
from .params import (
    CONTROLLER_KINDS,
    ControllerParams,
    per_joint,
    resolve_params,
    with_actuator_limit,
)
from .scenario import (
    INTERFACE_KINDS,
    ControllersConfig,
    FaultsConfig,
    InitialState,
    InterfaceConfig,
    MinimumJerk,
    PayloadChange,
    PlantConfig,
    ReferenceConfig,
    Scenario,
    Step,
    Uniform,
    check_joint_counts,
)
from .sources import make_disturbance, make_reference

#: Upper bound on the number of control periods in one run (duration / control_period):
#: the logs hold about 20 n floats per sample, so 10^6 samples of a 2-link arm is ~0.3 GB.
MAX_SAMPLES = 1_000_000
#: Upper bound on the number of RBF nodes b (the features are b x 5n per sample).
MAX_CENTERS = 10_000
#: Upper bound on ``plant.time_step`` (s): a discrete plant stepping slower than this
#: is not a model of an arm.
MAX_TIME_STEP = 0.1
#: Upper bound on ``faults.actuation_delay`` (samples).
MAX_DELAY = 1000


def _scalar(value, path, low=None, inclusive=True, high=None):
    """A finite number within [low, high] (``low`` exclusive unless ``inclusive``)."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (numbers.Real, np.ndarray))
        or np.ndim(value) != 0
    ):
        raise ConfigError(path, f"must be a number, got {value!r}")
    x = float(value)
    if not np.isfinite(x):
        raise ConfigError(path, f"must be finite, got {x}")
    if low is not None and ((x < low) if inclusive else (x <= low)):
        raise ConfigError(path, f"must be {'>=' if inclusive else '>'} {low:g}, got {x:g}")
    if high is not None and x > high:
        raise ConfigError(path, f"must be <= {high:g}, got {x:g}")
    return x


def _integer(value, path, low=0, high=None):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(path, f"must be an integer >= {low}, got {value!r}")
    if value < low or (high is not None and value > high):
        accepted = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ConfigError(path, f"must be an integer {accepted}, got {value}")
    return int(value)


def _per_coordinate(value, size, path, what, low=0.0, inclusive=True):
    """Like :func:`~afsnc_drake.params.per_joint`, for vectors of ``size`` entries that
    are not one per joint (e.g. the 2n coordinates of [q, v])."""
    arr = np.asarray(value, dtype=object)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != size):
        raise ConfigError(
            path, f"must be a number or a list of {size} numbers ({what}), got {arr.size} values"
        )
    try:
        return per_joint(value, size, path, low=low, inclusive=inclusive)
    except ConfigError as exc:
        raise ConfigError(path, exc.message.replace("(per joint)", "(each)")) from None


def _check_type(value, cls, path):
    if not isinstance(value, cls):
        raise ConfigError(path, f"must be a {cls.__name__}, got {type(value).__name__}")


def validate_plant(plant_config, plant=None, path="plant"):
    """Checks ``plant``'s fields; builds the model to check that it exists, parses and is
    fully actuated (unless an already built ``plant`` is given).

    Args:
        plant_config: :class:`~afsnc_drake.scenario.PlantConfig`.
        plant: optionally the finalized MultibodyPlant built from it.
        path: field-path prefix.

    Returns:
        The finalized MultibodyPlant (the given one, or a standalone one).
    """
    from .plant import make_plant, moving_bodies

    _check_type(plant_config, PlantConfig, path)
    if not isinstance(plant_config.model, (str, bytes)) and not hasattr(
        plant_config.model, "__fspath__"
    ):
        raise ConfigError(f"{path}.model", f"must be a URDF file path, got {plant_config.model!r}")
    _scalar(plant_config.gravity, f"{path}.gravity", low=0.0)
    _scalar(plant_config.time_step, f"{path}.time_step", low=0.0, high=MAX_TIME_STEP)
    if plant is None:
        plant = make_plant(plant_config)  # model exists, parses, is fully actuated
    n = plant.num_velocities()
    per_joint(plant_config.viscous_friction, n, f"{path}.viscous_friction", inclusive=True)
    per_joint(plant_config.coulomb_friction, n, f"{path}.coulomb_friction", inclusive=True)
    if plant_config.masses is not None:
        bodies = moving_bodies(plant)
        _per_coordinate(
            plant_config.masses,
            len(bodies),
            f"{path}.masses",
            f"one per moving body: {', '.join(b.name() for b in bodies)}",
            low=0.0,
            inclusive=False,
        )
    if plant_config.payload_change is not None:
        validate_payload_change(plant_config.payload_change, plant, f"{path}.payload_change")
    return plant


def validate_faults(faults, n, path="faults"):
    """Checks the ``faults`` section for an n-joint arm.

    Accepted: ``effectiveness`` in [0, 1] per joint; ``fault_time`` >= 0;
    ``torque_limit`` null or > 0 per joint; ``sensor_noise_std`` null or >= 0 for each
    of the 2n coordinates of [q, v]; ``seed`` an integer >= 0.

    Args:
        faults: :class:`~afsnc_drake.scenario.FaultsConfig`.
        n: number of joints.
        path: field-path prefix.
    """
    _check_type(faults, FaultsConfig, path)
    eff = per_joint(faults.effectiveness, n, f"{path}.effectiveness", low=0.0, inclusive=True)
    if np.any(eff > 1.0):
        raise ConfigError(
            f"{path}.effectiveness",
            f"must be in [0, 1] per joint (the "
            f"share of the commanded torque applied), got {eff.tolist()}",
        )
    _scalar(faults.fault_time, f"{path}.fault_time", low=0.0)
    if faults.torque_limit is not None:
        per_joint(faults.torque_limit, n, f"{path}.torque_limit", low=0.0)
    if faults.sensor_noise_std is not None:
        _per_coordinate(
            faults.sensor_noise_std,
            2 * n,
            f"{path}.sensor_noise_std",
            f"one per coordinate of [q, v] for {n} joints",
        )
    _integer(faults.seed, f"{path}.seed", low=0, high=2**32 - 1)
    _integer(faults.actuation_delay, f"{path}.actuation_delay", low=0, high=MAX_DELAY)


def validate_disturbance(cfg, n, path="disturbance"):
    """Checks the disturbance of THEORY.md section 3 for an n-joint arm (by building its
    source Diagram of C++ primitives, which checks every field, and the seed's range).

    Args:
        cfg: ``Sinusoidal``, ``Uniform`` or ``NoDisturbance``.
        n: number of joints.
        path: field-path prefix.
    """
    if isinstance(cfg, Uniform):
        _integer(cfg.seed, f"{path}.seed", low=0, high=2**32 - 1)
        _scalar(cfg.period, f"{path}.period", low=0.0, inclusive=False)
    if isinstance(cfg, Step):
        validate_step(cfg, n, path)
    make_disturbance(cfg, n, path)


def validate_controllers(controllers, n, actuator_limit=None, path="controllers"):
    """Checks the parameters of all four kinds (ranges, finiteness, per-joint list
    lengths, switching mode, ``xi_max >= xi0``), so ``compare`` fails before running.

    Args:
        controllers: :class:`~afsnc_drake.scenario.ControllersConfig`.
        n: number of joints.
        actuator_limit: ``faults.torque_limit`` (None: none), which a controller without
            a ``torque_limit`` of its own is given (THEORY.md section 10).
        path: field-path prefix.
    """
    _check_type(controllers, ControllersConfig, path)
    for kind in CONTROLLER_KINDS:
        params = getattr(controllers, kind)
        _check_type(params, ControllerParams, f"{path}.{kind}")
        resolved = resolve_params(with_actuator_limit(params, actuator_limit), n, f"{path}.{kind}")
        if resolved.num_centers > MAX_CENTERS:
            raise ConfigError(
                f"{path}.{kind}.num_centers",
                f"must be an integer in [1, {MAX_CENTERS}], got {resolved.num_centers}",
            )


def validate_interface(interface, control_period, path="interface"):
    """Checks the ``interface`` section: ``kind`` direct or lcm, ``lcm_url`` a string,
    ``watchdog`` finite and at least two control periods (a shorter one trips between
    two status messages of a healthy link).

    Args:
        interface: :class:`~afsnc_drake.scenario.InterfaceConfig`.
        control_period: T (s).
        path: field-path prefix.
    """
    _check_type(interface, InterfaceConfig, path)
    if interface.kind not in INTERFACE_KINDS:
        raise ConfigError(
            f"{path}.kind",
            f"must be one of {', '.join(INTERFACE_KINDS)}, got {_short(interface.kind)}",
        )
    if not isinstance(interface.lcm_url, str) or not interface.lcm_url:
        raise ConfigError(
            f"{path}.lcm_url",
            f"must be an LCM URL such as memq://, got {_short(interface.lcm_url)}",
        )
    _scalar(interface.watchdog, f"{path}.watchdog", low=2 * control_period, high=60.0)


def _short(value):
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def validate_scenario(scenario, plant=None):
    """Checks every field of ``scenario`` and returns the number of joints n.

    Checked: ``name`` a string; ``duration`` and ``control_period`` finite and > 0 with
    1 <= duration / control_period <= :data:`MAX_SAMPLES`; the plant (model file exists,
    parses and is fully actuated; gravity >= 0; friction >= 0 per joint; ``masses``
    > 0, one per moving body); ``initial_state`` finite with |q| <= 1e3 rad and
    |v| <= 1e3 rad/s (the divergence monitor's limits); the reference (finite,
    frequency >= 0); the disturbance; the faults; the parameters of all four
    controllers. Every list must have one entry per joint of the model.

    Args:
        scenario: a :class:`~afsnc_drake.scenario.Scenario`.
        plant: optionally the finalized MultibodyPlant already built from
            ``scenario.plant`` (saves parsing the model twice).

    Returns:
        n, the number of joints of the model.

    Raises:
        ConfigError: naming the first bad field (e.g. ``controllers.afsnc.width``) and
            what is accepted.
    """
    _check_type(scenario, Scenario, "scenario")
    if not isinstance(scenario.name, str):
        raise ConfigError("name", f"must be a string, got {scenario.name!r}")
    T = _scalar(scenario.control_period, "control_period", low=0.0, inclusive=False)
    duration = _scalar(scenario.duration, "duration", low=0.0, inclusive=False)
    samples = duration / T
    if round(samples) < 1:
        raise ConfigError(
            "duration", f"must be at least one control period ({T:g} s), got {duration:g}"
        )
    if samples > MAX_SAMPLES:
        raise ConfigError(
            "control_period",
            f"duration / control_period must be <= "
            f"{MAX_SAMPLES:.0e} samples, got {duration:g} / {T:g} = "
            f"{samples:.3g}",
        )
    plant = validate_plant(scenario.plant, plant)
    n = plant.num_velocities()
    check_joint_counts(scenario, n)  # list lengths, with a hint for 2-joint defaults

    _check_type(scenario.initial_state, InitialState, "initial_state")
    per_joint(scenario.initial_state.q, n, "initial_state.q", low=-ANGLE_LIMIT, inclusive=True)
    per_joint(scenario.initial_state.v, n, "initial_state.v", low=-VELOCITY_LIMIT, inclusive=True)
    for field, limit in (("q", ANGLE_LIMIT), ("v", VELOCITY_LIMIT)):
        value = np.asarray(getattr(scenario.initial_state, field), dtype=float)
        if np.any(value > limit):
            raise ConfigError(
                f"initial_state.{field}",
                f"must be within [-{limit:g}, {limit:g}] per joint, got {value.tolist()}",
            )

    if isinstance(scenario.reference, MinimumJerk):
        validate_minimum_jerk(scenario.reference, n)
    else:
        _check_type(scenario.reference, ReferenceConfig, "reference")
        make_reference(scenario.reference, n)  # checks finiteness and frequency >= 0
        ref = scenario.reference
        with np.errstate(over="ignore", invalid="ignore"):
            peaks = (
                np.abs(np.asarray(ref.offset, float))
                + np.abs(np.asarray(ref.amplitude, float))
                * (1.0 + np.asarray(ref.frequency, float)) ** 2
            )
        if not np.all(np.isfinite(peaks)):
            raise ConfigError(
                "reference.frequency",
                "amplitude * frequency^2 (the peak desired "
                "acceleration) must be finite: lower the frequency or amplitude",
            )

    validate_disturbance(scenario.disturbance, n)
    validate_faults(scenario.faults, n)
    validate_controllers(scenario.controllers, n, scenario.faults.torque_limit)
    validate_interface(scenario.interface, T)
    return n


def validate_output_folder(out_dir, field="--out"):
    """Checks, before a run, that its results can be written to ``out_dir``: it is not an
    existing file, and its nearest existing ancestor is a writable folder.

    Args:
        out_dir: the output folder (need not exist yet).
        field: the option named in the error.

    Raises:
        ConfigError: ``out_dir`` cannot receive the results.
    """
    import os
    from pathlib import Path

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


# --- THEORY.md section 13: the minimum-jerk reference, the step disturbance, the payload change
def validate_minimum_jerk(cfg, n, path="reference"):
    """Checks a ``!MinimumJerk`` reference for an n-joint arm: ``start`` and ``goal``
    finite, one per joint, within the divergence monitor's angle limit; ``start_time``
    >= 0; ``move_time`` > 0.

    Args:
        cfg: :class:`~afsnc_drake.scenario.MinimumJerk`.
        n: number of joints.
        path: field-path prefix.
    """
    _check_type(cfg, MinimumJerk, path)
    _scalar(cfg.start_time, f"{path}.start_time", low=0.0)
    _scalar(cfg.move_time, f"{path}.move_time", low=0.0, inclusive=False)
    for name in ("start", "goal"):
        value = per_joint(getattr(cfg, name), n, f"{path}.{name}", low=-ANGLE_LIMIT, inclusive=True)
        if np.any(value > ANGLE_LIMIT):
            raise ConfigError(
                f"{path}.{name}",
                f"must be within [-{ANGLE_LIMIT:g}, {ANGLE_LIMIT:g}] rad per joint, "
                f"got {value.tolist()}",
            )
    make_reference(cfg, n, path)


def validate_step(cfg, n, path="disturbance"):
    """Checks a ``!Step`` disturbance for an n-joint arm: ``before`` and ``after`` finite,
    one per joint; ``time`` >= 0.

    Args:
        cfg: :class:`~afsnc_drake.scenario.Step`.
        n: number of joints.
        path: field-path prefix.
    """
    _check_type(cfg, Step, path)
    _scalar(cfg.time, f"{path}.time", low=0.0)
    per_joint(cfg.before, n, f"{path}.before", low=-np.inf)
    per_joint(cfg.after, n, f"{path}.after", low=-np.inf)


def validate_payload_change(change, plant, path="plant.payload_change"):
    """Checks ``plant.payload_change``: ``time`` >= 0 and ``masses`` > 0, one per moving
    body of the finalized ``plant``.

    Args:
        change: :class:`~afsnc_drake.scenario.PayloadChange`.
        plant: the finalized MultibodyPlant of the scenario's model.
        path: field-path prefix.
    """
    from .plant import moving_bodies

    _check_type(change, PayloadChange, path)
    _scalar(change.time, f"{path}.time", low=0.0)
    bodies = moving_bodies(plant)
    masses = np.asarray(change.masses, dtype=object)
    if masses.ndim != 1 or masses.shape[0] != len(bodies):
        raise ConfigError(
            f"{path}.masses",
            f"must list {len(bodies)} masses (one per moving body: "
            f"{', '.join(b.name() for b in bodies)}), got {masses.size}",
        )
    _per_coordinate(
        change.masses,
        len(bodies),
        f"{path}.masses",
        f"one per moving body: {', '.join(b.name() for b in bodies)}",
        low=0.0,
        inclusive=False,
    )
