"""The sweep: expansion, the results file, resume after an interruption (simulated and a
real kill of the command), reuse of diagrams across gains, and parallel = serial."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from afsnc_drake import simulate
from afsnc_drake.cli import main
from afsnc_drake.errors import ConfigError
from afsnc_drake.scenario import load_scenario
from afsnc_drake.sweep import expand_runs, load_sweep, parameter_points, read_results, run_sweep

REPO = Path(__file__).resolve().parent.parent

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


def _ids(out):
    return [r["id"] for r in read_results(Path(out) / "results.jsonl")]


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
    info = run_sweep(cfg, tmp_path / "out", workers=1, progress=False)
    assert info["done_now"] == info["total"] == 8
    records = read_results(tmp_path / "out" / "results.jsonl")
    assert sorted(r["id"] for r in records) == sorted(r["id"] for r in expand_runs(cfg))
    assert all(r["status"] == "ok" for r in records)
    for name in ("summary.md", "summary.json", "rms_distribution.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["meta"]["complete"]


def test_a_sweep_run_equals_a_direct_simulation(tmp_path):
    """Gains changed on a reused diagram (set_params) give the run a fresh build gives."""
    cfg = load_sweep(_write(tmp_path, TINY.replace("initial_q_std: 0.01", "initial_q_std: 0")))
    run_sweep(cfg, tmp_path / "out", workers=1, progress=False)
    records = {r["id"]: r for r in read_results(tmp_path / "out" / "results.jsonl")}
    for p_index, k1 in enumerate([10.0, 20.0]):
        sc = load_scenario("paper")
        sc.duration = 0.3
        sc.controllers.afsnc.k1 = np.array(k1)
        direct = simulate(sc, "afsnc").metrics["rms"]
        np.testing.assert_allclose(
            records[f"afsnc/p{p_index}/s0"]["metrics"]["rms"], direct, rtol=1e-12
        )


def test_seeds_perturb_the_initial_state(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    run_sweep(cfg, tmp_path / "out", workers=1, progress=False)
    rec = {r["id"]: r for r in read_results(tmp_path / "out" / "results.jsonl")}
    assert rec["afsnc/p0/s0"]["metrics"]["rms"] != rec["afsnc/p0/s1"]["metrics"]["rms"]


def test_resume_after_an_interruption_does_every_run_once(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    out = tmp_path / "out"
    first = run_sweep(cfg, out, workers=1, progress=False, max_runs=3)
    assert first["done_now"] == 3
    before = (out / "results.jsonl").read_text()
    with open(out / "results.jsonl", "a") as f:  # a write cut by the interruption
        f.write('{"id": "afsnc/p1/s1", "contr')
    second = run_sweep(cfg, out, resume=True, workers=1, progress=False)
    assert second["done_before"] == 3 and second["done_now"] == 5
    ids = _ids(out)
    assert sorted(ids) == sorted(r["id"] for r in expand_runs(cfg))  # none lost or twice
    assert (out / "results.jsonl").read_text().startswith(before)  # kept as written


def test_results_are_not_overwritten_without_resume(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    run_sweep(cfg, tmp_path / "out", workers=1, progress=False, max_runs=1)
    with pytest.raises(ConfigError, match="--resume"):
        run_sweep(cfg, tmp_path / "out", workers=1, progress=False)


def test_two_sweeps_never_share_an_output_folder(tmp_path):
    from afsnc_drake.sweep import _lock

    (tmp_path / "out").mkdir()
    held = _lock(tmp_path / "out")  # as if another sweep were running there
    try:
        with pytest.raises(ConfigError, match="another sweep"):
            run_sweep(
                load_sweep(_write(tmp_path, TINY)), tmp_path / "out", workers=1, progress=False
            )
    finally:
        held.close()


def test_resume_refuses_a_different_sweep(tmp_path):
    run_sweep(
        load_sweep(_write(tmp_path, TINY)), tmp_path / "out", workers=1, progress=False, max_runs=1
    )
    other = load_sweep(_write(tmp_path, TINY.replace("[10, 20]", "[10, 30]"), "other.yaml"))
    with pytest.raises(ConfigError, match="different"):
        run_sweep(other, tmp_path / "out", resume=True, workers=1, progress=False)


@pytest.mark.parametrize(
    "text,field",
    [
        ("grid: {controller.kp: [1, 2]}", "grid.controller.kp"),
        ("grid: {controller.k1: []}", "grid.controller.k1"),
        ("controllers: [pid]", "controllers[0]"),
        ("seeds: [1, 1]", "seeds"),
        (
            "random: {count: 2, parameters: {controller.k1: {low: 3, high: 1}}}",
            "random.parameters.controller.k1",
        ),
        ("colour: red", "sweep"),
    ],
)
def test_bad_sweep_files_name_the_field(tmp_path, text, field):
    with pytest.raises(ConfigError) as info:
        load_sweep(_write(tmp_path, text))
    assert info.value.field.startswith(field)


def test_cli_exits_2_on_a_bad_sweep_file(tmp_path, capsys):
    path = _write(tmp_path, "grid: {controller.kp: [1]}")
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "grid.controller.kp" in err and "Traceback" not in err


def test_parallel_pool_gives_the_serial_results(tmp_path):
    cfg = load_sweep(_write(tmp_path, TINY))
    run_sweep(cfg, tmp_path / "serial", workers=1, progress=False)
    run_sweep(cfg, tmp_path / "pool", workers=2, progress=False)
    serial = {
        r["id"]: r["metrics"]["rms"] for r in read_results(tmp_path / "serial" / "results.jsonl")
    }
    pool = read_results(tmp_path / "pool" / "results.jsonl")
    assert len({r["worker_pid"] for r in pool}) >= 1
    assert {r["id"]: r["metrics"]["rms"] for r in pool} == serial


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_killed_sweep_resumes_without_losing_or_repeating_runs(tmp_path, sig):
    text = TINY.replace("seeds: [0, 1]", "num_seeds: 15").replace("duration: 0.3", "duration: 1.0")
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [
        sys.executable,
        "-m",
        "afsnc_drake",
        "sweep",
        str(path),
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-progress",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline:
        if (out / "results.jsonl").exists() and len(_ids(out)) >= 5:
            break
        time.sleep(0.05)
    proc.send_signal(sig)
    code = proc.wait(timeout=30)
    assert code == (-9 if sig == signal.SIGKILL else 130)
    done = _ids(out)
    total = len(expand_runs(load_sweep(path)))
    assert 5 <= len(done) < total, "the kill came too late to test anything"
    pids = {r["worker_pid"] for r in read_results(out / "results.jsonl")}
    time.sleep(1.5)  # the workers follow their parent
    for pid in pids:
        assert (
            not os.path.exists(f"/proc/{pid}")
            or Path(f"/proc/{pid}/status").read_text().find("zombie") >= 0
        )
    assert subprocess.run(cmd + ["--resume"], env=env, capture_output=True).returncode == 0
    ids = _ids(out)
    assert len(ids) == total and len(set(ids)) == total
    assert ids[: len(done)] == done


def test_dask_backend_on_a_local_cluster(tmp_path):
    pytest.importorskip(
        "dask.distributed",
        reason="the optional extra afsnc_drake[distributed] (dask[distributed]) is not installed",
    )
    cfg = load_sweep(_write(tmp_path, TINY))
    run_sweep(cfg, tmp_path / "serial", workers=1, progress=False)
    info = run_sweep(cfg, tmp_path / "dask", workers=2, backend="dask", progress=False)
    assert info["done_now"] == 8
    serial = {
        r["id"]: r["metrics"]["rms"] for r in read_results(tmp_path / "serial" / "results.jsonl")
    }
    dask = {r["id"]: r["metrics"]["rms"] for r in read_results(tmp_path / "dask" / "results.jsonl")}
    assert dask == serial


def test_seed_zero_is_the_scenario_as_written(tmp_path):
    (tmp_path / "uni.yaml").write_text(
        "duration: 0.3\ndisturbance: !Uniform {low: [0.0, 0.0], high: [1.0, 1.0], "
        "period: 0.005, seed: 4}\n"
    )
    cfg = load_sweep(_write(tmp_path, "scenario: uni.yaml\ncontrollers: [smc]\nseeds: [0, 1]\n"))
    run_sweep(cfg, tmp_path / "out", workers=1, progress=False)
    rec = {r["id"]: r["metrics"]["rms"] for r in read_results(tmp_path / "out" / "results.jsonl")}
    direct = simulate(load_scenario(str(tmp_path / "uni.yaml")), "smc").metrics["rms"]
    np.testing.assert_allclose(rec["smc/p0/s0"], direct, rtol=1e-12)
    assert rec["smc/p0/s1"] != rec["smc/p0/s0"]
