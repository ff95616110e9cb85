"""The sweep: expansion, the results file, resume after an interruption (simulated and a
real kill of the command), reuse of diagrams across gains, parallel = serial, and the
faults it must survive (a worker that dies, a run that hangs, damaged files, a changed
study). Faults that strike one run are injected into the workers by tests/helpers/sweep_hooks.py;
kills happen when a known number of runs is on disk, never after a sleep."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.sweep_hooks import hook_env

from afsnc_drake.cli.app import main
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.studies.sweep.config import (
    MANIFEST,
    RESULTS,
    SKIPPED,
    expand_runs,
    parameter_points,
)
from afsnc_drake.studies.sweep.results import read_results
from afsnc_drake.studies.sweep.run import run_sweep
from afsnc_drake.studies.sweep.study import load_sweep

TINY = """
scenario: paper
duration: 0.3
controllers: [smc, afsnc]
seeds: [0, 1]
initial_q_std: 0.01
grid:
  controller.k1: [10, 20]
"""


def _write(tmp_path, text, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _records(out):
    return read_results(Path(out) / RESULTS)[0]


def _ids(out):
    return [r["id"] for r in _records(out)]


def _serial(cfg, out, **kwargs):
    return run_sweep(cfg, out, progress=False, in_process=True, **kwargs)


def test_expansion_counts_controllers_points_and_seeds(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY + "  disturbance.amplitude: [0.2, 0.3, 0.4]\n"))
    runs = expand_runs(cfg)
    assert len(runs) == 2 * (2 * 3) * 2
    assert len({r["id"] for r in runs}) == len(runs)


def test_random_points_are_reproducible_and_in_range(tmp_path):
    text = (
        TINY + "random:\n  count: 6\n  seed: 3\n  parameters:\n"
        "    controller.k2: {low: 0.5, high: 2.0, log: true}\n"
    )
    a = parameter_points(load_sweep(_write(tmp_path, text)))
    b = parameter_points(load_sweep(_write(tmp_path, text, "again.yaml")))
    assert a == b and len(a) == 2 * 6
    assert all(0.5 <= p["controller.k2"] <= 2.0 for p in a)


def test_tiny_sweep_writes_results_and_summary(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    info = _serial(cfg, tmp_path / "out")
    assert info["done_now"] == info["total"] == 8 and info["failed"] == []
    records = _records(tmp_path / "out")
    assert sorted(r["id"] for r in records) == sorted(r["id"] for r in expand_runs(cfg))
    assert all(r["status"] == "ok" for r in records)
    for name in ("summary.md", "summary.json", "rms_distribution.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["meta"]["complete"]


def test_a_sweep_run_equals_a_direct_simulation(tmp_path):
    """Gains changed on a reused diagram (set_params) give the run a fresh build gives."""
    cfg = load_sweep(_write(tmp_path, TINY.replace("initial_q_std: 0.01", "initial_q_std: 0")))
    _serial(cfg, tmp_path / "out")
    records = {r["id"]: r for r in _records(tmp_path / "out")}
    for p_index, k1 in enumerate([10.0, 20.0]):
        sc = load_scenario("paper")
        sc.duration = 0.3
        sc.controllers.afsnc.k1 = np.array(k1)
        direct = simulate(sc, "afsnc").metrics["rms"]
        np.testing.assert_allclose(
            records[f"afsnc/p{p_index}/s0"]["metrics"]["rms"], direct, rtol=1e-12
        )


def test_a_reused_diagram_keeps_the_actuators_torque_limit(tmp_path):
    # The second point reuses the first's diagram (only k1 differs, set by set_params): its
    # controller must still get faults.torque_limit as its own limit, as a build gives it.
    from afsnc_drake.studies.sweep import worker

    (tmp_path / "s.yaml").write_text("duration: 0.1\nfaults: {torque_limit: [20.0, 8.0]}\n")
    text = "scenario: s.yaml\ncontrollers: [nnsmc]\ngrid: {controller.k1: [10, 20]}\n"
    worker._CACHE.clear()
    _serial(load_sweep(_write(tmp_path, text)), tmp_path / "out")
    ((loop, _),) = worker._CACHE.values()  # one structure: one diagram for both points
    records = {r["point"]["controller.k1"]: r for r in _records(tmp_path / "out")}
    # Both points' commanded torques stay within the limit (the controller clips them):
    # the paper's first sample alone asks for 38 N m on joint 2 with K1 = 20.
    for record in records.values():
        assert record["status"] == "ok"
        assert np.all(np.array(record["metrics"]["peak_tau"]) <= [20.0, 8.0])
    assert records[10.0]["metrics"]["rms"] != records[20.0]["metrics"]["rms"]


def test_seeds_perturb_the_initial_state(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    _serial(cfg, tmp_path / "out")
    rec = {r["id"]: r for r in _records(tmp_path / "out")}
    assert rec["afsnc/p0/s0"]["metrics"]["rms"] != rec["afsnc/p0/s1"]["metrics"]["rms"]


def test_resume_after_an_interruption_does_every_run_once(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    out = tmp_path / "out"
    first = _serial(cfg, out, max_runs=3)
    assert first["done_now"] == 3
    before = (out / RESULTS).read_text()
    with open(out / RESULTS, "a") as f:  # a write cut by the interruption
        f.write('{"id": "afsnc/p1/s1", "contr')
    with pytest.warns(UserWarning, match="line 4 is incomplete"):
        second = _serial(cfg, out, resume=True)
    assert second["done_before"] == 3 and second["done_now"] == 5
    ids = _ids(out)
    assert sorted(ids) == sorted(r["id"] for r in expand_runs(cfg))  # none lost or twice
    assert (out / RESULTS).read_text().startswith(before)  # kept as written


def test_a_garbled_line_is_reported_by_number_skipped_and_its_run_done_again(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    out = tmp_path / "out"
    _serial(cfg, out)
    lines = (out / RESULTS).read_text().splitlines(keepends=True)
    lost = json.loads(lines[2])["id"]
    lines[2] = lines[2][:40] + "\x00 garbage\n"
    (out / RESULTS).write_text("".join(lines))
    with pytest.warns(UserWarning, match=r"results.jsonl line 3 is not a run record"):
        info = _serial(cfg, out, resume=True)
    assert info["done_now"] == 1 and _ids(out).count(lost) == 1
    assert sorted(_ids(out)) == sorted(r["id"] for r in expand_runs(cfg))
    assert "garbage" in (out / SKIPPED).read_text()  # kept, not destroyed


def test_a_truncated_manifest_is_rewritten_when_the_records_are_this_study(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    out = tmp_path / "out"
    _serial(cfg, out, max_runs=2)
    data = (out / MANIFEST).read_bytes()
    (out / MANIFEST).write_bytes(data[: len(data) // 2])
    with pytest.warns(UserWarning, match="missing or damaged"):
        info = _serial(cfg, out, resume=True)
    assert info["done_now"] == 6
    assert json.loads((out / MANIFEST).read_text())["config"]["scenario"] == "paper"


@pytest.mark.parametrize("edited", ["scenario", "model"])
def test_resume_refuses_a_study_whose_files_changed(tmp_path, edited):
    urdf = (Path(__file__).parents[3] / "afsnc_drake/models/two_link_arm.urdf").read_text()
    (tmp_path / "arm.urdf").write_text(urdf)
    (tmp_path / "s.yaml").write_text("duration: 0.3\nplant: {model: arm.urdf}\n")
    path = _write(tmp_path, "scenario: s.yaml\ncontrollers: [smc]\nseeds: [0, 1, 2]\n")
    out = tmp_path / "out"
    _serial(load_sweep(path), out, max_runs=1)
    if edited == "scenario":
        (tmp_path / "s.yaml").write_text("duration: 0.3\nplant: {model: arm.urdf, gravity: 5}\n")
    else:
        (tmp_path / "arm.urdf").write_text(urdf.replace('mass value="1.0"', 'mass value="2.0"'))
    with pytest.raises(ConfigError) as info:
        _serial(load_sweep(path), out, resume=True)
    assert info.value.field == "--resume"
    assert f"the {edited} file" in info.value.message and "changed" in info.value.message
    assert len(_ids(out)) == 1  # nothing mixed in


def test_results_are_not_overwritten_without_resume(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    _serial(cfg, tmp_path / "out", max_runs=1)
    with pytest.raises(ConfigError, match="--resume"):
        _serial(cfg, tmp_path / "out")


def test_two_sweeps_never_share_an_output_folder(tmp_path):
    from afsnc_drake.studies.common import lock_folder

    (tmp_path / "out").mkdir()
    held = lock_folder(tmp_path / "out")  # as if another sweep were running there
    try:
        with pytest.raises(ConfigError, match="another sweep"):
            _serial(load_sweep(_write(tmp_path, TINY)), tmp_path / "out")
    finally:
        held.close()


def test_resume_refuses_a_different_sweep(tmp_path):
    _serial(load_sweep(_write(tmp_path, TINY)), tmp_path / "out", max_runs=1)
    other = load_sweep(_write(tmp_path, TINY.replace("[10, 20]", "[10, 30]"), "other.yaml"))
    with pytest.raises(ConfigError, match="different"):
        _serial(other, tmp_path / "out", resume=True)


@pytest.mark.parametrize(
    "text,field",
    [
        ("grid: {controller.kq: [1, 2]}", "grid.controller.kq"),
        ("grid: {controller.k1: []}", "grid.controller.k1"),
        ("grid: {controller.k1: [10, 0]}", "grid.controller.k1"),
        ("controllers: [pid]", "controllers[0]"),
        ("seeds: [1, 1]", "seeds"),
        (
            "random: {count: 2, parameters: {controller.k1: {low: 3, high: 1}}}",
            "random.parameters.controller.k1",
        ),
        (
            "random: {count: 2, parameters: {controller.k2: {low: -1, high: 1}}}",
            "random.parameters.controller.k2.low",
        ),
        ("colour: red", "colour"),
        ("random: {count: 2, parameters: {controller.k1: {lo: 1}}}", "random.parameters"),
    ],
)
def test_bad_sweep_files_name_the_field(tmp_path, text, field):
    with pytest.raises(ConfigError) as info:
        load_sweep(_write(tmp_path, text))
    assert info.value.field.startswith(field)


def test_cli_exits_2_on_a_bad_sweep_file(tmp_path, capsys):
    path = _write(tmp_path, "grid: {controller.kq: [1]}")
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "grid.controller.kq" in err and "Traceback" not in err


def test_parallel_workers_give_the_serial_results(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    _serial(cfg, tmp_path / "serial")
    run_sweep(cfg, tmp_path / "pool", workers=2, progress=False)
    serial = {r["id"]: r["metrics"]["rms"] for r in _records(tmp_path / "serial")}
    pool = _records(tmp_path / "pool")
    pids = {r["worker_pid"] for r in pool}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2  # in at most 2 worker processes
    assert {r["id"]: r["metrics"]["rms"] for r in pool} == serial


def test_workers_import_the_parents_package_not_the_working_directorys(tmp_path, monkeypatch):
    # A sweep started in a folder that holds another afsnc_drake (a source checkout next
    # to an installed package): ``python -c`` puts the working directory first, and a
    # worker must still import the package its parent runs.
    decoy = tmp_path / "checkout" / "afsnc_drake"
    decoy.mkdir(parents=True)
    (decoy / "__init__.py").write_text("raise ImportError('the decoy package was imported')\n")
    cfg = load_sweep(_write(tmp_path, "scenario: paper\nduration: 0.05\ncontrollers: [smc]\n"))
    monkeypatch.chdir(decoy.parent)
    run_sweep(cfg, tmp_path / "pool", workers=1, progress=False)
    (record,) = _records(tmp_path / "pool")
    assert record["status"] == "ok" and record["worker_pid"] != os.getpid()


def test_workers_are_replaced_after_their_diagram_budget(tmp_path):
    # Every run has its own structure (the disturbance), so each needs a new diagram; with
    # a budget of 2 diagrams per worker, the 5 runs take 3 worker processes.
    text = (
        "duration: 0.05\ncontrollers: [smc]\n"
        "grid: {disturbance.amplitude: [0.1, 0.2, 0.3, 0.4, 0.5]}\n"
    )
    cfg = load_sweep(_write(tmp_path, text))
    run_sweep(cfg, tmp_path / "out", workers=1, progress=False, max_diagrams=2)
    records = _records(tmp_path / "out")
    by_pid = {}
    for r in records:
        by_pid.setdefault(r["worker_pid"], []).append(r["worker_diagrams"])
    assert sorted(len(v) for v in by_pid.values()) == [1, 2, 2]
    assert all(r["status"] == "ok" for r in records)


def _sweep_cmd(path, out, *extra):
    return [
        sys.executable,
        "-m",
        "afsnc_drake",
        "sweep",
        str(path),
        "--out",
        str(out),
        "--no-progress",
        *extra,
    ]


def _run_cmd(cmd, env, timeout=120):
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    return proc.returncode, proc.stderr


FAULTY = "duration: 0.1\ncontrollers: [smc]\ngrid: {controller.k1: [10, 11, 12, 13, 14, 15]}\n"


def test_a_run_that_kills_its_worker_is_tried_twice_then_an_error(tmp_path):
    path = _write(tmp_path, FAULTY)
    status, err = _run_cmd(
        _sweep_cmd(path, tmp_path / "out", "--workers", "2"), hook_env(tmp_path, "kill:smc/p2/s0")
    )
    records = {r["id"]: r for r in _records(tmp_path / "out")}
    assert status == 1 and len(records) == 6
    assert records["smc/p2/s0"]["status"] == "error"
    assert "died of SIGKILL" in records["smc/p2/s0"]["message"]
    assert records["smc/p2/s0"]["attempts"] == 2
    assert all(r["status"] == "ok" for k, r in records.items() if k != "smc/p2/s0")
    last = err.strip().splitlines()[-1]
    assert last.startswith("afsnc-drake: error: 1 of 6 runs failed") and "Traceback" not in err


def test_a_worker_killed_once_costs_nothing(tmp_path):
    path = _write(tmp_path, FAULTY)
    status, err = _run_cmd(
        _sweep_cmd(path, tmp_path / "out", "--workers", "1"),
        hook_env(tmp_path, "kill-once:smc/p3/s0"),
    )
    records = {r["id"]: r for r in _records(tmp_path / "out")}
    assert status == 0, err
    assert all(r["status"] == "ok" for r in records.values()) and len(records) == 6
    assert records["smc/p3/s0"]["attempts"] == 2 and records["smc/p0/s0"]["attempts"] == 1


def test_a_run_that_hangs_is_stopped_at_the_timeout(tmp_path):
    path = _write(tmp_path, FAULTY)
    t0 = time.monotonic()
    status, _ = _run_cmd(
        _sweep_cmd(path, tmp_path / "out", "--workers", "1", "--run-timeout", "1"),
        hook_env(tmp_path, "sleep:smc/p1/s0"),
    )
    records = {r["id"]: r for r in _records(tmp_path / "out")}
    assert status == 1 and time.monotonic() - t0 < 60
    assert records["smc/p1/s0"]["status"] == "error"
    assert records["smc/p1/s0"]["message"].startswith("timed out")
    assert sum(r["status"] == "ok" for r in records.values()) == 5


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_killed_sweep_resumes_without_losing_or_repeating_runs(tmp_path, sig):
    # Runs of seed >= 3 block in the first sweep, so exactly the three runs smc/p0/s0..s2
    # (the first in the sweep's order) are on disk when the signal comes.
    path = _write(tmp_path, "duration: 0.1\ncontrollers: [smc]\nnum_seeds: 8\n")
    out = tmp_path / "out"
    cmd = _sweep_cmd(path, out, "--workers", "1")
    proc = subprocess.Popen(
        cmd,
        env=hook_env(tmp_path, "block-from-seed:3"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while len(_ids(out)) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(sig)
    code = proc.wait(timeout=60)
    assert code == (-9 if sig == signal.SIGKILL else 130)
    done = _ids(out)
    assert sorted(done) == [f"smc/p0/s{k}" for k in range(3)]
    pids = {r["worker_pid"] for r in _records(out)}
    deadline = time.monotonic() + 30  # the workers follow their parent (within 0.5 s)
    while any(_alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in pids)
    status, err = _run_cmd(cmd + ["--resume"], hook_env(tmp_path, None))
    assert status == 0, err
    ids = _ids(out)
    assert len(ids) == 8 and len(set(ids)) == 8
    assert ids[: len(done)] == done


def _alive(pid):
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "zombie" not in status


def test_dask_backend_on_a_local_cluster(tmp_path):
    pytest.importorskip(
        "dask.distributed",
        reason="the optional extra afsnc_drake[distributed] (dask[distributed]) is not installed",
    )
    cfg = load_sweep(_write(tmp_path, TINY))
    _serial(cfg, tmp_path / "serial")
    info = run_sweep(cfg, tmp_path / "dask", workers=2, backend="dask", progress=False)
    assert info["done_now"] == 8
    serial = {r["id"]: r["metrics"]["rms"] for r in _records(tmp_path / "serial")}
    dask = {r["id"]: r["metrics"]["rms"] for r in _records(tmp_path / "dask")}
    assert dask == serial


def test_no_dask_scheduler_is_a_clear_error_after_the_timeout(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    path = _write(tmp_path, "duration: 0.1\ncontrollers: [smc]\n")
    argv = ["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress", "--backend"]
    argv += ["dask", "--scheduler", "tcp://127.0.0.1:9", "--worker-timeout", "2"]
    t0 = time.monotonic()
    assert main(argv) == 2
    assert time.monotonic() - t0 < 30
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("afsnc-drake: error: --scheduler: no Dask scheduler answered")


def test_seed_zero_is_the_scenario_as_written(tmp_path):
    (tmp_path / "uni.yaml").write_text(
        "duration: 0.3\ndisturbance: !Uniform {low: [0.0, 0.0], high: [1.0, 1.0], "
        "period: 0.005, seed: 4}\n"
    )
    cfg = load_sweep(_write(tmp_path, "scenario: uni.yaml\ncontrollers: [smc]\nseeds: [0, 1]\n"))
    _serial(cfg, tmp_path / "out")
    rec = {r["id"]: r["metrics"]["rms"] for r in _records(tmp_path / "out")}
    direct = simulate(load_scenario(str(tmp_path / "uni.yaml")), "smc").metrics["rms"]
    np.testing.assert_allclose(rec["smc/p0/s0"], direct, rtol=1e-12)
    assert rec["smc/p0/s1"] != rec["smc/p0/s0"]
