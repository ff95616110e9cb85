"""Scenario dataclasses (THEORY.md section 9), loaded from YAML with
``pydrake.common.yaml.yaml_load_typed``. Every field is optional and defaults to the
paper scenario; unknown keys are an error."""

import dataclasses
import math
import os
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.config.checks import describe
from afsnc_drake.config.constraints import spec
from afsnc_drake.config.loader import FileKind, load_yaml_file
from afsnc_drake.config.params import CONTROLLER_KINDS, ControllerParams, default_params
from afsnc_drake.config.presets import PRESETS
from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT
from afsnc_drake.errors import ConfigError

PACKAGE_DIR = Path(__file__).resolve().parent.parent  # afsnc_drake/
PRESET_DIR = PACKAGE_DIR / "scenarios"
#: A scenario file: every field is optional (``{}`` is the paper scenario).
SCENARIO_FILE = FileKind("scenario")


#: Upper bound on ``plant.time_step`` (s): a discrete plant stepping slower than this
#: is not a model of an arm.
MAX_TIME_STEP = 0.1
#: Upper bound on ``faults.actuation_delay`` (samples).
MAX_DELAY = 1000

#: Bounds of a joint position, of a joint velocity and of a torque field (the divergence
#: limits, :mod:`afsnc_drake.core.limits`).
_ANGLE = dict(low=-ANGLE_LIMIT, high=ANGLE_LIMIT)
_VELOCITY = dict(low=-VELOCITY_LIMIT, high=VELOCITY_LIMIT)
_TORQUE = dict(low=-TORQUE_LIMIT, high=TORQUE_LIMIT)


def _vec(*values: float, **options: typing.Any) -> typing.Any:
    """A per-joint field (a number or one per joint) whose default lists one value per
    joint of the paper's arm, with its constraint (:func:`~.constraints.spec`)."""
    return spec(factory=lambda: np.array(values, dtype=float), per_joint=True, **options)


def _all_joints(value: float, **options: typing.Any) -> typing.Any:
    """A per-joint field whose default is the same on every joint: a scalar, so that it
    fits a model with any number of joints; with its constraint."""
    return spec(factory=lambda: np.array(float(value)), per_joint=True, **options)


@dataclasses.dataclass
class PayloadChange:
    """A payload change mid-run (THEORY.md section 13): from ``time`` on, the moving bodies
    have the masses ``masses`` (kg, one per moving body, in model order, as
    ``plant.masses``). The run advances in segments and sets the masses in the plant's
    context at that time; the controllers are not told.

    Attributes:
        time: when the masses change (s, >= 0).
        masses: the new mass of each moving body (kg, > 0).
    """

    time: float = spec(0.0, low=0.0)
    masses: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # (the model's)


@dataclasses.dataclass
class PlantConfig:
    """The simulated arm.

    Attributes:
        model: URDF path; relative paths resolve against the scenario file, then against
            the package (so ``models/two_link_arm.urdf`` is the built-in arm).
        gravity: magnitude of gravity (m/s^2), acting along -z.
        masses: optional list overriding the mass (kg) of each moving body, in model order.
        viscous_friction: Fv per joint (N m s/rad), scalar or list.
        coulomb_friction: Fc per joint (N m), scalar or list.
        time_step: 0 (the default) for a continuous plant; > 0 for a discrete
            MultibodyPlant stepping at this period (s), as Drake's hardware station
            uses (THEORY.md section 11). The control period need not be a multiple of it.
        payload_change: optional :class:`PayloadChange`: new masses from a time on.
    """

    model: str = spec("models/two_link_arm.urdf", kind="path", what="a URDF file path")
    gravity: float = spec(9.8, low=0.0)
    masses: typing.Optional[np.ndarray] = None  # (checked against the model's bodies)
    viscous_friction: np.ndarray = _all_joints(0.0, low=0.0)
    coulomb_friction: np.ndarray = _all_joints(0.0, low=0.0)
    time_step: float = spec(0.0, low=0.0, high=MAX_TIME_STEP)
    payload_change: typing.Optional[PayloadChange] = None


@dataclasses.dataclass
class InitialState:
    """Initial joint positions q (rad) and velocities v (rad/s)."""

    q: np.ndarray = _vec(0.09, -0.09, **_ANGLE)
    v: np.ndarray = _all_joints(0.0, **_VELOCITY)


@dataclasses.dataclass
class ReferenceConfig:
    """``qd_i(t) = offset_i + amplitude_i sin(frequency_i t + phase_i)`` (THEORY.md section 2)."""

    amplitude: np.ndarray = _all_joints(0.1)
    frequency: np.ndarray = _all_joints(0.5, low=0.0)
    phase: np.ndarray = _vec(math.pi / 2, 0.0)
    offset: np.ndarray = _all_joints(0.0, **_ANGLE)


@dataclasses.dataclass
class MinimumJerk:
    """A point-to-point minimum-jerk move (THEORY.md section 13): ``qd = start`` until
    ``start_time``, then ``qd = start + (goal - start)(10 u^3 - 15 u^4 + 6 u^5)`` with
    ``u = (t - start_time) / move_time``, then ``qd = goal``; velocity and acceleration
    are zero at both ends (Flash & Hogan 1985). YAML: ``reference: !MinimumJerk {...}``.

    Attributes:
        start: joint positions at the start (rad), a number or one per joint.
        goal: joint positions at the end of the move (rad), a number or one per joint.
        start_time: when the move starts (s, >= 0).
        move_time: how long it takes (s, > 0).
    """

    start: np.ndarray = _all_joints(0.0, **_ANGLE)
    goal: np.ndarray = _all_joints(0.0, **_ANGLE)
    start_time: float = spec(0.0, low=0.0)
    move_time: float = spec(1.0, low=0.0, low_open=True)


#: The reference kinds; untagged YAML (``reference: {amplitude: ...}``) is the sinusoid.
Reference = typing.Union[ReferenceConfig, MinimumJerk]


@dataclasses.dataclass
class Sinusoidal:
    """``lambda_d_i = offset_i + amplitude_i sin(frequency_i t + phase_i)`` (N m)."""

    offset: np.ndarray = _all_joints(0.5, **_TORQUE)
    amplitude: np.ndarray = _all_joints(0.4, **_TORQUE)
    frequency: np.ndarray = _all_joints(1.0, low=0.0)
    phase: np.ndarray = _vec(0.0, math.pi / 2)


@dataclasses.dataclass
class Uniform:
    """Independent uniform values in [low, high), redrawn every ``period`` seconds."""

    low: np.ndarray = _all_joints(0.0, **_TORQUE)
    high: np.ndarray = _all_joints(1.0, **_TORQUE)
    period: float = spec(0.005, kind="period")
    seed: int = spec(0, kind="seed")


@dataclasses.dataclass
class NoDisturbance:
    """No disturbance."""


@dataclasses.dataclass
class Step:
    """A step disturbance (THEORY.md section 13): ``lambda_d = before`` until ``time``,
    ``after`` from ``time`` on (N m). YAML: ``disturbance: !Step {...}``.

    Attributes:
        before: the disturbance before the step, a number or one per joint.
        after: the disturbance from ``time`` on, a number or one per joint.
        time: when it steps (s, >= 0).
    """

    before: np.ndarray = _all_joints(0.0, **_TORQUE)
    after: np.ndarray = _all_joints(1.0, **_TORQUE)
    time: float = spec(1.0, low=0.0)


Disturbance = typing.Union[Sinusoidal, Uniform, NoDisturbance, Step]


@dataclasses.dataclass
class FaultsConfig:
    """Actuator and sensor faults (THEORY.md section 9).

    Attributes:
        effectiveness: from ``fault_time`` on, applied torque = effectiveness * commanded.
        fault_time: when the loss of effectiveness starts (s).
        torque_limit: optional per-joint |tau| limit (saturation), at all times.
        sensor_noise_std: optional per-coordinate std of noise on the fed-back [q, v].
        seed: seed of the sensor noise.
        actuation_delay: samples d (integer >= 0) by which the commanded torque reaches
            the plant late: the torque computed at t_k acts from t_(k+d) (zero before
            the first one arrives); one sample is what an LCM round trip to a real arm
            costs (THEORY.md section 11). The logs keep the commanded torque.
    """

    effectiveness: np.ndarray = _all_joints(1.0, low=0.0, high=1.0)
    fault_time: float = spec(0.0, low=0.0)
    torque_limit: typing.Optional[np.ndarray] = spec(
        None, per_joint=True, optional=True, scalar=False, low=0.0, low_open=True
    )
    sensor_noise_std: typing.Optional[np.ndarray] = spec(
        None, per_joint=True, size="state", optional=True, scalar=False, low=0.0
    )
    seed: int = spec(0, kind="seed")
    actuation_delay: int = spec(0, kind="integer", low=0, high=MAX_DELAY)


def _params(kind: str) -> typing.Any:
    return dataclasses.field(default_factory=lambda: default_params(kind))


#: Parameters per controller kind, one field per kind of the registry
#: (:mod:`afsnc_drake.core.kinds`: ``smc``, ``nnsmc``, ``nnsmac``, ``afsnc``), each a
#: :class:`~afsnc_drake.config.params.ControllerParams` with its kind's defaults.
if typing.TYPE_CHECKING:

    class ControllersConfig:
        """The make_dataclass below as mypy sees it: a ControllerParams per kind."""

        def __init__(self, **params: ControllerParams) -> None: ...
        def __getattr__(self, kind: str) -> ControllerParams: ...

else:
    ControllersConfig = dataclasses.make_dataclass(
        "ControllersConfig",
        [(kind, ControllerParams, _params(kind)) for kind in CONTROLLER_KINDS],
        namespace={"__doc__": "Parameters per controller kind; each kind has its own defaults."},
    )
    ControllersConfig.__module__ = __name__  # (make_dataclass's module= is Python >= 3.12)


#: Values of ``interface.kind``.
INTERFACE_KINDS = ("direct", "lcm")
#: The actuation delay (samples) each interface kind is known to have: what
#: ``controllers.<kind>.delay_compensation`` compensates when the scenario leaves it out.
#: Through LCM the torque computed at t_k acts from t_(k+1) (docs/HARDWARE.md); the direct
#: loop has none of its own (``faults.actuation_delay`` is a fault the controller is not
#: told of).
INTERFACE_DELAY = {"direct": 0, "lcm": 1}


@dataclasses.dataclass
class InterfaceConfig:
    """How the controller reaches the arm (THEORY.md section 11).

    Attributes:
        kind: ``direct`` (the controller's ports wired to the plant) or ``lcm`` (the
            controller and a simulated iiwa on the two sides of an LCM bus, exchanging
            Drake's ``lcmt_iiwa_status`` and torque-only ``lcmt_iiwa_command``).
        lcm_url: the LCM URL with ``lcm``: ``memq://`` (in-process, no network) or
            ``udpm://ADDR:PORT?ttl=N`` (a multicast ADDR, ttl 0 or 1;
            :func:`~afsnc_drake.config.checks.lcm_url`).
        watchdog: with ``lcm``, the longest gap between status messages (s) before the
            controller commands zero torque and stops adapting.
        safety_margin: the safety supervisor's margin (docs/HARDWARE.md, "Safety
            supervisor"), a fraction in [0, 0.5): it stops the arm (zero torque,
            latched) once a joint leaves its URDF position range shrunk by this fraction
            of the range at each end, or exceeds this fraction less than its velocity or
            effort limit. Always on in ``drive``; in ``run`` with ``lcm`` when
            ``supervisor`` is true.
        supervisor: put the safety supervisor in the one-process loop of ``run`` with
            ``interface.kind: lcm`` (``drive`` always has it).
        settle_time: ``drive``'s soft start (s, >= 0): the reference starts at the
            measured state when the gate opens and blends into the trajectory over this
            time (0: the trajectory itself from the first command).
    """

    kind: str = spec("direct", kind="choice", options=INTERFACE_KINDS)
    lcm_url: str = spec("memq://", kind="lcm_url")
    watchdog: float = 0.05
    safety_margin: float = spec(0.0, low=0.0, high=0.5, high_open=True)
    supervisor: bool = spec(False, kind="boolean")
    settle_time: float = spec(0.5, low=0.0, high=60.0)


@dataclasses.dataclass
class Scenario:
    """A complete simulation set-up; the defaults are the paper scenario.

    Attributes:
        name: a label written into metrics.json (defaults to the file's stem).
        duration: simulated time (s).
        control_period: controller sampling period T (s).
        plant: the arm.
        initial_state: q(0), v(0).
        reference: the desired trajectory: a sinusoid (untagged) or ``!MinimumJerk``.
        disturbance: ``!Sinusoidal``, ``!Uniform``, ``!NoDisturbance`` or ``!Step``.
        faults: actuator and sensor faults.
        controllers: parameters per controller kind.
        interface: how the controller reaches the arm (direct or through LCM).
    """

    name: str = "paper"
    duration: float = 20.0
    control_period: float = 0.005
    plant: PlantConfig = dataclasses.field(default_factory=PlantConfig)
    initial_state: InitialState = dataclasses.field(default_factory=InitialState)
    reference: Reference = dataclasses.field(default_factory=ReferenceConfig)
    disturbance: Disturbance = dataclasses.field(default_factory=Sinusoidal)
    faults: FaultsConfig = dataclasses.field(default_factory=FaultsConfig)
    controllers: ControllersConfig = dataclasses.field(default_factory=ControllersConfig)
    interface: InterfaceConfig = dataclasses.field(default_factory=InterfaceConfig)


#: Sections of a Scenario whose array fields hold one value per joint.
PER_JOINT_SECTIONS = ("plant", "initial_state", "reference", "disturbance", "faults")


def check_joint_counts(scenario: Scenario, num_joints: int) -> None:
    """Checks that every per-joint field of ``scenario`` is a scalar or has one value per
    joint of the model, before anything is built.

    A field left at a default that only fits the 2-joint paper arm (``initial_state.q``,
    ``reference.phase``, the disturbance's ``phase``) is reported as such, so that the user
    knows to set it for the model.

    Args:
        scenario: a :class:`Scenario`.
        num_joints: n, the number of joints of the loaded model.

    Raises:
        ConfigError: naming the first field whose length does not match n.
    """
    n = int(num_joints)
    for section in PER_JOINT_SECTIONS:
        obj = getattr(scenario, section)
        if not dataclasses.is_dataclass(obj):
            continue
        defaults = typing.cast(typing.Any, type(obj))()  # a section's class: all defaults
        for f in dataclasses.fields(obj):
            if f.type is not np.ndarray:
                continue
            value = getattr(obj, f.name)
            size = _list_size(value)
            if size is None or size == n:
                continue  # a number, or not a list (the resolve pass reports it)
            path = f"{section}.{f.name}"
            message = (
                f"must be a number or a list of {n} numbers (one per joint of "
                f"{Path(str(scenario.plant.model)).name}), got {size} values"
            )
            default = np.asarray(getattr(defaults, f.name))
            if size == default.size and default.ndim == 1 and _equal(value, default):
                message += (
                    f"; {default.tolist()} is the default for the 2-joint paper "
                    f"arm: set {path} in the scenario"
                )
            raise ConfigError(path, message)


def _list_size(value: typing.Any) -> typing.Optional[int]:
    """The length of a flat list or 1-d array, None for anything else (looked at without
    converting, so a nested list of any size costs nothing)."""
    if isinstance(value, np.ndarray):
        return value.shape[0] if value.ndim == 1 else None
    if isinstance(value, (list, tuple)):
        return len(value)
    return None


def _equal(value: typing.Any, default: np.ndarray) -> bool:
    try:
        return bool(np.array_equal(np.asarray(value, dtype=float), default))
    except (TypeError, ValueError):
        return False


def resolve_model_path(
    model: typing.Any, base_dir: typing.Union[str, "os.PathLike[str]", None] = None
) -> str:
    """Finds a URDF: absolute; else relative to ``base_dir`` (the scenario file's folder),
    the working directory, then the package.

    Raises:
        ConfigError: ``plant.model`` names no existing file.
    """
    if not isinstance(model, (str, os.PathLike)) or not str(model):
        raise ConfigError("plant.model", f"must be a URDF file path, got {describe(model)}")
    model = str(model)
    candidates = (
        [Path(model)]
        if os.path.isabs(model)
        else [
            *([Path(base_dir) / model] if base_dir is not None else []),
            Path.cwd() / model,
            PACKAGE_DIR / model,
        ]
    )
    for path in candidates:
        if path.is_file():
            return str(path.resolve())
    raise ConfigError(
        "plant.model",
        f"no model file {describe(str(model))} (looked in: "
        f"{', '.join(describe(str(c), 120) for c in candidates)}); give a URDF path",
    )


def _resolve_relative(
    value: typing.Any, base_dir: typing.Union[str, "os.PathLike[str]"]
) -> typing.Any:
    """An existing file named relative to ``base_dir`` (or the working folder), as an
    absolute path; ``value`` unchanged if there is none (validation reports it)."""
    if not isinstance(value, str) or not value or os.path.isabs(value):
        return value
    for candidate in (Path(base_dir) / value, Path.cwd() / value):
        if candidate.is_file():
            return str(candidate.resolve())
    return value


def load_scenario(
    name_or_path: typing.Union[str, "os.PathLike[str]", None] = "paper",
    *,
    kind: FileKind = SCENARIO_FILE,
) -> Scenario:
    """Loads a built-in preset (``paper``, ``paper-printed``, ``robust``) or a YAML scenario
    file.

    Only the file's structure is checked here (unknown keys, types, duplicate keys, an
    empty file): values are checked by :func:`~afsnc_drake.model.resolve.resolve_scenario`.

    Args:
        name_or_path: a preset name or a path to a YAML file.
        kind: the :class:`~afsnc_drake.config.loader.FileKind` the file is read as (a
            tune's ``best.yaml`` is a scenario that must give its ``controllers``).

    Returns:
        A :class:`Scenario` whose ``plant.model`` (and any controller's
        ``initial_weights`` and ``nominal_model``) is an absolute path when the file exists.

    Raises:
        ConfigError: unknown preset, missing file, bad YAML or unknown key.
    """
    if name_or_path is None:
        name_or_path = "paper"
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise ConfigError(
            "scenario", f"must be a preset name or a file path, got {describe(name_or_path)}"
        )
    name_or_path = str(name_or_path)
    if name_or_path in PRESETS:
        path = PRESET_DIR / f"{name_or_path}.yaml"
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ConfigError(
                "scenario",
                f"{describe(name_or_path)} is neither a preset "
                f"({', '.join(PRESETS)}) nor an existing YAML file",
            )
    scenario = load_yaml_file(path, Scenario, kind=kind, defaults=Scenario(name=path.stem))
    model = scenario.plant.model
    if isinstance(model, str) and model:
        scenario.plant.model = resolve_model_path(model, path.parent)
    for name in CONTROLLER_KINDS:
        params = getattr(scenario.controllers, name)
        params.initial_weights = _resolve_relative(params.initial_weights, path.parent)
        params.nominal_model = _resolve_relative(params.nominal_model, path.parent)
    return scenario
