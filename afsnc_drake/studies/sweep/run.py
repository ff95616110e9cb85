"""Running a sweep: :func:`run_sweep` checks its options, locks the output folder, picks
the backend and appends each record to ``results.jsonl`` as it comes."""

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

from afsnc_drake.config import checks
from afsnc_drake.errors import Terminated
from afsnc_drake.studies.common import RunnerOptions, study_session
from afsnc_drake.studies.sweep import pool
from afsnc_drake.studies.sweep.config import (
    MAX_DIAGRAMS_PER_WORKER,
    RESULTS,
    RUN_TIMEOUT,
    WORKER_LOG,
    WORKER_TIMEOUT,
    check_scheduler_address,
    check_sweep,
    expand_runs,
)
from afsnc_drake.studies.sweep.dask_backend import iter_dask
from afsnc_drake.studies.sweep.results import prepare_out
from afsnc_drake.studies.sweep.study import study_of
from afsnc_drake.studies.sweep.summary import write_summary


def _raise_interrupt(signum, frame):
    """SIGTERM, turned into a KeyboardInterrupt (Terminated) so that the sweep stops cleanly."""
    raise Terminated(signum)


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
    options=None,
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
        options: ``workers``, ``backend``, ``scheduler`` and ``progress`` as one
            :class:`~afsnc_drake.studies.common.RunnerOptions` (instead of the keywords).

    Returns:
        A dict: ``total``, ``done_before``, ``done_now``, ``wall_time_s``, ``workers``,
        ``backend``, ``summary``, ``failed`` (the records of the runs that ended as errors).

    Raises:
        ConfigError: bad options or a folder of another study.
        SweepError: the sweep could not finish (its finished runs are on disk).
    """
    options = RunnerOptions.of(options, workers, backend, scheduler, progress)
    check_sweep(cfg)
    study = study_of(cfg)
    backend, scheduler = options.backend, options.scheduler
    checks.choice(backend, "--backend", ("local", "dask"))
    workers = checks.integer(
        int(options.workers or os.cpu_count() or 1), "--workers", low=1, high=1024
    )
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
    # The sweep's Dask cluster, when it needs one, is its backend's (iter_dask): a sweep
    # of a tune or an evaluation gets their cluster's scheduler.
    with study_session(Path(out), options):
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
            out, done = prepare_out(out, study, resume)
            if backend == "local":
                settings["log_path"] = str(out / WORKER_LOG)
            done_ids = {r["id"] for r in done}
            pending = [r for r in runs if r["id"] not in done_ids]
            if max_runs is not None:
                pending = pending[:max_runs]
            if backend == "dask":
                it = iter_dask(study.config, pending, workers, scheduler, settings, worker_timeout)
            elif in_process:
                it = pool.iter_serial(study.config, pending)
            else:
                it = iter(pool.Runner(study.config, pending, workers, settings))
            wall, n_new = _record(it, out, study, len(runs), len(done_ids), options.progress)
        finally:
            for sig, h in handlers.items():
                signal.signal(sig, h)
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
