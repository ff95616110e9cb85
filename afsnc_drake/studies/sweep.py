"""Monte Carlo and parameter sweeps: ``afsnc-drake sweep SWEEP.yaml --out DIR``.

A sweep runs every controller of the sweep file at every parameter point (a grid and/or a
random sample) and every seed, in parallel over local worker processes or on a Dask
cluster, and appends each finished run to ``DIR/results.jsonl`` at once (one JSON object a
line, flushed), so that an interrupted sweep loses no finished run and ``--resume`` skips
them. At the end it writes ``DIR/summary.md``, ``DIR/summary.json`` and
``DIR/rms_distribution.png`` (together: all or none).

The sweep file (YAML; every field optional)::

    scenario: paper              # preset or YAML path (relative to the sweep file)
    duration: 2.0                # overrides the scenario's duration (s)
    controllers: [smc, nnsmc, nnsmac, afsnc]
    seeds: [0, 1, 2]             # or  num_seeds: 50  (seeds 0..49)
    initial_q_std: 0.01          # per seed: q(0) += N(0, std^2) per joint (rad)
    grid:                        # the cartesian product of these lists
      controller.k1: [10, 15, 20]            # the run's own controller
      controllers.afsnc.phi2: [1, 3]         # only AFSNC runs
      disturbance.amplitude: [0.2, 0.4]      # a field of the scenario's disturbance
    random:                      # each grid point is combined with each sample
      count: 20
      seed: 0
      parameters:
        controller.k2: {low: 0.5, high: 2.0}
        disturbance.offset: {low: 0.3, high: 0.7, log: false}
    points:                      # explicit points, each combined with the grid and sample
      - {scale.controller.k1: 2.0}           # scale.<key>: multiply the scenario's value
    true_f: false                # compute f(x) of eq. (15) and record f_error_rms
    extra_metrics: null          # "module:function" called with each SimulationResult in
                                 # the worker; the dict it returns joins the record's metrics

A parameter value is one number, applied to every joint (``num_centers`` takes integers
in a grid; a random one is rounded); with the ``scale.`` prefix it multiplies the
scenario's own value (per joint), so one point fits arms whose gains differ per joint
(THEORY.md section 13). What a seed does: it seeds the scenario's random
sources (the ``!Uniform`` disturbance, the sensor noise of ``faults``: seed 0 keeps the
scenario's own seeds, seed k shifts them by 7919 k) and draws the perturbation of q(0)
when ``initial_q_std > 0``.

Checked before anything runs (bad input: one line naming the field, exit 2): the file's
keys and types (with paths such as ``grid.controller.k1``), duplicate keys, sizes (at
most :data:`MAX_RUNS` runs in all, each list and count included), the scenario with the
duration applied (against its model, parsed once here), every grid value and both ends of
every random range in the field it sets, and every parameter point when there are at
most :data:`MAX_CHECKED_POINTS` of them.

Runs never hang the sweep and never mix studies:

- a local worker process that dies while it runs (killed, out of memory) is replaced;
  its run is tried once more on a fresh worker and then recorded as an error; a run
  still going after ``run_timeout`` is stopped and recorded as an error;
- workers are recycled: each exits after building :data:`MAX_DIAGRAMS_PER_WORKER`
  diagrams (Drake keeps the Python systems of a dropped diagram alive, about 1.4 MB each)
  and a fresh one takes over, so the memory of a worker stays bounded over any sweep;
  ``worker_memory_mb`` also sets each worker's address-space limit, so that a run that
  needs more fails alone (MemoryError) instead of waking the OOM killer;
- on Dask each worker runs the sweep's runs in a child process of its own (the same
  recycling and retry as locally, so a run that kills its process does not kill the Dask
  worker); a Dask worker that dies anyway (Dask's ``KilledWorker``) makes its run an
  error, not the sweep's end; with no scheduler, or no worker, for ``worker_timeout``
  seconds the sweep stops with an error (the finished runs are on disk: ``--resume``);
- ``DIR/sweep.json`` holds the sweep's configuration and the SHA-256 of every file the
  study reads (the scenario, the model, warm-start weights), and each record the study's
  id: ``--resume`` refuses a folder of another study, or one whose files changed;
- a garbled line of results.jsonl is reported by its line number, moved to
  ``results.skipped.txt`` and its run done again; a damaged sweep.json is rewritten when
  every record belongs to this study;
- the command exits with 1 when any run ended as an error.

Reuse of diagrams. Each worker builds one diagram per *structure* and reuses it
(``run_loop`` resets the context and the integrator): the structure is everything but
the controller gains. Gains change through
:meth:`~afsnc_drake.systems.controllers.SlidingModeControllerBase.set_params` (the parameters of
each run's context); ``num_centers`` (and ``delay_compensation``, ``initial_weights``),
the disturbance parameters and the duration are structure (a new diagram, cached per
worker).
"""

import collections
import copy
import dataclasses
import hashlib
import itertools
import json
import math
import multiprocessing.connection
import os
import random as _random
import re
import signal
import sys
import threading
import time
import types
import typing
import warnings
from pathlib import Path

import numpy as np

from afsnc_drake.config import checks
from afsnc_drake.config.params import (
    CONTROLLER_KINDS,
    PER_JOINT_FIELDS,
    SCALAR_PARAM_FIELDS,
    ControllerParams,
    check_kind,
)
from afsnc_drake.config.params import STRUCTURE_FIELDS as PARAMS_STRUCTURE_FIELDS
from afsnc_drake.errors import ConfigError, SimulationDiverged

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

    count: int = 0
    seed: int = 0
    parameters: typing.Dict[str, RandomRange] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class SweepConfig:
    """A sweep file (see the module docstring).

    Attributes:
        scenario: preset name or scenario YAML path (relative to the sweep file).
        duration: optional override of the scenario's duration (s).
        controllers: controller kinds to run.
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

    scenario: str = "paper"
    duration: typing.Optional[float] = None
    controllers: typing.List[str] = dataclasses.field(
        default_factory=lambda: list(CONTROLLER_KINDS)
    )
    seeds: typing.List[int] = dataclasses.field(default_factory=lambda: [0])
    num_seeds: int = 0
    initial_q_std: float = 0.0
    grid: typing.Dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    random: RandomSample = dataclasses.field(default_factory=RandomSample)
    # (dict, not typing.Dict, inside a List: yaml_load_typed cannot instantiate typing.Dict)
    points: typing.List[dict[str, float]] = dataclasses.field(default_factory=list)
    true_f: bool = False
    extra_metrics: typing.Optional[str] = None


# --- loading and checking ---------------------------------------------------------------------
def load_sweep(path):
    """Loads and checks a sweep file (see the module docstring for what is checked); the
    scenario path becomes absolute.

    Raises:
        ConfigError: bad YAML, unknown keys, values out of range or a scenario that does
            not resolve, naming the field.
    """
    from pydrake.common.yaml import yaml_load_typed

    from afsnc_drake.config.scenario import PRESETS, _yaml_message, read_document
    from afsnc_drake.config.schema_check import check_document

    path = Path(path)
    if not path.is_file():
        raise ConfigError("sweep", f"no sweep file {checks.describe(str(path))}")
    text, raw = read_document(path, "sweep")
    check_document(raw, SweepConfig)
    try:
        cfg = yaml_load_typed(schema=SweepConfig, data=text, defaults=SweepConfig())
    except Exception as exc:  # what the structure check does not know about
        raise ConfigError("sweep", f"{path}: {_yaml_message(exc)}") from None
    if cfg.scenario not in PRESETS and not os.path.isabs(cfg.scenario):
        candidate = path.parent / cfg.scenario
        if candidate.is_file():
            cfg.scenario = str(candidate.resolve())
    check_sweep(cfg)
    _study(cfg)  # the scenario and every value, against the model
    return cfg


#: Prefix of a parameter key whose value multiplies the scenario's own value.
SCALE_PREFIX = "scale."


def _parse_key(key, field="grid"):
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
    checks.text(cfg.scenario, "scenario", "a preset name or a scenario file", allow_empty=False)
    if not isinstance(cfg.controllers, list) or not cfg.controllers:
        raise ConfigError("controllers", "must list at least one controller kind")
    for i, kind in enumerate(cfg.controllers):
        check_kind(kind, f"controllers[{i}]")
    if len(set(cfg.controllers)) != len(cfg.controllers):
        raise ConfigError("controllers", "lists a kind twice")
    checks.integer(cfg.num_seeds, "num_seeds", low=0, high=MAX_RUNS)
    if cfg.num_seeds == 0:
        if not isinstance(cfg.seeds, list) or not cfg.seeds or len(cfg.seeds) > MAX_RUNS:
            raise ConfigError("seeds", f"must list 1 to {MAX_RUNS} seeds")
        for i, seed in enumerate(cfg.seeds):
            checks.integer(seed, f"seeds[{i}]", low=0, high=2**31 - 1)
        if len(set(cfg.seeds)) != len(cfg.seeds):
            raise ConfigError("seeds", "must be distinct integers >= 0 (at least one)")
    if cfg.duration is not None:
        checks.period(cfg.duration, "duration")
    checks.number(cfg.initial_q_std, "initial_q_std", low=0.0, high=1.0)
    if not isinstance(cfg.grid, dict):
        raise ConfigError("grid", f"must be a mapping, got {checks.describe(cfg.grid)}")
    for key, values in list(cfg.grid.items()):
        _, _, field = _parse_key(key)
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
    checks.instance(r, RandomSample, "random")
    checks.integer(r.count, "random.count", low=0, high=MAX_RUNS)
    checks.integer(r.seed, "random.seed", low=0)
    if r.count > 0 and not r.parameters:
        raise ConfigError("random.parameters", "must name at least one parameter")
    for key, rng in r.parameters.items():
        _parse_key(key, "random.parameters")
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
            _parse_key(key, f"points[{i}]")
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
    from afsnc_drake.model.validation import validate_output_folder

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


def _config_json(cfg):
    def conv(x):
        if isinstance(x, np.ndarray):
            return x.tolist()
        if dataclasses.is_dataclass(x):
            return {k: conv(v) for k, v in dataclasses.asdict(x).items()}
        if isinstance(x, dict):
            return {k: conv(v) for k, v in x.items()}
        return x

    return conv(cfg)


# --- the study: the scenario, its files and the values, checked once ---------------------------
@dataclasses.dataclass
class Study:
    """A checked sweep: its configuration, the resolved base scenario and the files it
    reads, with their hashes.

    Attributes:
        config: the configuration as plain data (what workers get).
        resolved: the :class:`~afsnc_drake.model.validation.ResolvedScenario` of the scenario
            with the sweep's duration.
        files: role -> {"path", "sha256"} of every file the study reads.
        study_id: a hash of the configuration and the files' hashes.
    """

    config: dict
    resolved: object
    files: dict
    study_id: str


def _sha256(path):
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _study(cfg):
    """Checks the sweep's scenario (with its duration) against the model, and every value
    of every parameter in the field it sets; returns the :class:`Study` (cached on
    ``cfg`` while its configuration is unchanged)."""
    config = _config_json(cfg)
    cached = getattr(cfg, "_checked_study", None)
    if cached is not None and cached.config == config:
        return cached
    from afsnc_drake.config.scenario import PRESET_DIR, PRESETS
    from afsnc_drake.model.validation import resolve_scenario

    scenario = _load_base(config)
    resolved = resolve_scenario(scenario)
    _check_values(cfg, scenario, resolved)
    scenario_file = (
        PRESET_DIR / f"{cfg.scenario}.yaml" if cfg.scenario in PRESETS else Path(cfg.scenario)
    )
    files = {"scenario": scenario_file, "model": Path(resolved.plant.model)}
    for kind, params in resolved.controllers.items():
        if params.initial_weights is not None:
            files[f"controllers.{kind}.initial_weights"] = Path(params.initial_weights)
    files = {role: {"path": str(p), "sha256": _sha256(p)} for role, p in files.items()}
    digest = hashlib.sha256(
        json.dumps(
            {"config": config, "files": {r: f["sha256"] for r, f in files.items()}}, sort_keys=True
        ).encode()
    ).hexdigest()[:16]
    study = Study(config, resolved, files, digest)
    cfg._checked_study = study
    return study


def _load_base(config):
    from afsnc_drake.config.scenario import load_scenario

    try:
        scenario = load_scenario(config["scenario"])
    except ConfigError as exc:
        if exc.field == "scenario":
            raise ConfigError("scenario", exc.message) from None
        raise ConfigError(exc.field, f"{exc.message} (in the sweep's scenario)") from None
    if config["duration"] is not None:
        scenario.duration = float(config["duration"])
    return scenario


def _with_value(scenario, kind, key, value):
    """``scenario`` (a copy) with the parameter ``key`` set to ``value`` for a ``kind`` run
    (None when the key does not apply to that kind)."""
    target, only_kind, field = _parse_key(key)
    scale = isinstance(key, str) and key.startswith(SCALE_PREFIX)
    sc = copy.deepcopy(scenario)
    if target == "controller":
        if only_kind is not None and only_kind != kind:
            return None
        params = getattr(sc.controllers, kind)
        if scale:  # the scenario's own value (per joint) times the multiplier
            value = np.asarray(getattr(params, field), dtype=float) * float(value)
        setattr(
            params,
            field,
            int(round(float(value))) if field == "num_centers" else np.array(value, float),
        )
        return sc
    dist = sc.disturbance
    names = [f.name for f in dataclasses.fields(dist)] if dataclasses.is_dataclass(dist) else []
    if field not in names:
        raise ConfigError(
            key,
            f"the scenario's disturbance ({type(dist).__name__}) has no field {field}"
            + (f"; its fields: {', '.join(names)}" if names else ""),
        )
    old = getattr(dist, field)
    if scale:
        new = np.asarray(old, dtype=float) * float(value)
        new = new if np.ndim(old) else type(old)(new)
    else:
        new = np.full(np.shape(old), float(value)) if np.ndim(old) else type(old)(value)
    setattr(dist, field, new)
    return sc


def _resolve_for(scenario, kind, resolved):
    """The run's controller and disturbance resolved (the sections a parameter sets)."""
    from afsnc_drake.config.params import resolve_params, with_actuator_limit
    from afsnc_drake.model.validation import resolve_disturbance

    n = resolved.num_joints
    params = with_actuator_limit(getattr(scenario.controllers, kind), resolved.faults.torque_limit)
    resolve_params(params, n, f"controllers.{kind}")
    resolve_disturbance(scenario.disturbance, n, resolved.duration)


def _check_values(cfg, scenario, resolved):
    """Every grid value and both ends of every random range, each alone in the field it
    sets; then every point (up to :data:`MAX_CHECKED_POINTS`) as a whole."""
    singles = [(f"grid.{k}", k, float(v)) for k, vs in cfg.grid.items() for v in vs]
    for key, rng in cfg.random.parameters.items():
        for end in ("low", "high"):
            singles.append((f"random.parameters.{key}.{end}", key, float(getattr(rng, end))))
    for path, key, value in singles:
        field = key.split(".")[-1]
        for kind in cfg.controllers:
            try:
                sc = _with_value(scenario, kind, key, value)
                if sc is not None:
                    _resolve_for(sc, kind, resolved)
            except ConfigError as exc:
                own = exc.field == key or exc.field.endswith(f".{field}")
                detail = exc.message if own else f"{exc.field}: {exc.message}"
                raise ConfigError(path, f"value {value:g}: {detail}") from None
    if not cfg.grid and not cfg.random.count:
        return
    for i, point in enumerate(parameter_points(cfg)[:MAX_CHECKED_POINTS]):
        if len(point) < 2:
            break  # single parameters were checked above
        for kind in cfg.controllers:
            sc = scenario
            for key, value in point.items():
                sc = _with_value(sc, kind, key, value) or sc
            try:
                _resolve_for(sc, kind, resolved)
            except ConfigError as exc:
                shown = ", ".join(f"{k}: {v:g}" for k, v in point.items())
                raise ConfigError(
                    exc.field, f"{exc.message} (at sweep point {i}: {shown})"
                ) from None


# --- one run (in a worker) ------------------------------------------------------------------
_CACHE = {}  # structure key -> (loop, base seeds), per worker process
_CACHE_SIZE = 16
_SCENARIOS = {}
_NO_MEMORY = "MemoryError: the run needed more memory than its worker may use (--worker-memory)"
#: Diagrams this process has built (a worker is replaced after MAX_DIAGRAMS_PER_WORKER).
_BUILDS = [0]


def _base_scenario(config):
    key = (config["scenario"], config["duration"])
    if key not in _SCENARIOS:
        _SCENARIOS[key] = _load_base(config)
    return _SCENARIOS[key]


def _apply_point(cfg_json, run):
    """The run's scenario (a fresh copy) with the point's parameters applied."""
    from afsnc_drake.config.params import default_params

    sc = _base_scenario(cfg_json)
    kind = run["controller"]
    for key, value in run["point"].items():
        sc = _with_value(sc, kind, key, value) or sc
    if sc is _base_scenario(cfg_json):
        sc = copy.deepcopy(sc)
    params = getattr(sc.controllers, kind)
    if not isinstance(params, ControllerParams):
        params = default_params(kind)
        setattr(sc.controllers, kind, params)
    return sc, params


def _structure_key(sc, kind, params):
    """Everything that needs a new diagram: the scenario without the controller gains."""
    from afsnc_drake.files.outputs import _jsonable

    d = dataclasses.asdict(sc)
    d.pop("controllers")
    d.pop("initial_state")
    d["disturbance_type"] = type(sc.disturbance).__name__
    d["controller"] = {"kind": kind, **{f: _jsonable(getattr(params, f)) for f in STRUCTURE_FIELDS}}
    return json.dumps(_jsonable(d), sort_keys=True)


def _get_loop(sc, kind, params):
    from afsnc_drake.loop.assembly import build_closed_loop

    key = _structure_key(sc, kind, params)
    hit = _CACHE.pop(key, None)
    if hit is None:
        loop = build_closed_loop(sc, kind)
        _BUILDS[0] += 1
        hit = (loop, [seed for _, seed in loop.random_sources])
    _CACHE[key] = hit  # most recently used last
    while len(_CACHE) > _CACHE_SIZE:  # (an evicted diagram is leaked by Drake)
        _CACHE.pop(next(iter(_CACHE)))
    return hit


def _rss_mb():
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run_one(cfg_json, run):
    """Runs one run spec; returns the JSON-able record written to results.jsonl.

    Args:
        cfg_json: the sweep config as plain data (:func:`_config_json`).
        run: one item of :func:`expand_runs`.
    """
    from afsnc_drake.loop import simulation

    t0 = time.perf_counter()
    record = {
        "id": run["id"],
        "controller": run["controller"],
        "seed": run["seed"],
        "point_index": run["point_index"],
        "point": run["point"],
    }
    try:
        sc, params = _apply_point(cfg_json, run)
        loop, base_seeds = _get_loop(sc, run["controller"], params)
        # A fresh Simulator per run (0.6 ms): run_loop resets the integrator too, but a
        # fresh one also starts from Drake's default integrator settings.
        from pydrake.systems.analysis import Simulator

        simulator = Simulator(loop.diagram)
        # The run's gains go into this simulator's context (run_loop keeps them); as
        # add_closed_loop does, a controller without a limit of its own gets the
        # actuator's.
        from afsnc_drake.config.params import with_actuator_limit

        limit = loop.resolved.faults.torque_limit
        run_params = loop.controller.set_params(
            with_actuator_limit(params, limit), simulator.get_mutable_context()
        )
        seed = int(run["seed"])
        # The structure's values (resolved when its diagram was built) with this run's
        # scenario, gains (checked by set_params) and initial state.
        controllers = {**loop.resolved.controllers, run["controller"]: run_params}
        resolved = dataclasses.replace(
            loop.resolved, source=sc, controllers=types.MappingProxyType(controllers)
        ).with_initial_state(q=sc.initial_state.q, v=sc.initial_state.v)
        q0 = np.array(resolved.initial_state.q, dtype=float)
        if cfg_json["initial_q_std"] > 0:
            q0 += np.random.default_rng(seed).normal(0.0, cfg_json["initial_q_std"], len(q0))
        sc.initial_state.q = q0
        loop.scenario = sc
        loop.resolved = resolved.with_initial_state(q=q0)
        # Seed 0 keeps the scenario's own seeds; seed k shifts each source's seed by k.
        loop.random_sources = [
            (src, (base + 7919 * seed) % (2**31))
            for (src, _), base in zip(loop.random_sources, base_seeds)
        ]
        with warnings.catch_warnings():
            # Metrics over t >= 2 s of a shorter run are NaN (written as null).
            warnings.simplefilter("ignore", RuntimeWarning)
            # Without true_f only tracking metrics are kept; f is of use only beside a
            # network's estimate.
            true_f = bool(cfg_json.get("true_f")) and loop.controller.USES_NETWORK
            result = simulation.run_checked(loop, simulator, true_f=true_f)
        m = result.metrics
        finite = bool(np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau)))
        keys = ("rms", "rms_late", "peak_tau", "wall_time_s", "control_step")
        metrics = {k: m[k] for k in keys + (("f_error_rms",) if cfg_json.get("true_f") else ())}
        if cfg_json.get("extra_metrics"):
            metrics.update(_extra_metrics(cfg_json["extra_metrics"])(result))
        record.update(
            status="ok" if finite else "diverged",
            metrics=metrics,
            message=None if finite else "non-finite state or torque",
        )
    except SimulationDiverged as exc:
        record.update(status="diverged", metrics=None, message=str(exc))
    except ConfigError as exc:
        record.update(status="error", metrics=None, message=str(exc)[:500])
    except MemoryError:
        record.update(status="error", metrics=None, message=_NO_MEMORY)
    except Exception as exc:  # a run that fails must not stop the sweep
        record.update(
            status="error",
            metrics=None,
            message=f"{type(exc).__name__}: {(str(exc).splitlines() or [''])[0][:300]}",
        )
    record["worker_pid"] = os.getpid()
    record["worker_rss_mb"] = round(_rss_mb(), 1)
    record["worker_diagrams"] = _BUILDS[0]
    record["run_wall_s"] = time.perf_counter() - t0
    from afsnc_drake.files.outputs import _jsonable

    return _jsonable(record)


def _extra_metrics(name):
    """The function ``module:function`` of ``SweepConfig.extra_metrics``."""
    import importlib

    module, _, function = name.partition(":")
    return getattr(importlib.import_module(module), function)


# --- worker processes -----------------------------------------------------------------------
def _watch_parent(parent_pid):
    while True:
        time.sleep(0.5)
        if os.getppid() != parent_pid:  # the sweep process died (e.g. kill -9)
            os._exit(1)


#: Exit status of a worker that could not start within its memory limit.
_EXIT_NO_MEMORY = 97


def _worker_entry(read_fd, write_fd, parent_pid, settings_json):
    """The start of a worker process (``python -c`` of :class:`_Child`): wraps its two
    pipe ends as multiprocessing Connections and serves runs (:func:`_child_main`)."""
    from multiprocessing.connection import Connection

    settings = json.loads(settings_json)
    sys.path[:0] = [p for p in settings.pop("sys_path") if p not in sys.path]
    _child_main(
        Connection(read_fd, writable=False),
        Connection(write_fd, readable=False),
        parent_pid,
        settings,
    )


def _child_main(tasks, results, parent_pid, settings):
    """A worker process: runs the runs it is sent, one at a time, and exits after
    ``max_diagrams`` diagrams (its memory then goes back to the system)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the sweep process's
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    try:
        if settings.get("memory_mb"):
            import resource

            limit = int(settings["memory_mb"] * 2**20)
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        from afsnc_drake.loop import simulation  # noqa: F401  (imported once, before the first run)

        results.send(("ready", os.getpid()))
    except MemoryError:
        os._exit(_EXIT_NO_MEMORY)
    while True:
        try:
            task = tasks.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        cfg_json, run = task
        try:
            record = run_one(cfg_json, run)
        except MemoryError:
            record = _failed_record(run, _NO_MEMORY, 1)
        except BaseException as exc:  # run_one records its own errors; this is a bug
            record = _failed_record(run, f"{type(exc).__name__}: {str(exc)[:300]}", 1)
        done = _BUILDS[0] >= settings["max_diagrams"]
        try:
            results.send(("result", record, done))
        except (BrokenPipeError, OSError):
            return
        if done:
            return


class _Child:
    """One worker process (a ``python`` subprocess talking over two pipes, so that a
    daemonic process such as a Dask worker can have one too) and the run it holds.

    Args:
        settings: ``max_diagrams`` and ``memory_mb`` of the worker.
    """

    def __init__(self, settings):
        import subprocess
        from multiprocessing.connection import Connection

        task_read, task_write = os.pipe()
        result_read, result_write = os.pipe()
        config = json.dumps({**settings, "sys_path": [p for p in sys.path if p]})
        # The parent's module path, set before anything is imported: ``python -c`` would
        # put the working directory first, and a worker started in a source checkout
        # would import the checkout's afsnc_drake (no compiled step) rather than the
        # parent's installed one ('' in the parent's path is its working directory,
        # which the worker shares).
        path = [p or os.getcwd() for p in sys.path]
        code = (
            f"import sys; sys.path[:] = {path!r}; "
            "from afsnc_drake.studies.sweep import _worker_entry; "
            f"_worker_entry({task_read}, {result_write}, {os.getpid()}, {config!r})"
        )
        log = open(settings["log_path"], "ab") if settings.get("log_path") else None
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-c", code],
                pass_fds=(task_read, result_write),
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=log,
            )
        finally:
            os.close(task_read)
            os.close(result_write)
            if log is not None:
                log.close()
        self.tasks = Connection(task_write, readable=False)
        self.conn = Connection(result_read, writable=False)
        self.ready = False
        self.task = None
        self.task_started = None

    def send(self, task):
        self.task = task
        self.task_started = time.monotonic()
        self.tasks.send(task)

    def stop(self):
        """Asks the process to exit after its run (it may be busy)."""
        try:
            self.tasks.send(None)
        except (OSError, ValueError):
            pass

    def kill(self):
        if self.process.poll() is None:
            self.process.kill()
        try:
            self.process.wait(5)
        except Exception:
            pass
        for conn in (self.tasks, self.conn):
            conn.close()

    def alive(self):
        return self.process.poll() is None

    def death(self):
        """How the process ended, in words."""
        try:
            code = self.process.wait(5)
        except Exception:
            code = None
        if code is None:
            return "its worker process stopped answering"
        if code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            hint = " (killed: by the OOM killer, or from outside)" if -code == 9 else ""
            return f"its worker process died of {name}{hint}"
        return f"its worker process exited with status {code}"


def _failed_record(run, message, attempts):
    return {
        "id": run["id"],
        "controller": run["controller"],
        "seed": run["seed"],
        "point_index": run["point_index"],
        "point": run["point"],
        "status": "error",
        "metrics": None,
        "message": message,
        "attempts": attempts,
    }


class _Runner:
    """Runs tasks on worker processes with retry, timeout and recycling (see the module
    docstring); yields one record per run, in the order they finish.

    Args:
        cfg_json: the sweep's configuration as plain data.
        runs: the runs to do.
        workers: the most worker processes at a time.
        settings: ``max_diagrams``, ``memory_mb`` and ``run_timeout``.
    """

    def __init__(self, cfg_json, runs, workers, settings):
        self.cfg_json = cfg_json
        self.queue = collections.deque(runs)
        self.workers = max(1, min(workers, len(runs)))
        self.settings = settings
        self.children = []
        self.attempts = collections.Counter()
        self.start_failures = 0

    def _start(self):
        self.children.append(_Child(self.settings))

    def close(self):
        for child in self.children:
            child.stop()
        deadline = time.monotonic() + 2
        for child in self.children:
            if child.task is None:
                try:
                    child.process.wait(max(0.0, deadline - time.monotonic()))
                except Exception:
                    pass
            child.kill()
        self.children = []

    def _lost(self, child):
        """``child`` died or was stopped: its run is tried again or recorded."""
        self.children.remove(child)
        child.kill()
        if child.task is None:
            if not child.ready:
                self.start_failures += 1
                if child.process.poll() == _EXIT_NO_MEMORY:
                    raise ConfigError(
                        "--worker-memory",
                        f"{self.settings['memory_mb']:g} MB is too little for a worker "
                        "to start (importing Drake needs about 500 MB of address space)",
                    )
                if self.start_failures >= 3:
                    raise SweepError(
                        f"worker processes do not start ({child.death()}); nothing was lost: "
                        "the finished runs are on disk, continue with --resume"
                    )
            return None
        self.start_failures = 0
        run = child.task[1]
        self.attempts[run["id"]] += 1
        if self.attempts[run["id"]] < ATTEMPTS:
            self.queue.appendleft(run)
            return None
        return _failed_record(
            run, f"{child.death()} twice while running it", self.attempts[run["id"]]
        )

    def __iter__(self):
        timeout = self.settings["run_timeout"]
        try:
            while self.queue or any(c.task is not None for c in self.children):
                busy = sum(c.task is not None for c in self.children)
                while len(self.children) < min(self.workers, len(self.queue) + busy):
                    self._start()
                for child in self.children:
                    if child.ready and child.task is None and self.queue:
                        child.send((self.cfg_json, self.queue.popleft()))
                waitables = [c.conn for c in self.children]
                ready = set(multiprocessing.connection.wait(waitables, timeout=0.5))
                for child in list(self.children):
                    if child.conn in ready:
                        try:
                            message = child.conn.recv()
                        except (EOFError, OSError):
                            message = None
                        if message is None:
                            record = self._lost(child)
                            if record is not None:
                                yield record
                            continue
                        if message[0] == "ready":
                            child.ready = True
                            continue
                        _, record, done = message
                        record["attempts"] = self.attempts[record["id"]] + 1
                        child.task = None
                        yield record
                        if done:
                            self.children.remove(child)
                            try:
                                child.process.wait(10)
                            except Exception:
                                pass
                            child.kill()
                    elif child.task is not None and time.monotonic() - child.task_started > timeout:
                        run = child.task[1]
                        self.children.remove(child)
                        child.kill()
                        yield _failed_record(
                            run, f"timed out: still running after {timeout:g} s (stopped)", 1
                        )
        finally:
            self.close()


def _iter_serial(cfg_json, runs):
    for run in runs:
        record = run_one(cfg_json, run)
        record["attempts"] = 1
        yield record


# --- Dask -----------------------------------------------------------------------------------
_LOCAL = threading.local()


def run_isolated(cfg_json, run, settings):
    """Runs one run in a child process of the calling process (one per thread, recycled
    after ``max_diagrams`` diagrams), trying it once more if the child dies: what a Dask
    worker runs, so that neither a run that kills its process nor Drake's kept diagrams
    reach the Dask worker itself.

    Args:
        cfg_json: the sweep's configuration as plain data.
        run: the run.
        settings: ``max_diagrams``, ``memory_mb`` and ``run_timeout``.

    Returns:
        The run's record.
    """
    death = "its worker process did not start"
    for attempt in range(1, ATTEMPTS + 1):
        child = getattr(_LOCAL, "child", None)
        if child is None or not child.alive():
            child = _LOCAL.child = _Child(settings)
            try:
                ready = child.conn.poll(120) and child.conn.recv()[0] == "ready"
            except (EOFError, OSError):
                ready = False
            if not ready:
                death = child.death()
                child.kill()
                _LOCAL.child = None
                continue
        child.send((cfg_json, run))
        deadline = time.monotonic() + settings["run_timeout"]
        record = None
        while time.monotonic() < deadline:
            try:
                if not child.conn.poll(0.5):
                    continue
                _, record, done = child.conn.recv()
            except (EOFError, OSError):
                break
            if done:
                child.kill()
                _LOCAL.child = None
            record["attempts"] = attempt
            return record
        else:
            child.kill()
            _LOCAL.child = None
            return _failed_record(
                run, f"timed out: still running after {settings['run_timeout']:g} s", attempt
            )
        death = child.death()
        child.kill()
        _LOCAL.child = None
    return _failed_record(run, f"{death} twice while running it", ATTEMPTS)


#: What a dask backend says when the optional extra is not installed.
DASK_MISSING = "dask needs the optional extra: pip install 'afsnc_drake[distributed]'"


def start_local_cluster(workers):
    """A Dask LocalCluster of ``workers`` single-threaded worker processes (None: one per
    CPU) and a Client of it, which waits for the workers: ``(cluster, client)``.

    Raises:
        ConfigError: naming ``--backend`` when dask is not installed.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("--backend", DASK_MISSING) from None
    cluster = LocalCluster(
        n_workers=int(workers or os.cpu_count() or 1),
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
    )
    return cluster, Client(cluster)


def _iter_dask(cfg_json, runs, workers, scheduler, settings, worker_timeout):
    try:
        import dask
        from dask.distributed import Client
        from distributed import KilledWorker
        from distributed import wait as dask_wait
    except ImportError:
        raise ConfigError("--backend", DASK_MISSING) from None
    cluster = None
    with dask.config.set({"distributed.scheduler.allowed-failures": ATTEMPTS - 1}):
        if scheduler:
            try:
                client = Client(scheduler, timeout=min(worker_timeout, 30))
            except (OSError, TimeoutError) as exc:
                raise ConfigError(
                    "--scheduler",
                    f"no Dask scheduler answered at {scheduler}: {str(exc).splitlines()[0][:150]}",
                ) from None
        else:
            cluster, client = start_local_cluster(workers)
    futures = {}
    recorded = lost = 0
    try:
        for run in runs:
            future = client.submit(run_isolated, cfg_json, run, settings, pure=False)
            futures[future] = run
        pending = set(futures)
        last_alive = time.monotonic()
        while pending:
            try:
                done, pending = dask_wait(pending, timeout=1.0, return_when="FIRST_COMPLETED")
            except Exception:  # nothing finished within the second, or the scheduler is gone
                done = set()
            for future in done:
                run = futures[future]
                try:
                    record = future.result(timeout=worker_timeout)
                except KilledWorker:
                    record = _failed_record(
                        run, "its Dask worker died while running it (KilledWorker)", ATTEMPTS
                    )
                except Exception:
                    # run_isolated returns every run's own failure as a record: this is the
                    # connection (the scheduler gone while the result was fetched). The run
                    # is not done; --resume does it.
                    lost += 1
                    continue
                recorded += 1
                yield record
            alive = client.status == "running" and _dask_workers(client) > 0
            if alive:
                last_alive = time.monotonic()
            elif time.monotonic() - last_alive > worker_timeout:
                what = "scheduler" if client.status != "running" else "workers"
                raise SweepError(
                    f"no Dask {what} for {worker_timeout:g} s ({len(runs) - recorded} runs "
                    "not done); "
                    "the finished runs are on disk: continue with --resume"
                )
        if lost:
            raise SweepError(
                f"{lost} runs were lost with the connection to the Dask scheduler; the "
                "finished runs are on disk: continue with --resume"
            )
    finally:
        for future in futures:
            future.cancel()
        try:
            client.close(timeout=5)
        except Exception:
            pass
        if cluster is not None:
            cluster.close()


def _dask_workers(client):
    try:
        return len(client.scheduler_info(n_workers=-1)["workers"])
    except TypeError:  # older distributed: no n_workers argument
        return len(client.scheduler_info()["workers"])
    except Exception:
        return 0


# --- results file ---------------------------------------------------------------------------
def read_results(path):
    """Reads results.jsonl, tolerating damage.

    Args:
        path: the file.

    Returns:
        (records, problems): the records that parse, and (line number, reason, raw line)
        for every line that does not (a garbled line, or a last line cut by an
        interrupted write).
    """
    path = Path(path)
    if not path.exists():
        return [], []
    data = path.read_bytes()
    records, problems = [], []
    lines = data.split(b"\n")
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        last = number == len(lines)
        try:
            record = json.loads(raw.decode("utf-8"))
            if not isinstance(record, dict) or not isinstance(record.get("id"), str):
                raise ValueError("not a run record")
            if record.get("status") not in ("ok", "diverged", "error"):
                raise ValueError("no status")
        except (ValueError, UnicodeDecodeError) as exc:
            reason = "incomplete (an interrupted write)" if last else f"not a run record ({exc})"
            problems.append((number, reason, raw))
            continue
        records.append(record)
    return records, problems


def _repair_results(out, problems):
    """Rewrites results.jsonl without its damaged lines, which are appended to
    results.skipped.txt (so that nothing is destroyed), warning about each."""
    from afsnc_drake.config.checks import InputWarning
    from afsnc_drake.files.outputs import write_bytes

    path = out / RESULTS
    bad = {number for number, _, _ in problems}
    kept = [line for i, line in enumerate(path.read_bytes().split(b"\n"), 1) if i not in bad]
    with open(out / SKIPPED, "ab") as f:
        for number, reason, raw in problems:
            f.write(f"# line {number}: {reason}\n".encode() + raw + b"\n")
    write_bytes(path, b"\n".join(line for line in kept if line.strip()) + b"\n")
    for number, reason, _ in problems[:5]:
        warnings.warn(
            InputWarning(
                "--resume",
                f"{path} line {number} is {reason}: skipped (kept in {SKIPPED}); its run "
                "is done again",
            ),
            stacklevel=3,
        )
    if len(problems) > 5:
        warnings.warn(
            InputWarning("--resume", f"and {len(problems) - 5} more damaged lines skipped"),
            stacklevel=3,
        )


def _lock(out):
    """An exclusive lock on ``out`` for the sweep's lifetime (freed by the OS even if the
    process is killed), so that two sweeps never append to one results file."""
    lock = open(out / ".lock", "w")
    try:
        import fcntl

        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except ImportError:  # not POSIX: no lock
        pass
    except OSError:
        lock.close()
        raise ConfigError("--out", f"another sweep is running in {out}") from None
    return lock


class _Interrupted(KeyboardInterrupt):
    """SIGTERM, turned into a KeyboardInterrupt so that the sweep stops cleanly."""


def _raise_interrupt(signum, frame):
    raise _Interrupted(f"signal {signum}")


def _manifest(study):
    return {
        "version": MANIFEST_VERSION,
        "study": study.study_id,
        "config": study.config,
        "files": study.files,
    }


def _read_manifest(path):
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or "config" not in data:
            raise ValueError("no config")
        return data
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _check_same_study(out, old, study, records):
    """Refuses to resume a folder of another study (ConfigError naming ``--resume``)."""
    from afsnc_drake.config.checks import InputWarning

    if old is None:
        ids = {r.get("study") for r in records}
        if ids and ids != {study.study_id}:
            raise ConfigError(
                "--resume",
                f"{out / MANIFEST} is missing or damaged and the results in {out} are not all "
                "of this study (their study ids differ): use a new --out",
            )
        if records:
            warnings.warn(
                InputWarning(
                    "--resume",
                    f"{out / MANIFEST} was missing or damaged; every record in {out / RESULTS} "
                    "is of this study, so it is written again",
                ),
                stacklevel=3,
            )
        return
    if old.get("study") == study.study_id:
        return
    if old.get("config") != study.config:
        raise ConfigError(
            "--resume",
            f"{out} holds the results of a different sweep (its sweep.json differs); "
            "use a new --out",
        )
    for role, info in study.files.items():
        before = (old.get("files") or {}).get(role)
        if before is None or before.get("sha256") != info["sha256"]:
            raise ConfigError(
                "--resume",
                f"the {role} file {info['path']} changed since the sweep in {out} started "
                f"(sha256 {str((before or {}).get('sha256'))[:12]} -> {info['sha256'][:12]}): "
                "its results would mix two studies; use a new --out",
            )
    raise ConfigError("--resume", f"{out} holds the results of another study; use a new --out")


def _prepare_out(out, study, resume):
    from afsnc_drake.files.outputs import write_json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = out / RESULTS
    if resume:
        records, problems = read_results(results)
        _check_same_study(out, _read_manifest(out / MANIFEST), study, records)
        if problems:
            _repair_results(out, problems)
    else:
        if (results.exists() and results.stat().st_size > 0) or (out / MANIFEST).exists():
            raise ConfigError(
                "--out",
                f"{out} holds a sweep: pass --resume to continue it, or choose a new folder",
            )
        records = []
        results.write_text("")
    write_json(out / MANIFEST, _manifest(study))
    return out, records


def run_sweep(
    cfg,
    out,
    resume=False,
    workers=None,
    backend="local",
    scheduler=None,
    progress=True,
    max_runs=None,
    run_timeout=None,
    worker_memory_mb=None,
    worker_timeout=None,
    max_diagrams=MAX_DIAGRAMS_PER_WORKER,
    in_process=False,
):
    """Runs (or resumes) a sweep and writes its results and summary into ``out``.

    Args:
        cfg: a :class:`SweepConfig` (see :func:`load_sweep`).
        out: output folder.
        resume: continue the sweep in ``out``, skipping finished runs.
        workers: worker processes (default: the number of CPUs).
        backend: ``local`` (worker processes) or ``dask`` (Dask distributed).
        scheduler: Dask scheduler address; None starts a LocalCluster of ``workers``.
        progress: show a tqdm progress bar.
        max_runs: stop after this many new runs (None: all); for tests and trials.
        run_timeout: seconds after which a run is stopped and recorded as an error
            (default :data:`RUN_TIMEOUT`; worker processes only).
        worker_memory_mb: address-space limit of each worker process (MB), or None.
        worker_timeout: with Dask, seconds without a scheduler or worker before the
            sweep stops with a SweepError (default :data:`WORKER_TIMEOUT`).
        max_diagrams: diagrams a worker builds before it is replaced.
        in_process: run the runs one after another in this process, without worker
            processes (no isolation, retry, timeout or recycling: for tests and
            debugging).

    Returns:
        A dict: ``total``, ``done_before``, ``done_now``, ``wall_time_s``, ``workers``,
        ``backend``, ``summary``, ``failed`` (the records of the runs that ended as errors).

    Raises:
        ConfigError: bad options or a folder of another study.
        SweepError: the sweep could not finish (its finished runs are on disk).
    """
    check_sweep(cfg)
    study = _study(cfg)
    checks.choice(backend, "--backend", ("local", "dask"))
    workers = checks.integer(int(workers or os.cpu_count() or 1), "--workers", low=1, high=1024)
    if scheduler is not None:
        check_scheduler_address(scheduler)
    settings = {
        "max_diagrams": checks.integer(max_diagrams, "max_diagrams", low=1),
        "memory_mb": worker_memory_mb,
        "run_timeout": checks.number(
            RUN_TIMEOUT if run_timeout is None else run_timeout,
            "--run-timeout",
            low=0.0,
            low_open=True,
        ),
    }
    worker_timeout = WORKER_TIMEOUT if worker_timeout is None else float(worker_timeout)
    runs = expand_runs(cfg)
    Path(out).mkdir(parents=True, exist_ok=True)
    lock = _lock(Path(out))
    handlers = {}
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C, kill -INT and kill -TERM stop the sweep cleanly (workers terminated,
        # every finished run already on disk), even when started in the background
        # where the shell makes SIGINT ignored.
        handlers = {
            sig: signal.signal(sig, h)
            for sig, h in (
                (signal.SIGINT, signal.default_int_handler),
                (signal.SIGTERM, _raise_interrupt),
            )
        }
    try:
        out, done = _prepare_out(out, study, resume)
        if backend == "local":
            settings["log_path"] = str(out / WORKER_LOG)
        done_ids = {r["id"] for r in done}
        pending = [r for r in runs if r["id"] not in done_ids]
        if max_runs is not None:
            pending = pending[:max_runs]
        if backend == "dask":
            it = _iter_dask(study.config, pending, workers, scheduler, settings, worker_timeout)
        elif in_process:
            it = _iter_serial(study.config, pending)
        else:
            it = iter(_Runner(study.config, pending, workers, settings))
        wall, n_new = _record(it, out, study, len(runs), len(done_ids), progress)
    finally:
        for sig, h in handlers.items():
            signal.signal(sig, h)
        lock.close()
    summary, failed = write_summary(out, cfg)
    return {
        "total": len(runs),
        "done_before": len(done_ids),
        "done_now": n_new,
        "wall_time_s": wall,
        "workers": workers,
        "backend": backend,
        "summary": summary,
        "failed": failed,
    }


def _record(it, out, study, total, before, progress):
    """Appends each record of ``it`` to results.jsonl as it comes (flushed)."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=before, unit="run", file=sys.stderr, desc="sweep")
    t0 = time.perf_counter()
    n_new = 0
    try:
        with open(out / RESULTS, "a") as f:
            for record in it:
                record["study"] = study.study_id
                f.write(json.dumps(record) + "\n")
                f.flush()
                n_new += 1
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        close = getattr(it, "close", None)
        if close is not None:
            close()
    return time.perf_counter() - t0, n_new


# --- summary --------------------------------------------------------------------------------
def _first_records(records):
    first = {}
    for r in records:
        first.setdefault(r["id"], r)
    return list(first.values())


def summarize(records, controllers):
    """Per controller: run counts and RMS statistics (per joint) over the ok runs (the
    first record of each run id)."""
    records = _first_records(records)
    out = {}
    for kind in controllers:
        rs = [r for r in records if r.get("controller") == kind]
        ok = [r for r in rs if r["status"] == "ok" and r.get("metrics")]
        entry = {
            "runs": len(rs),
            "ok": len(ok),
            "diverged": sum(r["status"] == "diverged" for r in rs),
            "error": sum(r["status"] == "error" for r in rs),
        }
        if ok:
            rms = np.array([r["metrics"]["rms"] for r in ok], dtype=float)
            entry.update(
                rms_median=np.median(rms, axis=0).tolist(),
                rms_mean=rms.mean(axis=0).tolist(),
                rms_p95=np.percentile(rms, 95, axis=0).tolist(),
                rms_max=rms.max(axis=0).tolist(),
                run_wall_s_median=float(np.median([r["metrics"]["wall_time_s"] for r in ok])),
            )
        out[kind] = entry
    return out


def _fmt(values):
    return " / ".join(f"{v:.4f}" for v in values) if values else "-"


def write_summary(out, cfg):
    """Writes summary.json, summary.md and rms_distribution.png from results.jsonl,
    together (all three or none, replacing an earlier summary).

    Returns:
        (summary, failed): the per-controller summary, and the records of the runs that
        ended as errors.
    """
    from afsnc_drake.files.outputs import staged_folder, write_json, write_text

    out = Path(out)
    records, _ = read_results(out / RESULTS)
    total = count_runs(cfg)
    summary = summarize(records, cfg.controllers)
    ids = [r["id"] for r in records]
    failed = [r for r in _first_records(records) if r["status"] == "error"]
    meta = {
        "runs_total": total,
        "runs_recorded": len(records),
        "runs_unique": len(set(ids)),
        "runs_failed": len(failed),
        "complete": len(set(ids)) == total,
    }
    lines = [
        f"# Sweep summary ({meta['runs_unique']} of {total} runs"
        f"{'' if meta['complete'] else ', incomplete'})",
        "",
        "RMS of the tracking error per joint (rad), over the runs that finished without diverging.",
        "",
        "| controller | runs | ok | diverged | error | RMS median | RMS mean | RMS p95 | RMS max |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind, e in summary.items():
        lines.append(
            f"| {kind} | {e['runs']} | {e['ok']} | {e['diverged']} | {e['error']} "
            f"| {_fmt(e.get('rms_median'))} | {_fmt(e.get('rms_mean'))} | "
            f"{_fmt(e.get('rms_p95'))} | {_fmt(e.get('rms_max'))} |"
        )
    if failed:
        lines += ["", f"Runs that failed ({len(failed)}; the first 20):", ""]
        lines += [f"- `{r['id']}`: {r.get('message')}" for r in failed[:20]]
    with staged_folder(out, SUMMARY_FILES) as stage:
        write_json(stage / "summary.json", {"meta": meta, "controllers": summary})
        write_text(stage / "summary.md", "\n".join(lines) + "\n")
        _plot(stage / "rms_distribution.png", records, cfg.controllers)
    return summary, failed


def _plot(path, records, controllers):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in records if r["status"] == "ok" and r.get("metrics")]
    if not ok:
        return
    n = len(ok[0]["metrics"]["rms"])
    fig, axes = plt.subplots(1, n, figsize=(4 * n, 3.5), squeeze=False)
    for j in range(n):
        ax = axes[0, j]
        data = [[r["metrics"]["rms"][j] for r in ok if r["controller"] == k] for k in controllers]
        ax.boxplot([d if d else [np.nan] for d in data])
        ax.set_xticks(range(1, len(controllers) + 1), controllers)
        ax.set_title(f"joint {j + 1}")
        ax.set_ylabel("RMS tracking error (rad)")
        ax.set_yscale("log")
    fig.suptitle(f"RMS distribution over {len(ok)} runs")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
