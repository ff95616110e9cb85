"""The evaluation suite (see :mod:`afsnc_drake.studies.evaluate`): its schema
(:class:`SuiteConfig`) and checks (:func:`load_suite`), the gain sets and the paper's
claims it tests, the tuned gains as multipliers (:func:`load_gains`) and the check that
the evaluation's seeds and scenarios are held out from the tune (:func:`check_held_out`)."""

import dataclasses
import json
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.config import checks
from afsnc_drake.config.constraints import check_fields, spec
from afsnc_drake.config.loader import FileKind, load_yaml_file
from afsnc_drake.config.params import CONTROLLER_KINDS, ControllerParams, check_kind
from afsnc_drake.core.kinds import paper_kinds
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import config_json, resolve_scenario_name
from afsnc_drake.studies.runs import DESCRIPTIONS

MANIFEST = "evaluate.json"
#: The gain sets: each scenario's own gains, and the tuned ones.
GAIN_SETS = ("paper", "tuned")
#: The metrics of the table, in order.
METRICS = tuple(DESCRIPTIONS)
#: Metrics that only the network controllers have.
NETWORK_METRICS = ("f_error_rms", "f_settle")
#: The paper's RMS ranking, worst first (THEORY.md section 7).
PAPER_ORDER = paper_kinds()
#: The paper's convergence claims (s).
CONVERGE_BY = 1.6
F_CONVERGE_BY = 2.0

#: The ``best.json`` of a tune as parsed (Any: JSON values of several types; only its
#: ``gains_scenario`` and ``training: {scenarios, seeds}`` are checked, by _read_meta).
Meta = dict[str, typing.Any]
#: kind -> {gain: multiplier}.
Multipliers = dict[str, dict[str, float]]


@dataclasses.dataclass
class SuiteConfig:
    """A suite file (see the module docstring).

    Attributes:
        scenarios: presets or scenario YAML paths (relative to the suite file).
        first_seed: the first evaluation seed.
        initial_q_std: std (rad) of the per-seed perturbation of q(0).
        duration: optional override of every scenario's duration (s).
        controllers: the controller kinds evaluated (default: the paper's four).
    """

    scenarios: typing.List[str] = dataclasses.field(default_factory=lambda: ["paper"])
    first_seed: int = spec(1000, kind="integer", low=0, high=2**31 - 1)
    initial_q_std: float = spec(0.0, low=0.0)
    duration: typing.Optional[float] = spec(None, kind="period", optional=True)
    controllers: typing.List[str] = dataclasses.field(default_factory=lambda: list(paper_kinds()))


#: A suite file must name its (held-out) scenarios: the default, the paper scenario
#: alone, is no evaluation suite.
SUITE_FILE = FileKind(
    "suite", (("scenarios", "the held-out scenarios evaluated; e.g. scenarios: [paper]"),)
)


def load_suite(path: typing.Union[str, Path]) -> SuiteConfig:
    """Loads and checks a suite file; scenario paths become absolute.

    Args:
        path: the suite YAML file.

    Returns:
        A :class:`SuiteConfig`.

    Raises:
        ConfigError: bad YAML (an empty file, a duplicate key, an unknown key, a value of
            the wrong type, no ``scenarios``), a scenario that does not load or validate.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError("suite", f"no suite file {str(path)!r}")
    cfg = load_yaml_file(path, SuiteConfig, kind=SUITE_FILE, defaults=SuiteConfig())
    cfg.scenarios = [resolve_scenario_name(s, path.parent) for s in cfg.scenarios]
    check_suite(cfg)
    return cfg


def check_suite(cfg: SuiteConfig) -> None:
    """Checks a :class:`SuiteConfig` (every scenario loads and validates).

    Args:
        cfg: the suite.

    Raises:
        ConfigError: naming the first bad field.
    """
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.model.resolve import validate_scenario

    if not cfg.scenarios:
        raise ConfigError("scenarios", "must list at least one scenario")
    if len(set(cfg.scenarios)) != len(cfg.scenarios):
        raise ConfigError("scenarios", "lists a scenario twice")
    check_fields(cfg)  # each field's own constraint, beside it
    if not cfg.controllers or len(set(cfg.controllers)) != len(cfg.controllers):
        raise ConfigError("controllers", "must list distinct controller kinds (at least one)")
    for i, kind in enumerate(cfg.controllers):
        check_kind(kind, f"controllers[{i}]")
    for i, name in enumerate(cfg.scenarios):
        try:
            validate_scenario(load_scenario(name))
        except ConfigError as exc:
            raise ConfigError(f"scenarios[{i}]", f"{name}: {exc}") from None


def suite_kinds(cfg: SuiteConfig) -> list[str]:
    """The evaluated kinds in ladder order.

    Args:
        cfg: the suite.
    """
    return [k for k in CONTROLLER_KINDS if k in cfg.controllers]


# --- the tuned gains ------------------------------------------------------------------------
def _same(a: object, b: object) -> bool:
    """Two values of a controller field equal (None, a string or bool, or numbers equal
    element by element in the same shape).

    Args:
        a: one value.
        b: the other.
    """
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, (str, bool)) or isinstance(b, (str, bool)):
        return a == b
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float))


#: A gains file (``tune``'s ``best.yaml``) is a scenario that gives the tuned gains.
GAINS_FILE = FileKind("gains", (("controllers", "the tuned gains, as tune's best.yaml writes"),))


def _same_data(a: object, b: object) -> bool:
    """Two scenario sections equal as plain data (a scalar equals a per-joint list of
    that value: the loader broadcasts either).

    Args:
        a: one section (a dataclass of the scenario).
        b: the other.
    """

    def same(x: object, y: object) -> bool:
        if isinstance(x, dict) or isinstance(y, dict):
            return (
                isinstance(x, dict)
                and isinstance(y, dict)
                and x.keys() == y.keys()
                and all(same(x[k], y[k]) for k in x)
            )
        if x is None or y is None or isinstance(x, (str, bool)) or isinstance(y, (str, bool)):
            return x == y
        try:
            return bool(np.all(np.asarray(x, dtype=float) == np.asarray(y, dtype=float)))
        except ValueError:  # shapes that do not broadcast
            return False

    return same(config_json(a), config_json(b))


def _read_meta(meta_path: Path) -> typing.Optional[Meta]:
    """The ``best.json`` beside a gains file (None when there is none), checked to be a
    JSON object whose ``gains_scenario`` is a string and ``training`` holds lists of
    ``scenarios`` and ``seeds``.

    Args:
        meta_path: where the ``best.json`` would be.
    """
    if not meta_path.is_file():
        return None
    try:
        meta = json.loads(meta_path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ConfigError("--gains", f"cannot read {meta_path} as JSON: {str(exc)[:100]}") from None
    training = meta.get("training") if isinstance(meta, dict) else None
    if (
        not isinstance(meta, dict)
        or not isinstance(meta.get("gains_scenario"), str)
        or not isinstance(training, dict)
        or not isinstance(training.get("scenarios"), list)
        or not isinstance(training.get("seeds"), list)
    ):
        raise ConfigError(
            "--gains",
            f"{meta_path} is not the best.json tune writes (an object with gains_scenario "
            f"and training: {{scenarios, seeds}})",
        )
    return meta


def load_gains(path: typing.Union[str, Path]) -> tuple[Multipliers, typing.Optional[Meta]]:
    """The multipliers of a gains file (see the module docstring).

    Args:
        path: a scenario YAML holding tuned gains (``tune``'s ``best.yaml``).

    Returns:
        (multipliers, meta): kind -> {field: multiplier} for the gains that differ from
        the base scenario's, and the parsed ``best.json`` beside it (or None).

    Raises:
        ConfigError: the file does not load, a non-gain field differs, or a gain's ratio
            differs between joints.
    """
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.studies.tune_config import TUNABLE_FIELDS

    path = Path(path)
    if not path.is_file():
        what = "a folder" if path.is_dir() else "no file"
        raise ConfigError(
            "--gains", f"{checks.describe(str(path))} is {what}; give tune's best.yaml"
        )
    try:
        best = load_scenario(path, kind=GAINS_FILE)
    except ConfigError as exc:
        inner = "" if exc.field in ("scenario", "gains") else f" {exc.field}"
        raise ConfigError(f"--gains{inner}", exc.message) from None
    meta = _read_meta(path.with_suffix(".json"))
    base_name = meta["gains_scenario"] if meta else "paper"
    base = load_scenario(base_name)
    if not _same_data(best.plant, base.plant):
        raise ConfigError(
            f"--gains {path}: plant",
            f"differs from {base_name}'s plant: tuned gains transfer as multipliers of one "
            "arm's gains (give the best.yaml of a tune of this arm)",
        )
    multipliers: Multipliers = {}
    for kind in CONTROLLER_KINDS:
        bp, pp = getattr(best.controllers, kind), getattr(base.controllers, kind)
        for f in dataclasses.fields(ControllerParams):
            bv, pv = getattr(bp, f.name), getattr(pp, f.name)
            if _same(bv, pv):
                continue
            where = f"--gains {path}: controllers.{kind}.{f.name}"
            if f.name not in TUNABLE_FIELDS:
                raise ConfigError(
                    where, f"differs from {base_name}'s; evaluate transfers tunable gains only"
                )
            pv = np.asarray(pv, dtype=float)
            ratio = np.asarray(bv, dtype=float) / np.where(pv > 0, pv, np.nan)
            ratio = np.broadcast_to(ratio, np.broadcast_shapes(ratio.shape, (1,)))
            if not (
                np.all(np.isfinite(ratio))
                and np.all(ratio > 0)
                and np.allclose(ratio, ratio[0], rtol=1e-9)
            ):
                raise ConfigError(
                    where,
                    f"must be {base_name}'s value times one multiplier > 0 (the same on every "
                    f"joint), got {np.asarray(bv).tolist()} against {pv.tolist()}",
                )
            multipliers.setdefault(kind, {})[f.name] = float(ratio[0])
    return multipliers, meta


def tuned_point(multipliers: typing.Mapping[str, typing.Mapping[str, float]]) -> dict[str, float]:
    """The sweep point that applies the multipliers to a scenario's own gains.

    Args:
        multipliers: kind -> {gain: multiplier} (:func:`load_gains`).
    """
    return {
        f"scale.controllers.{kind}.{g}": m
        for kind, fields in multipliers.items()
        for g, m in fields.items()
    }


def _fingerprint(name: str) -> str:
    """The scenario ``name`` as sorted JSON without its name and duration (so that a
    training scenario renamed or run for another duration is still recognised).

    Args:
        name: a preset or a scenario YAML path.
    """
    from afsnc_drake.config.scenario import load_scenario

    d = config_json(load_scenario(name))
    d.pop("name")
    d.pop("duration")
    return json.dumps(d, sort_keys=True)


def check_held_out(
    suite: SuiteConfig, seeds: typing.Iterable[int], meta: typing.Optional[Meta]
) -> None:
    """Checks that no suite scenario and no seed was used in tuning.

    Args:
        suite: the :class:`SuiteConfig`.
        seeds: the evaluation seeds.
        meta: the ``best.json`` of the tune (None: nothing to check).

    Raises:
        ConfigError: a suite scenario is a training scenario, or a seed a training seed.
    """
    if meta is None:
        return
    training = meta["training"]
    prints = {_fingerprint(s): s for s in training["scenarios"]}
    for i, name in enumerate(suite.scenarios):
        if name in training["scenarios"] or _fingerprint(name) in prints:
            raise ConfigError(
                f"scenarios[{i}]", f"{name} was a training scenario of the tune: not held out"
            )
    shared = sorted(set(seeds) & set(training["seeds"]))
    if shared:
        raise ConfigError("--seeds", f"seeds {shared} were training seeds of the tune")


def check_seed_count(
    suite: SuiteConfig,
    num_seeds: int,
    multipliers: typing.Optional[typing.Mapping[str, typing.Mapping[str, float]]],
) -> None:
    """Refuses ``--seeds`` that make more runs per scenario than a sweep holds
    (:data:`~afsnc_drake.studies.sweep.config.MAX_RUNS`) or seeds beyond 2^31 - 1,
    before the seeds are listed.

    Args:
        suite: the suite.
        num_seeds: how many seeds, from ``suite.first_seed``.
        multipliers: the tuned gains (None: no tuned gain set, one run per kind and seed).

    Raises:
        ConfigError: naming ``--seeds``.
    """
    from afsnc_drake.studies.sweep.config import MAX_RUNS

    per_seed = len(suite_kinds(suite)) * (1 if multipliers is None else 2)
    if num_seeds * per_seed > MAX_RUNS:
        raise ConfigError(
            "--seeds",
            f"{num_seeds} seeds make {num_seeds * per_seed} runs per scenario, more than "
            f"{MAX_RUNS}; at most {MAX_RUNS // per_seed}",
        )
    last = suite.first_seed + num_seeds - 1
    if last > 2**31 - 1:
        raise ConfigError(
            "--seeds",
            f"with first_seed {suite.first_seed}, {num_seeds} seeds end at {last}, beyond "
            f"the largest seed 2^31 - 1",
        )
