"""The Dask backend of the sweep: :func:`run_isolated` (what a Dask worker runs: the run in
a child process of its own) and :func:`iter_dask`, which submits the runs and yields their
records."""

import threading
import time
import typing

from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.common import DASK_MISSING, start_local_cluster
from afsnc_drake.studies.sweep.config import ATTEMPTS, SweepError
from afsnc_drake.studies.sweep.pool import Child
from afsnc_drake.studies.sweep.worker import failed_record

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
            child = _LOCAL.child = Child(settings)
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
            return failed_record(
                run, f"timed out: still running after {settings['run_timeout']:g} s", attempt
            )
        death = child.death()
        child.kill()
        _LOCAL.child = None
    return failed_record(run, f"{death} twice while running it", ATTEMPTS)


def iter_dask(
    cfg_json: dict,
    runs: list,
    workers: int,
    scheduler: typing.Optional[str],
    settings: dict,
    worker_timeout: float,
) -> typing.Iterator[dict]:
    """Submits ``runs`` to a Dask cluster (the one at ``scheduler``, or a LocalCluster of
    ``workers``) and yields each run's record as it finishes (see the docstring of
    :mod:`afsnc_drake.studies.sweep` for what a dead worker or scheduler does).

    Raises:
        ConfigError: dask missing, or no scheduler at ``scheduler``.
        SweepError: no scheduler or worker for ``worker_timeout`` seconds, or runs lost
            with the connection.
    """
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
                    record = failed_record(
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
