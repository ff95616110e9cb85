"""Monte Carlo and parameter sweeps: ``afsnc-drake sweep SWEEP.yaml --out DIR``.

A sweep runs every controller of the sweep file at every parameter point (a grid and/or a
random sample) and every seed, in parallel over local cores (a process pool) or on a Dask
cluster, and appends each finished run to ``DIR/results.jsonl`` at once (one JSON object a
line, flushed), so that an interrupted sweep loses no finished run and ``--resume`` skips
them. At the end it writes ``DIR/summary.md``, ``DIR/summary.json`` and
``DIR/rms_distribution.png``.

The sweep file (YAML, loaded with ``yaml_load_typed``; every field optional)::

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

A parameter value is one number, applied to every joint; with the ``scale.`` prefix it
multiplies the scenario's own value (per joint), so one point fits arms whose gains differ
per joint (THEORY.md section 13). What a seed does: it seeds the
scenario's random sources (the ``!Uniform`` disturbance, the sensor noise of ``faults``:
seed 0 keeps the scenario's own seeds, seed k shifts them by 7919 k) and draws the
perturbation of q(0) when ``initial_q_std > 0``.

Reuse of diagrams. Drake does not free Python systems when a diagram is dropped, so each
worker process builds one diagram per *structure* and reuses it (``run_loop`` resets the
context): the structure is everything but the controller gains. Gains change through
:meth:`SlidingModeControllerBase.set_params` (the parameters of each run's context);
``num_centers`` (and ``delay_compensation``, ``initial_weights``), the disturbance
parameters and the duration are structure (a new diagram, cached per worker).
"""

import dataclasses
import itertools
import json
import math
import multiprocessing
import os
import random as _random
import signal
import sys
import threading
import time
import typing
import warnings
from pathlib import Path

import numpy as np

from .errors import ConfigError, SimulationDiverged
from .params import CONTROLLER_KINDS, ControllerParams, check_kind
from .params import STRUCTURE_FIELDS as PARAMS_STRUCTURE_FIELDS

RESULTS = "results.jsonl"
MANIFEST = "sweep.json"

#: Controller fields a sweep may vary; those in STRUCTURE_FIELDS need a new diagram.
NUMERIC_CONTROLLER_FIELDS = (
    "k1",
    "k2",
    "lam",
    "phi1",
    "phi2",
    "r",
    "q_gain",
    "num_centers",
    "width",
    "c_span",
    "xi0",
    "gamma_xi",
    "sigma_xi",
    "xi_max",
    "boundary",
)
STRUCTURE_FIELDS = PARAMS_STRUCTURE_FIELDS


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


# --- loading and expanding ----------------------------------------------------------------
def load_sweep(path):
    """Loads and checks a sweep file; the scenario path becomes absolute.

    Raises:
        ConfigError: bad YAML, unknown keys or values out of range, naming the field.
    """
    from pydrake.common.yaml import yaml_load_typed

    from .scenario import PRESETS, _yaml_message

    path = Path(path)
    if not path.is_file():
        raise ConfigError("sweep", f"no sweep file {str(path)!r}")
    try:
        cfg = yaml_load_typed(
            schema=SweepConfig, data=path.read_text() or "{}", defaults=SweepConfig()
        )
    except Exception as exc:
        raise ConfigError(f"sweep {path}", _yaml_message(exc)) from None
    if cfg.scenario not in PRESETS and not os.path.isabs(cfg.scenario):
        candidate = path.parent / cfg.scenario
        if candidate.is_file():
            cfg.scenario = str(candidate.resolve())
    check_sweep(cfg)
    return cfg


#: Prefix of a parameter key whose value multiplies the scenario's own value.
SCALE_PREFIX = "scale."


def _parse_key(key, field="grid"):
    """Splits a parameter key into (target, kind or None, field name); a ``scale.``
    prefix is accepted (see :data:`SCALE_PREFIX`) and not part of the result."""
    name = key[len(SCALE_PREFIX) :] if key.startswith(SCALE_PREFIX) else key
    parts = name.split(".")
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
        f"{field}.{key}",
        "unknown parameter; accepted: controller.<field>, "
        "controllers.<kind>.<field> (fields: "
        f"{', '.join(NUMERIC_CONTROLLER_FIELDS)}) or disturbance.<field>",
    )


def check_sweep(cfg):
    """Checks a :class:`SweepConfig` (raises ConfigError naming the field)."""
    if not cfg.controllers:
        raise ConfigError("controllers", "must list at least one controller kind")
    for i, kind in enumerate(cfg.controllers):
        check_kind(kind, f"controllers[{i}]")
    if len(set(cfg.controllers)) != len(cfg.controllers):
        raise ConfigError("controllers", "lists a kind twice")
    if cfg.num_seeds < 0:
        raise ConfigError("num_seeds", f"must be >= 0, got {cfg.num_seeds}")
    seeds = sweep_seeds(cfg)
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ConfigError("seeds", "must be distinct integers >= 0 (at least one)")
    if cfg.duration is not None and not (math.isfinite(cfg.duration) and cfg.duration > 0):
        raise ConfigError("duration", f"must be a number of seconds > 0, got {cfg.duration}")
    if not (math.isfinite(cfg.initial_q_std) and cfg.initial_q_std >= 0):
        raise ConfigError("initial_q_std", f"must be >= 0, got {cfg.initial_q_std}")
    for key, values in cfg.grid.items():
        _parse_key(key)
        values = np.asarray(values)
        if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
            raise ConfigError(f"grid.{key}", "must be a non-empty list of finite numbers")
    r = cfg.random
    if r.count < 0:
        raise ConfigError("random.count", f"must be >= 0, got {r.count}")
    if r.count > 0 and not r.parameters:
        raise ConfigError("random.parameters", "must name at least one parameter")
    for key, rng in r.parameters.items():
        _parse_key(key, "random.parameters")
        if key in cfg.grid:
            raise ConfigError(f"random.parameters.{key}", "is also a grid parameter")
        if not (math.isfinite(rng.low) and math.isfinite(rng.high) and rng.low <= rng.high):
            raise ConfigError(
                f"random.parameters.{key}", f"needs finite low <= high, got [{rng.low}, {rng.high}]"
            )
        if rng.log and rng.low <= 0:
            raise ConfigError(f"random.parameters.{key}.low", "must be > 0 with log: true")
    for i, point in enumerate(cfg.points):
        for key, value in point.items():
            _parse_key(key, f"points[{i}]")
            if key in cfg.grid or key in r.parameters:
                raise ConfigError(f"points[{i}].{key}", "is also a grid or random parameter")
            if not math.isfinite(float(value)):
                raise ConfigError(f"points[{i}].{key}", f"must be a finite number, got {value}")
    if cfg.extra_metrics is not None and ":" not in cfg.extra_metrics:
        raise ConfigError("extra_metrics", f"must be 'module:function', got {cfg.extra_metrics!r}")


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


# --- one run (in a worker) ------------------------------------------------------------------
_CACHE = {}  # structure key -> (loop, base seeds), per worker process
_CACHE_SIZE = 16
_SCENARIOS = {}


def _base_scenario(name):
    from .scenario import load_scenario

    if name not in _SCENARIOS:
        _SCENARIOS[name] = load_scenario(name)
    return _SCENARIOS[name]


def _apply_point(cfg_json, run):
    """The run's scenario (a fresh copy) with the point's parameters applied."""
    import copy

    from .params import default_params

    sc = copy.deepcopy(_base_scenario(cfg_json["scenario"]))
    if cfg_json["duration"] is not None:
        sc.duration = float(cfg_json["duration"])
    kind = run["controller"]
    params = copy.deepcopy(getattr(sc.controllers, kind))
    if not isinstance(params, ControllerParams):
        params = default_params(kind)
    for key, value in run["point"].items():
        target, only_kind, field = _parse_key(key)
        scale = key.startswith(SCALE_PREFIX)
        if target == "controller":
            if only_kind is None or only_kind == kind:
                if scale:
                    value = np.asarray(getattr(params, field), dtype=float) * float(value)
                setattr(
                    params,
                    field,
                    int(round(float(value))) if field == "num_centers" else np.array(value, float),
                )
        else:
            dist = sc.disturbance
            if not dataclasses.is_dataclass(dist) or field not in {
                f.name for f in dataclasses.fields(dist)
            }:
                raise ConfigError(
                    key,
                    f"the scenario's disturbance ({type(dist).__name__}) has no field {field!r}",
                )
            old = getattr(dist, field)
            if scale:
                new = np.asarray(old, dtype=float) * float(value)
                new = new if np.ndim(old) else type(old)(new)
            else:
                new = np.full(np.shape(old), float(value)) if np.ndim(old) else type(old)(value)
            setattr(dist, field, new)
    setattr(sc.controllers, kind, params)
    return sc, params


def _structure_key(sc, kind, params):
    """Everything that needs a new diagram: the scenario without the controller gains."""
    from .outputs import _jsonable

    d = dataclasses.asdict(sc)
    d.pop("controllers")
    d.pop("initial_state")
    d["disturbance_type"] = type(sc.disturbance).__name__
    d["controller"] = {"kind": kind, **{f: _jsonable(getattr(params, f)) for f in STRUCTURE_FIELDS}}
    return json.dumps(_jsonable(d), sort_keys=True)


def _get_loop(sc, kind, params):
    from .diagram import build_closed_loop

    key = _structure_key(sc, kind, params)
    hit = _CACHE.pop(key, None)
    if hit is None:
        loop = build_closed_loop(sc, kind)
        hit = (loop, [seed for _, seed in loop.random_sources])
    _CACHE[key] = hit  # most recently used last
    while len(_CACHE) > _CACHE_SIZE:  # (an evicted diagram is leaked by Drake)
        _CACHE.pop(next(iter(_CACHE)))
    return hit


def run_one(cfg_json, run):
    """Runs one run spec; returns the JSON-able record written to results.jsonl.

    Args:
        cfg_json: the sweep config as plain data (:func:`_config_json`).
        run: one item of :func:`expand_runs`.
    """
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
        # A fresh Simulator per run (0.6 ms): a reused one carries its integrator's
        # step-size state over, and the run would depend (at ~1e-8) on what ran before.
        from pydrake.systems.analysis import Simulator

        simulator = Simulator(loop.diagram)
        # The run's gains go into this simulator's context (run_loop keeps them).
        loop.controller.set_params(params, simulator.get_mutable_context())
        seed = int(run["seed"])
        n = loop.num_joints
        q0 = np.broadcast_to(np.asarray(sc.initial_state.q, dtype=float), (n,)).copy()
        if cfg_json["initial_q_std"] > 0:
            q0 += np.random.default_rng(seed).normal(0.0, cfg_json["initial_q_std"], n)
        sc.initial_state.q = q0
        loop.scenario = sc
        # Seed 0 keeps the scenario's own seeds; seed k shifts each source's seed by k.
        loop.random_sources = [
            (src, (base + 7919 * seed) % (2**31))
            for (src, _), base in zip(loop.random_sources, base_seeds)
        ]
        from .diagram import run_loop

        with warnings.catch_warnings():
            # Metrics over t >= 2 s of a shorter run are NaN (written as null).
            warnings.simplefilter("ignore", RuntimeWarning)
            # Without true_f only tracking metrics are kept (f costs a third of a run);
            # f is of use only beside a network's estimate.
            true_f = bool(cfg_json.get("true_f")) and loop.controller.USES_NETWORK
            result = run_loop(loop, simulator, true_f=true_f)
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
        record.update(status="error", metrics=None, message=str(exc))
    except Exception as exc:  # a run that fails must not stop the sweep
        record.update(
            status="error",
            metrics=None,
            message=f"{type(exc).__name__}: {str(exc).splitlines()[0][:300]}",
        )
    record["worker_pid"] = os.getpid()
    record["run_wall_s"] = time.perf_counter() - t0
    from .outputs import _jsonable

    return _jsonable(record)


def _extra_metrics(name):
    """The function ``module:function`` of ``SweepConfig.extra_metrics``."""
    import importlib

    module, _, function = name.partition(":")
    return getattr(importlib.import_module(module), function)


def _run_packed(args):
    return run_one(*args)


# --- workers --------------------------------------------------------------------------------
def _watch_parent(parent_pid):
    while True:
        time.sleep(0.5)
        if os.getppid() != parent_pid:  # the sweep process died (e.g. kill -9)
            os._exit(1)


def _worker_init(parent_pid):
    # Ctrl-C reaches the whole process group: let the main process handle it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _iter_serial(cfg_json, runs):
    for run in runs:
        yield run_one(cfg_json, run)


def _iter_pool(cfg_json, runs, workers, state):
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(workers, initializer=_worker_init, initargs=(os.getpid(),))
    state["pool"] = pool
    try:
        yield from pool.imap_unordered(_run_packed, [(cfg_json, r) for r in runs], chunksize=1)
        pool.close()
    finally:
        pool.terminate()
        pool.join()


def _iter_dask(cfg_json, runs, workers, scheduler, state):
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ConfigError(
            "--backend", "dask needs the optional extra: pip install 'afsnc_drake[distributed]'"
        ) from None
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    state["client"] = client
    try:
        futures = client.map(run_one, [cfg_json] * len(runs), runs, pure=False)
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# --- results file ---------------------------------------------------------------------------
def read_results(path, repair=False):
    """Reads results.jsonl; a trailing partial line (an interrupted write) is dropped,
    and with ``repair`` cut from the file."""
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if repair and end < len(data):
        with open(path, "r+b") as f:
            f.truncate(end)
    records = []
    for line in data[:end].decode().splitlines():
        if line.strip():
            records.append(json.loads(line))
    return records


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


def _prepare_out(out, cfg_json, resume):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / MANIFEST
    results = out / RESULTS
    if resume:
        if manifest.exists():
            old = json.loads(manifest.read_text())["config"]
            if old != cfg_json:
                raise ConfigError(
                    "--resume",
                    f"{out} holds the results of a different "
                    "sweep (its sweep.json differs); use a new --out",
                )
        done = read_results(results, repair=True)
    else:
        if results.exists() and results.stat().st_size > 0:
            raise ConfigError(
                "--out",
                f"{results} exists: pass --resume to continue that sweep, or choose a new folder",
            )
        done = []
        results.write_text("")
    manifest.write_text(json.dumps({"config": cfg_json}, indent=2) + "\n")
    return out, done


def run_sweep(
    cfg,
    out,
    resume=False,
    workers=None,
    backend="local",
    scheduler=None,
    progress=True,
    max_runs=None,
):
    """Runs (or resumes) a sweep and writes its results and summary into ``out``.

    Args:
        cfg: a :class:`SweepConfig` (see :func:`load_sweep`).
        out: output folder.
        resume: continue the sweep in ``out``, skipping finished runs.
        workers: processes (default: the number of CPUs); 1 runs in this process.
        backend: ``local`` (a process pool) or ``dask`` (Dask distributed).
        scheduler: Dask scheduler address; None starts a LocalCluster of ``workers``.
        progress: show a tqdm progress bar.
        max_runs: stop after this many new runs (None: all); for tests and trials.

    Returns:
        A dict: ``total``, ``done_before``, ``done_now``, ``wall_time_s``, ``summary``.
    """
    check_sweep(cfg)
    if backend not in ("local", "dask"):
        raise ConfigError("--backend", f"must be local or dask, got {backend!r}")
    workers = int(workers or os.cpu_count() or 1)
    if workers < 1:
        raise ConfigError("--workers", f"must be >= 1, got {workers}")
    cfg_json = _config_json(cfg)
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
        return _run_sweep(
            cfg, cfg_json, runs, Path(out), resume, workers, backend, scheduler, progress, max_runs
        )
    finally:
        for sig, h in handlers.items():
            signal.signal(sig, h)
        lock.close()


def _run_sweep(cfg, cfg_json, runs, out, resume, workers, backend, scheduler, progress, max_runs):
    out, done = _prepare_out(out, cfg_json, resume)
    done_ids = {r["id"] for r in done}
    pending = [r for r in runs if r["id"] not in done_ids]
    if max_runs is not None:
        pending = pending[:max_runs]
    state = {}
    if backend == "dask":
        it = _iter_dask(cfg_json, pending, workers, scheduler, state)
    elif workers == 1 or len(pending) <= 1:
        it = _iter_serial(cfg_json, pending)
    else:
        it = _iter_pool(cfg_json, pending, min(workers, len(pending)), state)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(runs), initial=len(done_ids), unit="run", file=sys.stderr, desc="sweep"
        )
    t0 = time.perf_counter()
    n_new = 0
    try:
        with open(out / RESULTS, "a") as f:
            for record in it:
                f.write(json.dumps(record) + "\n")
                f.flush()
                n_new += 1
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        it.close()
    wall = time.perf_counter() - t0
    summary = write_summary(out, cfg)
    return {
        "total": len(runs),
        "done_before": len(done_ids),
        "done_now": n_new,
        "wall_time_s": wall,
        "workers": workers,
        "backend": backend,
        "summary": summary,
    }


# --- summary --------------------------------------------------------------------------------
def summarize(records, controllers):
    """Per controller: run counts and RMS statistics (per joint) over the ok runs (the
    first record of each run id)."""
    first = {}
    for r in records:
        first.setdefault(r["id"], r)
    records = list(first.values())
    out = {}
    for kind in controllers:
        rs = [r for r in records if r["controller"] == kind]
        ok = [r for r in rs if r["status"] == "ok"]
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
    """Writes summary.json, summary.md and rms_distribution.png from results.jsonl."""
    from .outputs import write_json

    out = Path(out)
    records = read_results(out / RESULTS)
    total = len(expand_runs(cfg))
    summary = summarize(records, cfg.controllers)
    ids = [r["id"] for r in records]
    meta = {
        "runs_total": total,
        "runs_recorded": len(records),
        "runs_unique": len(set(ids)),
        "complete": len(set(ids)) == total,
    }
    write_json(out / "summary.json", {"meta": meta, "controllers": summary})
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
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    _plot(out / "rms_distribution.png", records, cfg.controllers)
    return summary


def _plot(path, records, controllers):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in records if r["status"] == "ok"]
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
    tmp = Path(path).with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)
