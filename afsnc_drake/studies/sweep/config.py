"""The sweep file: its schema (:class:`SweepConfig`), its limits, the checks of its values
and sizes (:func:`check_sweep`, :func:`count_runs`), the command-line options of ``sweep``
and the expansion into parameter points and runs (see :mod:`afsnc_drake.studies.sweep`)."""

import dataclasses
import itertools
import math
import random as _random
import re
import typing

import numpy as np

from afsnc_drake.config import checks
from afsnc_drake.config.constraints import check_fields, spec
from afsnc_drake.config.params import (
    CONTROLLER_KINDS,
    PER_JOINT_FIELDS,
    SCALAR_PARAM_FIELDS,
    check_kind,
)
from afsnc_drake.config.params import STRUCTURE_FIELDS as PARAMS_STRUCTURE_FIELDS
from afsnc_drake.core.kinds import paper_kinds
from afsnc_drake.errors import ConfigError

RESULTS = "results.jsonl"
MANIFEST = "sweep.json"
SKIPPED = "results.skipped.txt"
#: What the local worker processes print (their stderr and stdout), appended.
WORKER_LOG = "workers.log"
SUMMARY_FILES = ("summary.json", "summary.md", "rms_distribution.png")
#: Version of the manifest's layout.
MANIFEST_VERSION = 2

#: Most runs in one sweep (a study beyond this is several sweeps); also the bound of each
#: list and count of the sweep file.
MAX_RUNS = 100_000
#: Parameter points checked one by one before the sweep starts (beyond this, each value
#: of each parameter is checked, and a point whose combination is invalid is a run error).
MAX_CHECKED_POINTS = 2000
#: Diagrams a worker builds before it is replaced by a fresh process.
MAX_DIAGRAMS_PER_WORKER = 200
#: Default seconds after which a run is stopped (and recorded as an error).
RUN_TIMEOUT = 3600.0
#: Default seconds without a Dask scheduler or worker before the sweep gives up.
WORKER_TIMEOUT = 60.0
#: Tries of a run whose worker process died (the first and one more).
ATTEMPTS = 2

#: Controller fields a sweep may vary (the real-valued ones); those in STRUCTURE_FIELDS
#: need a new diagram.
NUMERIC_CONTROLLER_FIELDS = (*PER_JOINT_FIELDS, "num_centers", *SCALAR_PARAM_FIELDS)
STRUCTURE_FIELDS = PARAMS_STRUCTURE_FIELDS


class SweepError(RuntimeError):
    """A sweep that could not finish (the scheduler or every worker gone, workers that
    cannot start): the finished runs are on disk; the command line exits with 1."""


@dataclasses.dataclass
class RandomRange:
    """A parameter drawn uniformly from [low, high] (log-uniformly with ``log``)."""

    low: float = 0.0
    high: float = 1.0
    log: bool = False


@dataclasses.dataclass
class RandomSample:
    """``count`` random parameter points drawn from ``parameters`` with ``seed``."""

    count: int = spec(0, kind="integer", low=0, high=MAX_RUNS)
    seed: int = spec(0, kind="integer", low=0)
    parameters: typing.Dict[str, RandomRange] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class SweepConfig:
    """A sweep file (see the module docstring).

    Attributes:
        scenario: preset name or scenario YAML path (relative to the sweep file).
        duration: optional override of the scenario's duration (s).
        controllers: controller kinds to run (default: the paper's four; any registered
            kind, e.g. ``ctc`` or ``pd``).
        seeds: seeds to run (each point with each seed).
        num_seeds: if > 0, the seeds are 0 .. num_seeds - 1 (instead of ``seeds``).
        initial_q_std: std (rad) of the per-seed Gaussian perturbation of q(0).
        grid: parameter -> list of values; the sweep takes their cartesian product.
        random: a random sample of parameter points.
        points: explicit parameter points (parameter -> value), each combined with every
            grid point and random sample.
        true_f: compute the true f(x) after each run and record ``f_error_rms``.
        extra_metrics: optional ``"module:function"``, called with each run's
            SimulationResult in the worker; its dict is added to the record's metrics.
    """

    scenario: str = spec(
        "paper", kind="text", what="a preset name or a scenario file", allow_empty=False
    )
    duration: typing.Optional[float] = spec(None, kind="period", optional=True)
    controllers: typing.List[str] = dataclasses.field(default_factory=lambda: list(paper_kinds()))
    seeds: typing.List[int] = dataclasses.field(default_factory=lambda: [0])
    num_seeds: int = spec(0, kind="integer", low=0, high=MAX_RUNS)
    initial_q_std: float = spec(0.0, low=0.0, high=1.0)
    grid: typing.Dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    random: RandomSample = dataclasses.field(default_factory=RandomSample)
    # (dict, not typing.Dict, inside a List: yaml_load_typed cannot instantiate typing.Dict)
    points: typing.List[dict[str, float]] = dataclasses.field(default_factory=list)
    true_f: bool = False
    extra_metrics: typing.Optional[str] = None


#: Prefix of a parameter key whose value multiplies the scenario's own value.
SCALE_PREFIX = "scale."


def parse_key(key: str, field: str = "grid") -> tuple:
    """Splits a parameter key into (target, kind or None, field name); a ``scale.``
    prefix is accepted (see :data:`SCALE_PREFIX`) and not part of the result."""
    name = (
        key[len(SCALE_PREFIX) :] if isinstance(key, str) and key.startswith(SCALE_PREFIX) else key
    )
    parts = name.split(".") if isinstance(name, str) else []
    if len(parts) == 2 and parts[0] == "controller" and parts[1] in NUMERIC_CONTROLLER_FIELDS:
        return "controller", None, parts[1]
    if (
        len(parts) == 3
        and parts[0] == "controllers"
        and parts[1] in CONTROLLER_KINDS
        and parts[2] in NUMERIC_CONTROLLER_FIELDS
    ):
        return "controller", parts[1], parts[2]
    if len(parts) == 2 and parts[0] == "disturbance":
        return "disturbance", None, parts[1]
    raise ConfigError(
        f"{field}.{str(key)[:80]}",
        "unknown parameter; accepted: controller.<field>, "
        "controllers.<kind>.<field> (fields: "
        f"{', '.join(NUMERIC_CONTROLLER_FIELDS)}) or disturbance.<field>",
    )


def check_sweep(cfg):
    """Checks the values and sizes of a :class:`SweepConfig` (raises ConfigError naming the
    field); the scenario and the parameters' values are checked by :func:`load_sweep`."""
    checks.instance(cfg, SweepConfig, "sweep")
    checks.instance(cfg.random, RandomSample, "random")
    check_fields(cfg)  # each field's own constraint, beside it (random's too)
    if not isinstance(cfg.controllers, list) or not cfg.controllers:
        raise ConfigError("controllers", "must list at least one controller kind")
    for i, kind in enumerate(cfg.controllers):
        check_kind(kind, f"controllers[{i}]")
    if len(set(cfg.controllers)) != len(cfg.controllers):
        raise ConfigError("controllers", "lists a kind twice")
    if cfg.num_seeds == 0:
        if not isinstance(cfg.seeds, list) or not cfg.seeds or len(cfg.seeds) > MAX_RUNS:
            raise ConfigError("seeds", f"must list 1 to {MAX_RUNS} seeds")
        for i, seed in enumerate(cfg.seeds):
            checks.integer(seed, f"seeds[{i}]", low=0, high=2**31 - 1)
        if len(set(cfg.seeds)) != len(cfg.seeds):
            raise ConfigError("seeds", "must be distinct integers >= 0 (at least one)")
    if not isinstance(cfg.grid, dict):
        raise ConfigError("grid", f"must be a mapping, got {checks.describe(cfg.grid)}")
    for key, values in list(cfg.grid.items()):
        _, _, field = parse_key(key)
        path = f"grid.{key}"
        if isinstance(values, (list, tuple)) or (
            isinstance(values, np.ndarray) and values.ndim == 1
        ):
            if len(values) == 0:
                raise ConfigError(path, "must be a non-empty list of finite numbers")
            if len(values) > MAX_RUNS:
                raise ConfigError(path, f"must list at most {MAX_RUNS} values, got {len(values)}")
            cfg.grid[key] = values = checks.vector(values, len(values), path, "each")
        else:
            raise ConfigError(
                path, f"must be a non-empty list of finite numbers, got {checks.describe(values)}"
            )
        if field == "num_centers" and np.any(values != np.round(values)):
            raise ConfigError(path, f"must list integers, got {checks.describe(values.tolist())}")
    r = cfg.random
    if r.count > 0 and not r.parameters:
        raise ConfigError("random.parameters", "must name at least one parameter")
    for key, rng in r.parameters.items():
        parse_key(key, "random.parameters")
        path = f"random.parameters.{key}"
        if key in cfg.grid:
            raise ConfigError(path, "is also a grid parameter")
        low = checks.number(rng.low, f"{path}.low")
        high = checks.number(rng.high, f"{path}.high")
        if low > high:
            raise ConfigError(path, f"needs finite low <= high, got [{low:g}, {high:g}]")
        if checks.boolean(rng.log, f"{path}.log") and low <= 0:
            raise ConfigError(f"{path}.low", "must be > 0 with log: true")
    if len(cfg.points) > MAX_RUNS:
        raise ConfigError("points", f"must list at most {MAX_RUNS} points, got {len(cfg.points)}")
    for i, point in enumerate(cfg.points):
        for key, value in point.items():
            parse_key(key, f"points[{i}]")
            if key in cfg.grid or key in r.parameters:
                raise ConfigError(f"points[{i}].{key}", "is also a grid or random parameter")
            checks.number(value, f"points[{i}].{key}")
    if cfg.extra_metrics is not None and (
        not isinstance(cfg.extra_metrics, str) or ":" not in cfg.extra_metrics
    ):
        raise ConfigError(
            "extra_metrics",
            f"must be 'module:function', got {checks.describe(cfg.extra_metrics)}",
        )
    count_runs(cfg)  # the sizes


def count_runs(cfg):
    """The number of runs of a sweep, computed without expanding it.

    Raises:
        ConfigError: more than :data:`MAX_RUNS` runs, naming the field that multiplies
            them beyond it.
    """
    total = 1
    for key, values in cfg.grid.items():
        total *= len(values)
        if total > MAX_RUNS:
            raise ConfigError(
                "grid", f"has more than {MAX_RUNS} points (at grid.{key}); split the study"
            )
    if cfg.points:
        total *= len(cfg.points)
    if cfg.random.count > 0:
        total *= cfg.random.count
    if total > MAX_RUNS:
        raise ConfigError("random.count", f"makes {total} points, more than {MAX_RUNS} runs")
    total *= len(cfg.controllers)
    seeds = cfg.num_seeds if cfg.num_seeds > 0 else len(cfg.seeds)
    total *= seeds
    if total > MAX_RUNS:
        field = "num_seeds" if cfg.num_seeds > 0 else "seeds"
        raise ConfigError(
            field, f"makes {total} runs, more than {MAX_RUNS}; split the study into sweeps"
        )
    return total


def check_scheduler_address(address):
    """Checks a Dask scheduler address: ``[scheme://]host[:port]`` with a scheme of tcp,
    tls, ws, wss, ucx or inproc, a host without spaces and a port in 1..65535.

    Raises:
        ConfigError: naming ``--scheduler``.
    """
    pattern = r"(?:(tcp|tls|ws|wss|ucx|inproc)://)?(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.\-]+)(?::(\d+))?"
    match = re.fullmatch(pattern, address or "")
    port = match.group(3) if match else None
    if match is None or (port is not None and not 1 <= int(port) <= 65535):
        raise ConfigError(
            "--scheduler",
            "must be a Dask scheduler address such as tcp://127.0.0.1:8786, got "
            f"{checks.describe(address)}",
        )
    return address


def check_sweep_options(args):
    """Checks the command-line options of ``sweep`` (before the sweep file is read).

    Args:
        args: the parsed arguments (``out``, ``workers``, ``backend``, ``scheduler``,
            ``run_timeout``, ``worker_memory``, ``worker_timeout``).
    """
    from afsnc_drake.config.paths import validate_output_folder

    validate_output_folder(args.out)
    if args.workers is not None:
        checks.integer(args.workers, "--workers", low=1, high=1024)
    if args.scheduler is not None:
        if args.backend != "dask":
            raise ConfigError("--scheduler", "needs --backend dask")
        check_scheduler_address(args.scheduler)
    for option, value in (
        ("--run-timeout", args.run_timeout),
        ("--worker-timeout", args.worker_timeout),
    ):
        if value is not None:
            checks.number(value, option, low=0.0, low_open=True)
    if args.worker_memory is not None:
        checks.number(args.worker_memory, "--worker-memory", low=256.0)


def sweep_seeds(cfg):
    """The seeds of a sweep."""
    return list(range(cfg.num_seeds)) if cfg.num_seeds > 0 else [int(s) for s in cfg.seeds]


def parameter_points(cfg):
    """The parameter points: grid product x random sample, each a {key: value} dict."""
    keys = list(cfg.grid)
    grid = [
        dict(zip(keys, (float(v) for v in combo)))
        for combo in itertools.product(*(np.asarray(cfg.grid[k]) for k in keys))
    ]
    if cfg.points:
        grid = [{**dict(p), **g} for p in cfg.points for g in grid]
    r = cfg.random
    if r.count == 0:
        return grid
    rng = _random.Random(r.seed)
    samples = []
    for _ in range(r.count):
        point = {}
        for key, rr in r.parameters.items():
            if rr.log:
                point[key] = math.exp(rng.uniform(math.log(rr.low), math.log(rr.high)))
            else:
                point[key] = rng.uniform(rr.low, rr.high)
        samples.append(point)
    return [{**g, **s} for g in grid for s in samples]


def expand_runs(cfg):
    """Every run of the sweep as a plain dict (picklable; ids stable across resumes)."""
    count_runs(cfg)
    runs = []
    for p_index, point in enumerate(parameter_points(cfg)):
        for kind in cfg.controllers:
            for seed in sweep_seeds(cfg):
                runs.append(
                    {
                        "id": f"{kind}/p{p_index}/s{seed}",
                        "controller": kind,
                        "point_index": p_index,
                        "point": point,
                        "seed": seed,
                    }
                )
    return runs
