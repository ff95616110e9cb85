"""Fault injection into ``afsnc-drake sweep`` (docs/ROBUSTNESS.md section 5).

Each case runs the command line as its own process (``python -m afsnc_drake sweep``) on a
small sweep, injects one fault, and records what the command did: its exit status, how many
runs are in ``results.jsonl`` and their status, its last line on stderr, or "hang" when it
had not ended after the timeout (it is then killed). The faults:

- a local pool worker killed with SIGKILL from outside while it runs (what the kernel's OOM
  killer does), once;
- a run that kills its own worker every time it is tried (a "poison" run);
- a run that allocates beyond the address-space limit (RLIMIT_AS) set in its worker;
- a run that raises (every run of the sweep);
- results.jsonl with a garbled line in the middle, then ``--resume``;
- sweep.json cut in half, then ``--resume``;
- the scenario file, or the URDF it names, edited between an interrupted sweep and its
  ``--resume``;
- on Dask (an external scheduler and one ``dask worker`` process with two worker processes
  under a nanny): a poison run, a run that kills its Dask worker every time (Dask's
  KilledWorker), the scheduler killed mid-sweep, and every worker killed mid-sweep.

Faults that must strike one particular run are injected by a ``sitecustomize`` module put
first on ``PYTHONPATH`` (so that it runs in every process of the sweep, workers included):
it wraps ``afsnc_drake.loop.simulation.run_loop`` and acts on runs whose controller gain k1 is
666 (kill the process that runs it), 777 (allocate past RLIMIT_AS) or 999 (raise), and on
Dask kills the Dask worker process itself for k1 = 555. The code under test
is not changed, so the same cases measure older code: ``--pythonpath DIR`` imports
``afsnc_drake`` from a checkout.

The memory case runs a sweep of ``--memory-runs`` runs (default 2000) in which every run has
its own structure (a random ``disturbance.amplitude``, so each one needs a new diagram) and
samples the resident memory (RSS) of every worker process every 0.2 s.

It needs psutil (installed with the ``distributed`` extra, as is Dask).

Usage::

    python benchmarks/sweep_faults.py --json benchmarks/sweep_faults.json   # ~5 minutes
    python benchmarks/sweep_faults.py --only poison corrupt_line            # some cases
    python benchmarks/sweep_faults.py --memory-runs 2000 --only memory
"""

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil

HOOK = """
import os
if os.environ.get("AFSNC_FAULT_HOOK"):
    import afsnc_drake.loop.simulation as _simulation

    _run_loop = _simulation.run_loop

    def run_loop(loop, *args, **kwargs):
        k1 = float(loop.controller.params.k1[0])
        if k1 == 666.0:
            os.kill(os.getpid(), 9)
        if k1 == 777.0:
            import resource
            import numpy as np
            size = int(open("/proc/self/statm").read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
            resource.setrlimit(resource.RLIMIT_AS, (size + (200 << 20), resource.RLIM_INFINITY))
            hog = np.ones((1 << 30) // 8)  # 1 GB: beyond the limit
            del hog
        if k1 == 999.0:
            raise RuntimeError("injected failure")
        return _run_loop(loop, *args, **kwargs)

    _simulation.run_loop = run_loop

    import afsnc_drake.studies.sweep.dask_backend as _sweep

    if hasattr(_sweep, "run_isolated"):  # on Dask, the run goes to a child of the worker
        _run_isolated = _sweep.run_isolated

        def run_isolated(cfg_json, run, settings):
            if run["point"].get("controller.k1") == 555.0:
                os.kill(os.getpid(), 9)  # the Dask worker itself
            return _run_isolated(cfg_json, run, settings)

        _sweep.run_isolated = run_isolated
    else:  # older code ran the run in the Dask worker
        _run_loop_555 = _simulation.run_loop

        def run_loop(loop, *args, **kwargs):
            if float(loop.controller.params.k1[0]) == 555.0:
                os.kill(os.getpid(), 9)
            return _run_loop_555(loop, *args, **kwargs)

        _simulation.run_loop = run_loop
"""

BASE = "scenario: paper\ncontrollers: [smc]\n"


def _grid(values):
    return "grid:\n  controller.k1: [" + ", ".join(str(v) for v in values) + "]\n"


class Sweep:
    """One sweep command in a scratch folder.

    Args:
        folder: the scratch folder.
        text: the sweep file's YAML.
        env: the environment of the command.
        args: extra command-line arguments.
    """

    def __init__(self, folder, text, env, args=()):
        self.folder = Path(folder)
        self.path = self.folder / "sweep.yaml"
        self.path.write_text(text)
        self.out = self.folder / "out"
        self.env = env
        self.args = list(args)

    def command(self, *extra):
        return [
            sys.executable,
            "-m",
            "afsnc_drake",
            "sweep",
            str(self.path),
            "--out",
            str(self.out),
            "--no-progress",
            *self.args,
            *extra,
        ]

    def start(self, *extra):
        self.proc = subprocess.Popen(
            self.command(*extra),
            env=self.env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        self.t0 = time.perf_counter()
        return self.proc

    def wait(self, timeout):
        """Waits for the command; kills its process group at ``timeout``.

        Returns:
            (exit status or None for a hang, stderr text, wall seconds).
        """
        try:
            _, err = self.proc.communicate(timeout=timeout)
            status = self.proc.returncode
        except subprocess.TimeoutExpired:
            _kill_group(self.proc.pid)
            _, err = self.proc.communicate()
            status = None
        return status, err.decode(errors="replace"), time.perf_counter() - self.t0

    def run(self, *extra, timeout=120):
        self.start(*extra)
        return self.wait(timeout)

    def records(self):
        """The records of results.jsonl that parse (garbled lines are skipped)."""
        path = self.out / "results.jsonl"
        if not path.exists():
            return []
        out = []
        for line in path.read_text(errors="replace").splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                pass
        return out

    def wait_for_records(self, count, timeout=120):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if len(self.records()) >= count:
                return True
            if self.proc.poll() is not None:
                return False
            time.sleep(0.05)
        return False


def _kill_group(pid):
    try:
        os.killpg(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _workers_of(pid):
    """The worker processes (spawned Python children) of the sweep process ``pid``."""
    try:
        children = psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []
    workers = []
    for child in children:
        try:
            cmd = " ".join(child.cmdline())
        except psutil.Error:
            continue
        if "resource_tracker" in cmd or "semaphore_tracker" in cmd:
            continue
        # multiprocessing's workers (the code before issue #12) or the sweep's own.
        if "spawn_main" in cmd or "forkserver" in cmd or "_worker_entry" in cmd:
            workers.append(child)
    return workers


def _last_line(err):
    lines = [line for line in err.splitlines() if line.strip()]
    if not lines:
        return ""
    tb = [line for line in lines if line.startswith(("Traceback", "  File"))]
    last = lines[-1]
    return ("traceback: " if tb else "") + last[:240]


def _describe(status, err, wall, sweep, expected_runs):
    records = sweep.records()
    ids = {r.get("id") for r in records}
    by_status = {}
    for r in {r.get("id"): r for r in records}.values():
        by_status[r.get("status")] = by_status.get(r.get("status"), 0) + 1
    counts = ", ".join(f"{v} {k}" for k, v in sorted(by_status.items(), key=str)) or "none"
    if status is None:
        what = f"hang: still running after {wall:.0f} s (killed)"
    elif "Traceback" in err:
        what = f"exit {status}, traceback"
    else:
        what = f"exit {status}"
    return {
        "outcome": what,
        "exit": status,
        "runs_on_disk": f"{len(ids)}/{expected_runs}",
        "records": counts,
        "duplicates": len(records) - len(ids),
        "stderr": _last_line(err).replace(str(sweep.folder), "DIR"),
        "wall_s": round(wall, 1),
    }


# --- local pool -----------------------------------------------------------------------------
def case_killed_worker(env, folder, timeout):
    """A pool worker SIGKILLed from outside while it runs (as the OOM killer would)."""
    text = BASE + "duration: 2.0\n" + _grid(range(10, 40)) + "seeds: [0]\n"
    sweep = Sweep(folder, text, env, ["--workers", "2"])
    sweep.start()
    killed = None
    if sweep.wait_for_records(5):
        workers = _workers_of(sweep.proc.pid)
        if workers:
            killed = workers[0].pid
            os.kill(killed, signal.SIGKILL)
    status, err, wall = sweep.wait(timeout)
    row = _describe(status, err, wall, sweep, 30)
    row["note"] = f"killed worker pid {killed} after 5 runs" if killed else "no worker found"
    return row


def case_poison(env, folder, timeout):
    """A run that kills its own worker every time it is tried."""
    values = list(range(10, 39)) + [666]
    sweep = Sweep(folder, BASE + "duration: 0.5\n" + _grid(values), env, ["--workers", "2"])
    status, err, wall = sweep.run(timeout=timeout)
    return _describe(status, err, wall, sweep, 30)


def case_memory_limit(env, folder, timeout):
    """A run that allocates beyond the RLIMIT_AS set in its worker."""
    values = list(range(10, 39)) + [777]
    sweep = Sweep(folder, BASE + "duration: 0.5\n" + _grid(values), env, ["--workers", "2"])
    status, err, wall = sweep.run(timeout=timeout)
    return _describe(status, err, wall, sweep, 30)


def case_all_runs_fail(env, folder, timeout):
    """Every run raises (an injected RuntimeError)."""
    sweep = Sweep(folder, BASE + "duration: 0.5\n" + _grid([999]) + "num_seeds: 5\n", env)
    status, err, wall = sweep.run("--workers", "1", timeout=timeout)
    return _describe(status, err, wall, sweep, 5)


def _finished_sweep(env, folder, runs=10):
    text = BASE + "duration: 0.5\n" + _grid(range(10, 10 + runs))
    sweep = Sweep(folder, text, env, ["--workers", "1"])
    sweep.run(timeout=300)
    return sweep


def case_corrupt_line(env, folder, timeout):
    """results.jsonl with a garbled line in the middle, then --resume."""
    sweep = _finished_sweep(env, folder)
    path = sweep.out / "results.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = lines[3][: len(lines[3]) // 2] + "\x00garbage\n"
    path.write_text("".join(lines))
    status, err, wall = sweep.run("--resume", timeout=timeout)
    return _describe(status, err, wall, sweep, 10)


def case_truncated_manifest(env, folder, timeout):
    """sweep.json cut in half (a crash while writing it), then --resume."""
    sweep = _finished_sweep(env, folder)
    path = sweep.out / "sweep.json"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    status, err, wall = sweep.run("--resume", timeout=timeout)
    return _describe(status, err, wall, sweep, 10)


def _interrupted_sweep(env, folder, scenario_text, urdf_text=None):
    folder = Path(folder)
    if urdf_text is not None:
        (folder / "arm.urdf").write_text(urdf_text)
    (folder / "scenario.yaml").write_text(scenario_text)
    text = "scenario: scenario.yaml\ncontrollers: [smc]\n" + _grid(range(10, 30))
    sweep = Sweep(folder, text, env, ["--workers", "1"])
    sweep.start()
    sweep.wait_for_records(3)
    os.killpg(sweep.proc.pid, signal.SIGINT)
    sweep.wait(60)
    return sweep


def case_edited_scenario(env, folder, timeout):
    """The scenario edited between an interrupted sweep and its --resume."""
    sweep = _interrupted_sweep(env, folder, "duration: 1.0\n")
    (Path(folder) / "scenario.yaml").write_text("duration: 1.0\nplant: {gravity: 5.0}\n")
    status, err, wall = sweep.run("--resume", timeout=timeout)
    return _describe(status, err, wall, sweep, 20)


def case_edited_urdf(env, folder, timeout):
    """The URDF the scenario names edited between an interrupted sweep and its --resume."""
    import importlib.util

    package = Path(importlib.util.find_spec("afsnc_drake").origin).parent
    urdf = (package / "models" / "two_link_arm.urdf").read_text()
    sweep = _interrupted_sweep(
        env, folder, "duration: 1.0\nplant: {model: arm.urdf}\n", urdf_text=urdf
    )
    (Path(folder) / "arm.urdf").write_text(
        urdf.replace('<mass value="1.0"/>', '<mass value="2.0"/>')
    )
    status, err, wall = sweep.run("--resume", timeout=timeout)
    return _describe(status, err, wall, sweep, 20)


# --- Dask -----------------------------------------------------------------------------------
def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DaskCluster:
    """An external scheduler and one ``dask worker`` process (nanny, 2 worker processes)."""

    def __init__(self, env, folder):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        bindir = Path(sys.executable).parent
        log = open(Path(folder) / "dask.log", "w")
        self.scheduler = subprocess.Popen(
            [
                str(bindir / "dask"),
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(self.port),
                "--no-dashboard",
            ],
            env=env,
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
        time.sleep(3)
        self.worker = subprocess.Popen(
            [
                str(bindir / "dask"),
                "worker",
                self.address,
                "--nworkers",
                "2",
                "--nthreads",
                "1",
                "--no-dashboard",
            ],
            env=env,
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
        self._wait_for_workers(2)

    def _wait_for_workers(self, count, timeout=90):
        from distributed import Client

        deadline = time.time() + timeout
        with Client(self.address, timeout=30) as client:
            while time.time() < deadline:
                if len(client.scheduler_info()["workers"]) >= count:
                    return
                time.sleep(0.5)
        raise RuntimeError("the Dask workers did not start")

    def close(self):
        for proc in (self.worker, self.scheduler):
            _kill_group(proc.pid)
            proc.wait()


def _dask_sweep(env, folder, text, cluster):
    return Sweep(folder, text, env, ["--backend", "dask", "--scheduler", cluster.address])


def case_dask_poison(env, folder, timeout):
    """On Dask, a run that kills the process running it every time."""
    cluster = DaskCluster(env, folder)
    try:
        values = list(range(10, 29)) + [666]
        sweep = _dask_sweep(env, folder, BASE + "duration: 0.5\n" + _grid(values), cluster)
        status, err, wall = sweep.run(timeout=timeout)
        return _describe(status, err, wall, sweep, 20)
    finally:
        cluster.close()


def case_dask_killed_worker(env, folder, timeout):
    """On Dask, a run that kills its Dask worker process every time (KilledWorker)."""
    cluster = DaskCluster(env, folder)
    try:
        values = list(range(10, 29)) + [555]
        sweep = _dask_sweep(env, folder, BASE + "duration: 0.5\n" + _grid(values), cluster)
        status, err, wall = sweep.run(timeout=timeout)
        return _describe(status, err, wall, sweep, 20)
    finally:
        cluster.close()


def _dask_kill_during(env, folder, timeout, victim):
    """A 40-run Dask sweep whose ``victim`` (``scheduler`` or ``worker``, a process group
    of the cluster) is killed once 3 runs are on disk."""
    cluster = DaskCluster(env, folder)
    try:
        text = BASE + "duration: 2.0\n" + _grid(range(10, 50))
        sweep = _dask_sweep(env, folder, text, cluster)
        sweep.start(*_worker_timeout(env))
        sweep.wait_for_records(3)
        _kill_group(getattr(cluster, victim).pid)
        status, err, wall = sweep.wait(timeout)
        return _describe(status, err, wall, sweep, 40)
    finally:
        cluster.close()


def case_dask_scheduler_gone(env, folder, timeout):
    """On Dask, the scheduler killed while the sweep runs."""
    return _dask_kill_during(env, folder, timeout, "scheduler")


def case_dask_workers_gone(env, folder, timeout):
    """On Dask, every worker killed while the sweep runs (the scheduler stays)."""
    return _dask_kill_during(env, folder, timeout, "worker")


def _worker_timeout(env):
    """``--worker-timeout 20`` when the code under test has that option (older code has
    not), else nothing."""
    return ("--worker-timeout", "20") if _has_option(env, "--worker-timeout") else ()


def _has_option(env, option):
    help_text = subprocess.run(
        [sys.executable, "-m", "afsnc_drake", "sweep", "--help"],
        env=env,
        capture_output=True,
        text=True,
    ).stdout
    return option in help_text


# --- memory ---------------------------------------------------------------------------------
def case_memory(env, folder, timeout, runs=2000, workers=2):
    """Peak RSS per worker over a sweep in which every run needs a new diagram."""
    text = (
        BASE + "duration: 0.05\n"
        f"random: {{count: {runs}, seed: 0, parameters: "
        "{disturbance.amplitude: {low: 0.1, high: 0.5}}}\n"
    )
    sweep = Sweep(folder, text, env, ["--workers", str(workers)])
    sweep.start()
    peak = {}
    samples = []
    stop = threading.Event()

    def sample():
        while not stop.is_set():
            done = None
            for worker in _workers_of(sweep.proc.pid):
                try:
                    rss = worker.memory_info().rss
                except psutil.Error:
                    continue
                peak[worker.pid] = max(peak.get(worker.pid, 0), rss)
                if done is None:
                    done = len(sweep.records())
                samples.append((round(time.perf_counter() - sweep.t0, 1), done, worker.pid, rss))
            time.sleep(0.2)

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    status, err, wall = sweep.wait(timeout)
    stop.set()
    thread.join()
    row = _describe(status, err, wall, sweep, runs)
    mb = {pid: rss / 2**20 for pid, rss in peak.items()}
    row.update(
        worker_processes=len(mb),
        peak_worker_rss_mb=round(max(mb.values()), 1) if mb else None,
        first_sample_rss_mb=round(min(s[3] for s in samples) / 2**20, 1) if samples else None,
        rss_at_quarters_mb=_quarters(samples, runs),
    )
    return row


def _quarters(samples, runs):
    """The largest worker RSS seen when 25, 50, 75 and 100% of the runs were on disk."""
    out = []
    for q in (0.25, 0.5, 0.75, 1.0):
        seen = [s[3] for s in samples if s[1] is not None and s[1] <= q * runs]
        out.append(round(max(seen) / 2**20, 1) if seen else None)
    return out


CASES = {
    "killed_worker": case_killed_worker,
    "poison": case_poison,
    "memory_limit": case_memory_limit,
    "all_runs_fail": case_all_runs_fail,
    "corrupt_line": case_corrupt_line,
    "truncated_manifest": case_truncated_manifest,
    "edited_scenario": case_edited_scenario,
    "edited_urdf": case_edited_urdf,
    "dask_poison": case_dask_poison,
    "dask_killed_worker": case_dask_killed_worker,
    "dask_scheduler_gone": case_dask_scheduler_gone,
    "dask_workers_gone": case_dask_workers_gone,
    "memory": case_memory,
}


def main(argv=None):
    """Runs the cases and prints (or writes) their outcomes as JSON.

    Args:
        argv: command-line arguments (None: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pythonpath", help="import afsnc_drake from this folder")
    parser.add_argument("--only", nargs="*", choices=sorted(CASES), help="run only these")
    parser.add_argument("--json", help="write the outcomes to this file")
    parser.add_argument(
        "--merge", action="store_true", help="update the cases run in --json, keep the others"
    )
    parser.add_argument("--timeout", type=float, default=150.0, help="seconds before 'hang'")
    parser.add_argument("--memory-runs", type=int, default=2000)
    args = parser.parse_args(argv)
    results = {}
    with tempfile.TemporaryDirectory() as hook_dir:
        (Path(hook_dir) / "sitecustomize.py").write_text(HOOK)
        path = [hook_dir] + ([args.pythonpath] if args.pythonpath else [])
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(path), "AFSNC_FAULT_HOOK": "1"}
        for name in args.only or list(CASES):
            with tempfile.TemporaryDirectory() as folder:
                kwargs = {"runs": args.memory_runs} if name == "memory" else {}
                timeout = 3600 if name == "memory" else args.timeout
                t0 = time.perf_counter()
                try:
                    row = CASES[name](env, folder, timeout, **kwargs)
                except Exception as exc:  # the harness itself failed: say so
                    row = {"outcome": f"harness error: {type(exc).__name__}: {exc}"}
                row["case"] = name
                row["doc"] = CASES[name].__doc__.strip()
                results[name] = row
                print(
                    f"{name:20s} {row['outcome']} ({time.perf_counter() - t0:.0f} s)",
                    file=sys.stderr,
                    flush=True,
                )
    if args.merge and args.json and Path(args.json).exists():
        results = {**json.loads(Path(args.json).read_text()), **results}
    text = json.dumps(results, indent=1)
    if args.json:
        Path(args.json).write_text(text + "\n")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
