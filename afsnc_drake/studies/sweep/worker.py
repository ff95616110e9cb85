"""One run of a sweep, in a worker process: the run's scenario and its (cached) diagram,
:func:`run_one` and its record, and the loop of a worker process (:func:`worker_entry`)."""

import copy
import dataclasses
import json
import os
import signal
import sys
import threading
import time
import types
import warnings

import numpy as np

from afsnc_drake.config.params import ControllerParams
from afsnc_drake.errors import ConfigError, SimulationDiverged
from afsnc_drake.studies.sweep.config import STRUCTURE_FIELDS
from afsnc_drake.studies.sweep.study import load_base_scenario, with_value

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
        _SCENARIOS[key] = load_base_scenario(config)
    return _SCENARIOS[key]


def _apply_point(cfg_json, run):
    """The run's scenario (a fresh copy) with the point's parameters applied."""
    from afsnc_drake.config.params import default_params

    sc = _base_scenario(cfg_json)
    kind = run["controller"]
    for key, value in run["point"].items():
        sc = with_value(sc, kind, key, value) or sc
    if sc is _base_scenario(cfg_json):
        sc = copy.deepcopy(sc)
    params = getattr(sc.controllers, kind)
    if not isinstance(params, ControllerParams):
        params = default_params(kind)
        setattr(sc.controllers, kind, params)
    return sc, params


def _structure_key(sc, kind, params):
    """Everything that needs a new diagram: the scenario without the controller gains."""
    from afsnc_drake.files.outputs import jsonable

    d = dataclasses.asdict(sc)
    d.pop("controllers")
    d.pop("initial_state")
    d["disturbance_type"] = type(sc.disturbance).__name__
    d["controller"] = {"kind": kind, **{f: jsonable(getattr(params, f)) for f in STRUCTURE_FIELDS}}
    return json.dumps(jsonable(d), sort_keys=True)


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
        cfg_json: the sweep config as plain data (:func:`~afsnc_drake.studies.common.config_json`).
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
        # the loop's controller did, a controller without a limit of its own gets the
        # actuator's.
        from afsnc_drake.loop.parts import controller_params

        limit = loop.resolved.faults.torque_limit
        run_params = loop.controller.set_params(
            controller_params(sc.controllers, run["controller"], limit),
            simulator.get_mutable_context(),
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
    from afsnc_drake.files.outputs import jsonable

    return jsonable(record)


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
EXIT_NO_MEMORY = 97


def worker_entry(read_fd: int, write_fd: int, parent_pid: int, settings_json: str) -> None:
    """The start of a worker process (``python -c`` of :class:`Child`): wraps its two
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
        os._exit(EXIT_NO_MEMORY)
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
            record = failed_record(run, _NO_MEMORY, 1)
        except BaseException as exc:  # run_one records its own errors; this is a bug
            record = failed_record(run, f"{type(exc).__name__}: {str(exc)[:300]}", 1)
        done = _BUILDS[0] >= settings["max_diagrams"]
        try:
            results.send(("result", record, done))
        except (BrokenPipeError, OSError):
            return
        if done:
            return


def failed_record(run: dict, message: str, attempts: int) -> dict:
    """The record of a run that ended as an error outside :func:`run_one` (its worker
    died, it timed out)."""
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
