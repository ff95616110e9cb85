"""The home-made process pool of the sweep: worker processes (:class:`Child`) and the
:class:`Runner` that feeds them with retry, timeout and recycling; :func:`iter_serial` runs
in this process (docs/DESIGN.md says why the pool is not pebble's, yet)."""

import collections
import json
import multiprocessing.connection
import os
import signal
import sys
import time
import typing

from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.sweep import worker
from afsnc_drake.studies.sweep.config import ATTEMPTS, SweepError
from afsnc_drake.studies.sweep.worker import EXIT_NO_MEMORY, failed_record


class Child:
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
            "from afsnc_drake.studies.sweep.worker import worker_entry; "
            f"worker_entry({task_read}, {result_write}, {os.getpid()}, {config!r})"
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


class Runner:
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
        self.children.append(Child(self.settings))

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
                if child.process.poll() == EXIT_NO_MEMORY:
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
        return failed_record(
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
                        yield failed_record(
                            run, f"timed out: still running after {timeout:g} s (stopped)", 1
                        )
        finally:
            self.close()


def iter_serial(cfg_json: dict, runs: list) -> typing.Iterator[dict]:
    """Runs ``runs`` one after another in this process (no isolation, retry, timeout or
    recycling) and yields their records."""
    for run in runs:
        record = worker.run_one(cfg_json, run)
        record["attempts"] = 1
        yield record
