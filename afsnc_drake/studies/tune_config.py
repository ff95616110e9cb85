"""The tune file (see :mod:`afsnc_drake.studies.tune`): its schema (:class:`TuneConfig`),
the file names of a tune folder, the tunable gains and their default search space, and
the checks of a tune (:func:`load_tune`, :func:`check_tune`)."""

import copy
import dataclasses
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.config.constraints import check_fields, spec
from afsnc_drake.config.loader import FileKind, load_yaml_file
from afsnc_drake.config.params import CONTROLLER_KINDS, check_kind
from afsnc_drake.core.kinds import get_kind, paper_kinds
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import resolve_scenario_name

MANIFEST = "tune.json"
TRIALS = "trials.jsonl"
BEST_YAML = "best.yaml"
BEST_JSON = "best.json"
ROUNDS = "rounds"

#: Controller fields a tune may scale (numbers > 0 in every training scenario).
TUNABLE_FIELDS = (
    "k1",
    "k2",
    "lam",
    "phi1",
    "phi2",
    "r",
    "q_gain",
    "width",
    "c_span",
    "xi0",
    "xi_max",
    "boundary",
    "kp",
    "kd",
)
#: The gains each controller's law uses (THEORY.md section 4), tuned by default: the
#: surface and torque gains and the learning rate. Not tuned: the exponent r (the theory
#: fixes it), the network's structure (b, sigma, c_span: the same for the three network
#: controllers), and xi0: with xi constant (the paper's simulation) it only adds to K1,
#: which is tuned.
#: Each kind's are its registry entry's ``tunable`` gains; the default space tunes the
#: paper's four kinds (a tune file's ``space`` may name any kind, e.g. ``ctc: [kp, kd]``).
DEFAULT_SPACE = {kind: list(get_kind(kind).tunable) for kind in paper_kinds()}
SAMPLERS = ("tpe", "random")
#: The shortest training run: chattering is measured over t >= 2 s.
MIN_DURATION = 3.0
#: Most trials per controller (budget, batch, startup trials): a tune beyond it is
#: several tunes.
MAX_TRIALS = 100_000
#: Most trials per controller in one round: Optuna's TPE asks a round's trials one by one
#: against every trial before them (with constant liar, the round's own too), so a round's
#: asking grows with batch x (trials so far + batch): 1000 trials asked after 1000 took
#: 110 s here (2 cores under load), a batch of 10^5 would not end.
MAX_BATCH = 1000


@dataclasses.dataclass
class ObjectiveConfig:
    """The objective of one run (see the module docstring); the same for every controller.

    Attributes:
        rms_scale: RMS tracking error (rad) that counts 1.
        torque_weight: weight of the RMS-torque term.
        torque_scale: RMS torque (N m) that counts 1 before weighting.
        chattering_weight: weight of the chattering term.
        chattering_scale: total variation of torque per second (N m/s) that counts 1.
        failure_cost: cost of a run that diverges or fails (and the cap of any run's J).
    """

    rms_scale: float = spec(0.01, low=0.0, low_open=True)
    torque_weight: float = spec(0.1, low=0.0)
    torque_scale: float = spec(10.0, low=0.0, low_open=True)
    chattering_weight: float = spec(0.1, low=0.0)
    chattering_scale: float = spec(1000.0, low=0.0, low_open=True)
    failure_cost: float = spec(100.0, low=0.0, low_open=True)


@dataclasses.dataclass
class TrainingConfig:
    """Where the trials run.

    Attributes:
        scenarios: presets or scenario YAML paths (relative to the tune file).
        seeds: the seeds of every trial (as a sweep's seeds).
        duration: optional override of each scenario's duration (s, >= 3).
        initial_q_std: std (rad) of the per-seed perturbation of q(0).
    """

    scenarios: typing.List[str] = dataclasses.field(default_factory=lambda: ["paper"])
    seeds: typing.List[int] = dataclasses.field(default_factory=lambda: [0])
    duration: typing.Optional[float] = spec(
        None, optional=True, low=MIN_DURATION, hint="chattering is measured over t >= 2 s"
    )
    initial_q_std: float = spec(0.0, low=0.0)


@dataclasses.dataclass
class TuneConfig:
    """A tune file (see the module docstring).

    Attributes:
        budget: trials per controller.
        batch: trials per controller per round.
        startup_trials: random trials before TPE.
        sampler: ``tpe`` or ``random``.
        seed: seed of the samplers.
        relative_range: the multipliers are log-uniform in [1 / it, it].
        space: controller kind -> the fields tuned.
        training: the training scenarios and seeds.
        objective: the objective's weights and scales.
        gains_scenario: the scenario whose tuned gains ``best.yaml`` holds.
    """

    budget: int = spec(64, kind="integer", low=1, high=MAX_TRIALS)
    batch: int = spec(8, kind="integer", low=1, high=MAX_BATCH)
    startup_trials: int = spec(10, kind="integer", low=0, high=MAX_TRIALS)
    sampler: str = spec("tpe", kind="choice", options=SAMPLERS)
    seed: int = spec(0, kind="integer", low=0, high=2**32 - 1)
    relative_range: float = spec(4.0, low=1.0, low_open=True)
    # (list, not typing.List, inside the Dict: yaml_load_typed cannot instantiate typing.List)
    space: typing.Dict[str, list[str]] = dataclasses.field(
        default_factory=lambda: copy.deepcopy(DEFAULT_SPACE)
    )
    training: TrainingConfig = dataclasses.field(default_factory=TrainingConfig)
    objective: ObjectiveConfig = dataclasses.field(default_factory=ObjectiveConfig)
    gains_scenario: str = "paper"


#: A tune file must say where its trials run: without ``training`` it would tune every
#: kind on the paper scenario alone, the defaults, which no tune file means.
TUNE_FILE = FileKind(
    "tune",
    (("training", "the scenarios and seeds the trials run; e.g. training: {scenarios: [paper]}"),),
)


def load_tune(path: typing.Union[str, Path]) -> TuneConfig:
    """Loads and checks a tune file; scenario paths become absolute.

    Args:
        path: the tune YAML file.

    Returns:
        A :class:`TuneConfig`.

    Raises:
        ConfigError: bad YAML (an empty file, a duplicate key, an unknown key, a value of
            the wrong type, no ``training``) or values out of range, naming the field.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError("tune", f"no tune file {str(path)!r}")
    # yaml_load_typed merges a mapping into its default: start from an empty space, so
    # that a file's space replaces DEFAULT_SPACE instead of adding to it.
    cfg = load_yaml_file(
        path, TuneConfig, kind=TUNE_FILE, defaults=dataclasses.replace(TuneConfig(), space={})
    )
    if not cfg.space:
        cfg.space = copy.deepcopy(DEFAULT_SPACE)
    cfg.training.scenarios = [resolve_scenario_name(s, path.parent) for s in cfg.training.scenarios]
    cfg.gains_scenario = resolve_scenario_name(cfg.gains_scenario, path.parent)
    check_tune(cfg)
    return cfg


def check_tune(cfg: TuneConfig) -> None:
    """Checks a :class:`TuneConfig`, including that every training scenario loads and
    validates and that every tuned gain is > 0 in it (a multiplier cannot move a 0).

    Args:
        cfg: the tune.

    Raises:
        ConfigError: naming the first bad field.
    """
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.model.resolve import validate_scenario

    check_fields(cfg)  # each field's own constraint, beside it
    if not cfg.space:
        raise ConfigError("space", "must name at least one controller kind")
    for kind, fields in cfg.space.items():
        check_kind(kind, f"space.{kind}")
        if not fields or len(set(fields)) != len(fields):
            raise ConfigError(f"space.{kind}", "must list distinct gains (at least one)")
        for field in fields:
            if field not in TUNABLE_FIELDS:
                raise ConfigError(
                    f"space.{kind}",
                    f"cannot tune {field!r}; accepted: {', '.join(TUNABLE_FIELDS)}",
                )
    tr = cfg.training
    if not tr.scenarios:
        raise ConfigError("training.scenarios", "must list at least one scenario")
    if not tr.seeds or any(s < 0 for s in tr.seeds) or len(set(tr.seeds)) != len(tr.seeds):
        raise ConfigError("training.seeds", "must be distinct integers >= 0 (at least one)")
    for i, name in enumerate(tr.scenarios + [cfg.gains_scenario]):
        field = f"training.scenarios[{i}]" if i < len(tr.scenarios) else "gains_scenario"
        try:
            sc = load_scenario(name)
            validate_scenario(sc)
        except ConfigError as exc:
            raise ConfigError(field, f"{name}: {exc}") from None
        duration = tr.duration if tr.duration is not None else sc.duration
        if i < len(tr.scenarios) and duration < MIN_DURATION:
            raise ConfigError(field, f"runs {duration:g} s: a training run needs >= 3 s")
        for kind, fields in cfg.space.items():
            params = getattr(sc.controllers, kind)
            for g in fields:
                value = np.asarray(getattr(params, g), dtype=float)
                if not np.all(value > 0):
                    raise ConfigError(
                        f"space.{kind}",
                        f"{g} is {value.tolist()} in {name}: only gains > 0 can be scaled",
                    )


def kinds_of(cfg: TuneConfig) -> list[str]:
    """The tuned controller kinds, in ladder order.

    Args:
        cfg: the tune.
    """
    return [k for k in CONTROLLER_KINDS if k in cfg.space]
