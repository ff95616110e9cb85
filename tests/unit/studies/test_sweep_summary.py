"""The sweep's summary and sampling checked by their effect: summary.json against numpy
on results.jsonl, the counts of each status, the log-uniform sampling of ``log: true``, and
the range and mean of the ``!Uniform`` disturbance that the closed loop actually sees.

Only the sweep's public functions are used (``summarize``, ``write_summary``,
``parameter_points``, ``expand_runs``, ``run_sweep``, ``load_sweep``).
"""

import json

import numpy as np
import pytest
from helpers.scopes import module_unless_mutating
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.loop.assembly import add_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.studies.sweep.config import expand_runs, parameter_points
from afsnc_drake.studies.sweep.run import run_sweep
from afsnc_drake.studies.sweep.study import load_sweep
from afsnc_drake.studies.sweep.summary import summarize, write_summary

STATS = ("rms_median", "rms_mean", "rms_p95", "rms_max")


def _numpy_stats(rms):
    rms = np.asarray(rms, dtype=float)
    return {
        "rms_median": np.median(rms, axis=0),
        "rms_mean": np.mean(rms, axis=0),
        "rms_p95": np.percentile(rms, 95, axis=0),
        "rms_max": np.max(rms, axis=0),
    }


def _record(kind, seed, status, rms=None, point_index=0):
    metrics = None
    if status == "ok":
        metrics = {"rms": list(rms), "rms_late": list(rms), "peak_tau": [1.0] * len(rms)}
        metrics["wall_time_s"] = 0.01 * (seed + 1)
    return {
        "id": f"{kind}/p{point_index}/s{seed}",
        "controller": kind,
        "seed": seed,
        "point_index": point_index,
        "point": {},
        "status": status,
        "metrics": metrics,
        "message": None if status == "ok" else status,
    }


def test_hand_checked_statistics_of_five_runs():
    # RMS of joint 1 over five runs: 1, 2, 3, 4, 10 -> median 3, mean 4, max 10,
    # p95 (linear interpolation at 0.95 * 4 = 3.8) = 4 + 0.8 * 6 = 8.8. Joint 2 is ten times
    # joint 1 reversed in run order.
    j1 = [4.0, 1.0, 10.0, 3.0, 2.0]
    records = [_record("smc", i, "ok", [a, 10 * b]) for i, (a, b) in enumerate(zip(j1, j1[::-1]))]
    e = summarize(records, ["smc"])["smc"]
    assert e["rms_median"] == pytest.approx([3.0, 30.0])
    assert e["rms_mean"] == pytest.approx([4.0, 40.0])
    assert e["rms_p95"] == pytest.approx([8.8, 88.0])
    assert e["rms_max"] == pytest.approx([10.0, 100.0])
    assert e["run_wall_s_median"] == pytest.approx(0.03)


@pytest.fixture(scope=module_unless_mutating)
def synthetic(tmp_path_factory):
    """A results.jsonl written by hand and its summary (``write_summary``, once): 3 joints;
    smc with 7 ok, 2 diverged and 1 error run; afsnc with 4 ok runs and a repeated record
    of one run (a resumed write); nnsmc with one diverged run. Returns (out folder, what
    write_summary returned: (summary, failed records))."""
    base = tmp_path_factory.mktemp("synthetic")
    rng = np.random.default_rng(7)
    (base / "sweep.yaml").write_text("controllers: [smc, afsnc, nnsmc]\nnum_seeds: 10\n")
    cfg = load_sweep(base / "sweep.yaml")
    scale = np.array([0.01, 0.1, 1.0])
    records = [_record("smc", s, "ok", scale * rng.uniform(1, 2, 3)) for s in range(7)]
    records += [_record("smc", 7, "diverged"), _record("smc", 8, "diverged")]
    records += [_record("smc", 9, "error")]
    records += [_record("afsnc", s, "ok", scale * rng.uniform(3, 4, 3)) for s in range(4)]
    records += [_record("afsnc", 2, "ok", [9.0, 9.0, 9.0])]  # the same id again: ignored
    records += [_record("nnsmc", 0, "diverged")]
    out = base / "out"
    out.mkdir()
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    summary, failed = write_summary(out, cfg)
    assert [r["id"] for r in failed] == ["smc/p0/s9"]
    return out, summary


def _first_per_id(records):
    first = {}
    for r in records:
        first.setdefault(r["id"], r)
    return list(first.values())


def _read_jsonl(path):
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


@pytest.mark.parametrize("kind", ["smc", "afsnc"])
@pytest.mark.parametrize("stat", STATS)
def test_summary_json_statistic_equals_numpy_on_results_jsonl(synthetic, kind, stat):
    out, _ = synthetic
    summary = json.loads((out / "summary.json").read_text())["controllers"][kind]
    ok = [r for r in _first_per_id(_read_jsonl(out / "results.jsonl")) if r["controller"] == kind]
    ok = [r["metrics"]["rms"] for r in ok if r["status"] == "ok"]
    assert len(summary[stat]) == 3
    np.testing.assert_allclose(summary[stat], _numpy_stats(ok)[stat], rtol=1e-12)


@pytest.mark.parametrize(
    "kind, counts",
    [
        ("smc", {"runs": 10, "ok": 7, "diverged": 2, "error": 1}),
        ("afsnc", {"runs": 4, "ok": 4, "diverged": 0, "error": 0}),
        ("nnsmc", {"runs": 1, "ok": 0, "diverged": 1, "error": 0}),
    ],
)
def test_summary_counts_each_status_once_per_run(synthetic, kind, counts):
    summary = synthetic[1][kind]
    assert {k: summary[k] for k in counts} == counts


def test_summary_meta_counts_records_and_unique_runs(synthetic):
    out, _ = synthetic
    meta = json.loads((out / "summary.json").read_text())["meta"]
    assert meta == {
        "runs_total": 3 * 10,
        "runs_recorded": 16,
        "runs_unique": 15,
        "runs_failed": 1,
        "complete": False,
    }


def test_summary_md_shows_the_same_numbers(synthetic):
    out, returned = synthetic
    summary = json.loads((out / "summary.json").read_text())["controllers"]["smc"]
    assert returned["smc"] == summary
    row = next(
        line for line in (out / "summary.md").read_text().splitlines() if line.startswith("| smc")
    )
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:5] == ["smc", "10", "7", "2", "1"]
    for cell, stat in zip(cells[5:], STATS):
        assert cell == " / ".join(f"{v:.4f}" for v in summary[stat])


def test_summary_md_layout(synthetic):
    # A title with the counts, a blank line, the sentence, a blank line, then the table
    # with one row per controller; "-" where a controller has no finished run.
    out, _ = synthetic
    lines = (out / "summary.md").read_text().split("\n")
    assert lines[0] == "# Sweep summary (15 of 30 runs, incomplete)"
    assert lines[1] == lines[3] == "" and lines[2].startswith("RMS of the tracking error")
    assert lines[4] == (
        "| controller | runs | ok | diverged | error | RMS median | RMS mean | RMS p95 | RMS max |"
    )
    assert lines[5] == "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    assert [line.split(" | ")[0] for line in lines[6:9]] == ["| smc", "| afsnc", "| nnsmc"]
    assert lines[8] == "| nnsmc | 1 | 0 | 1 | 0 | - | - | - | - |"
    # then the runs that failed, with their messages
    assert lines[9:12] == ["", "Runs that failed (1; the first 20):", ""]
    assert lines[12].startswith("- `smc/p0/s9`: ") and lines[13:] == [""]


def test_a_complete_sweep_has_no_incomplete_in_its_title(real_sweep):
    out, records, summary = real_sweep
    assert summary["meta"]["complete"] is True
    assert summary["meta"]["runs_unique"] == summary["meta"]["runs_total"] == len(records) == 8
    assert (out / "summary.md").read_text().split("\n")[0] == "# Sweep summary (8 of 8 runs)"


def test_a_controller_without_a_finished_run_has_no_statistics():
    summary = summarize([_record("smc", 0, "diverged")], ["smc", "afsnc"])
    assert summary["smc"] == {"runs": 1, "ok": 0, "diverged": 1, "error": 0}
    assert summary["afsnc"] == {"runs": 0, "ok": 0, "diverged": 0, "error": 0}


# --- a real sweep, with runs that diverge ----------------------------------------------------
REAL = """
scenario: paper
duration: 0.3
controllers: [smc, afsnc]
seeds: [0, 1]
initial_q_std: 0.01
grid:
  controllers.afsnc.r: [1.6666666666666667]
  controllers.afsnc.phi2: [3.0, 3000.0]
"""


@pytest.fixture(scope=module_unless_mutating)
def real_sweep(tmp_path_factory):
    """8 runs of 0.3 s; AFSNC with the paper's printed phi2 = 3000, r = 5/3 diverges."""
    base = tmp_path_factory.mktemp("sweep")
    (base / "sweep.yaml").write_text(REAL)
    cfg = load_sweep(base / "sweep.yaml")
    run_sweep(cfg, base / "out", workers=1, progress=False)
    records = _read_jsonl(base / "out" / "results.jsonl")
    summary = json.loads((base / "out" / "summary.json").read_text())
    return base / "out", records, summary


def test_real_sweep_diverged_count_is_the_diverged_runs(real_sweep):
    _, records, summary = real_sweep
    diverged = [r for r in records if r["status"] == "diverged"]
    assert {r["id"] for r in diverged} == {"afsnc/p1/s0", "afsnc/p1/s1"}
    assert summary["controllers"]["afsnc"]["diverged"] == 2
    assert summary["controllers"]["afsnc"]["ok"] == 2
    assert summary["controllers"]["smc"]["diverged"] == 0


@pytest.mark.parametrize("kind", ["smc", "afsnc"])
def test_real_sweep_statistics_equal_numpy_on_results_jsonl(real_sweep, kind):
    _, records, summary = real_sweep
    ok = [r["metrics"]["rms"] for r in records if r["controller"] == kind and r["status"] == "ok"]
    expected = _numpy_stats(ok)
    for stat in STATS:
        np.testing.assert_allclose(summary["controllers"][kind][stat], expected[stat], rtol=1e-12)


# --- the random sample -------------------------------------------------------------------
def _ks_uniform(u):
    """Kolmogorov-Smirnov distance of a sample from the uniform distribution on [0, 1]."""
    u = np.sort(np.asarray(u))
    n = len(u)
    return max(np.max(np.arange(1, n + 1) / n - u), np.max(u - np.arange(n) / n))


def _random_values(tmp_path, log, low, high, count=4000):
    (tmp_path / "s.yaml").write_text(
        f"controllers: [smc]\nrandom:\n  count: {count}\n  seed: 11\n  parameters:\n"
        f"    controller.k2: {{low: {low}, high: {high}, log: {str(log).lower()}}}\n"
    )
    cfg = load_sweep(tmp_path / "s.yaml")
    assert len(expand_runs(cfg)) == count
    return np.array([p["controller.k2"] for p in parameter_points(cfg)])


def test_log_sampling_has_a_uniform_logarithm(tmp_path):
    # ln x uniform on [ln 0.01, ln 100]: mean 0, std ln(1e4) / sqrt(12) = 2.66; with 4000
    # values the mean of ln x is within 4 standard errors (0.17) of 0, and the KS distance
    # of (ln x - ln 0.01) / ln(1e4) from U(0, 1) is below 1.63 / sqrt(4000) (the 1 % level).
    # (Uniform sampling of x instead would put the mean of ln x near ln(100) - 1 = 3.6.)
    x = _random_values(tmp_path, True, 0.01, 100.0)
    assert np.all((x >= 0.01) & (x <= 100.0))
    assert abs(np.mean(np.log(x))) < 4 * np.log(1e4) / np.sqrt(12 * 4000)
    assert _ks_uniform((np.log(x) - np.log(0.01)) / np.log(1e4)) < 1.63 / np.sqrt(4000)


def test_linear_sampling_is_uniform(tmp_path):
    x = _random_values(tmp_path, False, 0.5, 2.0)
    assert np.all((x >= 0.5) & (x <= 2.0))
    assert abs(np.mean(x) - 1.25) < 4 * 1.5 / np.sqrt(12 * 4000)
    assert _ks_uniform((x - 0.5) / 1.5) < 1.63 / np.sqrt(4000)


# --- the !Uniform disturbance as the loop sees it ---------------------------------------------
LOW, HIGH = np.array([0.2, -1.0]), np.array([0.7, 3.0])


@pytest.fixture(scope=module_unless_mutating)
def uniform_disturbance(tmp_path_factory):
    """The disturbance output of a 2 s closed loop with !Uniform {low: [0.2, -1],
    high: [0.7, 3]}, redrawn every 5 ms, logged at the control instants (401 samples)."""
    path = tmp_path_factory.mktemp("uniform") / "uniform.yaml"
    path.write_text(
        "duration: 2.0\ndisturbance: !Uniform {low: [0.2, -1.0], high: [0.7, 3.0], "
        "period: 0.005, seed: 3}\n"
    )
    scenario = load_scenario(str(path))
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario, "smc")
    logger = LogVectorOutput(loop.disturbance.GetOutputPort("disturbance"), builder, 0.005)
    loop.diagram = builder.Build()
    simulator = Simulator(loop.diagram)
    run_loop(loop, simulator, true_f=False)
    return logger.FindLog(simulator.get_context()).data().T


def test_uniform_disturbance_stays_in_low_high(uniform_disturbance):
    d = uniform_disturbance
    assert np.all(d >= LOW) and np.all(d < HIGH)


def test_uniform_disturbance_fills_its_range(uniform_disturbance):
    # Of 400 independent draws none within 3 % of an end has probability 0.97^400 = 5e-6.
    d = uniform_disturbance
    span = HIGH - LOW
    assert np.all(d.min(axis=0) < LOW + 0.03 * span)
    assert np.all(d.max(axis=0) > HIGH - 0.03 * span)


def test_uniform_disturbance_mean_is_the_middle_of_its_range(uniform_disturbance):
    d = uniform_disturbance
    tol = 4 * (HIGH - LOW) / np.sqrt(12 * len(d))  # 4 standard errors
    assert np.all(np.abs(d.mean(axis=0) - (LOW + HIGH) / 2) < tol)


def test_uniform_disturbance_is_uniform_and_redrawn_each_period(uniform_disturbance):
    d = uniform_disturbance
    u = (d - LOW) / (HIGH - LOW)
    assert len(np.unique(d[:, 0])) >= len(d) - 2
    for j in range(2):
        assert _ks_uniform(u[:, j]) < 1.63 / np.sqrt(len(d))
    assert abs(np.corrcoef(u[:, 0], u[:, 1])[0, 1]) < 4 / np.sqrt(len(d))  # independent joints
