"""The fair comparison of THEORY.md section 13 at smoke size: ``tune`` then ``evaluate``
end to end through the command line, their numbers against independent computations
(the objective and the IQM by hand, a direct simulation with the tuned gains), resuming a
tune, the held-out checks and the study's scenario files."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers.repo_scripts import ROOT

from afsnc_drake.cli.app import main
from afsnc_drake.config.params import default_params
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.model.resolve import validate_scenario
from afsnc_drake.studies.evaluate import paper_claims, run_evaluate
from afsnc_drake.studies.evaluate_suite import (
    _fingerprint,
    check_held_out,
    load_gains,
    load_suite,
)
from afsnc_drake.studies.sweep.results import read_results
from afsnc_drake.studies.tune import read_trials, run_tune
from afsnc_drake.studies.tune_config import load_tune

FAIR = ROOT / "scenarios" / "fair"

pytest.importorskip("optuna", reason="tune needs the optional extra: pip install '.[tune]'")

TRAIN = """
duration: 3.0
initial_state: {q: [0.12, 0.0], v: [0.0, 0.0]}
reference:
  {amplitude: [0.15, 0.08], frequency: [0.8, 0.6], phase: [1.0, 0.3], offset: [0.05, -0.05]}
"""

TUNE = """
budget: 3
batch: 3
startup_trials: 2
seed: 1
training:
  scenarios: [train.yaml]
  seeds: [0]
  initial_q_std: 0.01
"""

SUITE = f"""
scenarios: [{FAIR / "suite" / "min_jerk_2link.yaml"}, {FAIR / "suite" / "payload_2link.yaml"}]
first_seed: 1000
initial_q_std: 0.02
duration: 3.0
"""


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The smoke-size study, run once through the command line."""
    d = tmp_path_factory.mktemp("fair")
    (d / "train.yaml").write_text(TRAIN)
    (d / "tune.yaml").write_text(TUNE)
    (d / "suite.yaml").write_text(SUITE)
    rc = main(["tune", str(d / "tune.yaml"), "--out", str(d / "tune"), "--workers", "1"])
    assert rc == 0
    rc = main(
        [
            "evaluate",
            str(d / "suite.yaml"),
            "--gains",
            str(d / "tune" / "best.yaml"),
            "--seeds",
            "2",
            "--out",
            str(d / "eval"),
            "--workers",
            "1",
            "--no-progress",
        ]
    )
    assert rc == 0
    return d


def test_tune_writes_every_output_with_the_same_budget(study):
    out = study / "tune"
    for name in ("tune.json", "trials.jsonl", "best.yaml", "best.json", "tuning.png"):
        assert (out / name).stat().st_size > 0, name
    trials = read_trials(out)
    kinds = ("smc", "nnsmc", "nnsmac", "afsnc")
    assert [sum(t["controller"] == k for t in trials) for k in kinds] == [3, 3, 3, 3]
    for t in trials:  # multipliers within the declared range [1/4, 4], log scale
        assert all(0.25 - 1e-12 <= m <= 4.0 + 1e-12 for m in t["params"].values())
    firsts = [t for t in trials if t["number"] == 0]
    assert all(set(t["params"].values()) == {1.0} for t in firsts)  # the scenario gains first


def test_a_trials_objective_recomputed_by_hand(study):
    out = study / "tune"
    trial = next(t for t in read_trials(out) if t["controller"] == "nnsmc" and t["number"] == 1)
    records = [
        r
        for r in read_results(out / "rounds" / "r000" / "s0-train" / "results.jsonl")[0]
        if r["controller"] == "nnsmc" and r["point_index"] == 1
    ]
    (r,) = records  # one scenario, one seed
    m = r["metrics"]
    rms = math.sqrt(np.mean(np.square(m["rms"])))
    tau = math.sqrt(np.mean(np.square(m["tau_rms"])))
    j = rms / 0.01 + 0.1 * tau / 10.0 + 0.1 * np.mean(m["tv_per_s"]) / 1000.0
    assert trial["value"] == pytest.approx(min(j, 100.0), rel=1e-12)


def test_best_yaml_is_a_scenario_with_the_best_multipliers_applied(study):
    out = study / "tune"
    best = load_scenario(out / "best.yaml")
    validate_scenario(best)  # what compare and run do first
    for kind in ("smc", "nnsmc", "nnsmac", "afsnc"):
        mine = [t for t in read_trials(out) if t["controller"] == kind]
        chosen = min(mine, key=lambda t: (t["value"], t["number"]))
        for g, m in chosen["params"].items():
            expected = float(getattr(default_params(kind), g)) * m
            assert float(getattr(getattr(best.controllers, kind), g)) == pytest.approx(expected)
    multipliers, meta = load_gains(out / "best.yaml")
    assert meta["budget"] == 3
    for kind, fields in multipliers.items():
        for g, m in fields.items():
            assert m == pytest.approx(
                json.loads((out / "best.json").read_text())["controllers"][kind]["params"][g]
            )


def test_evaluate_writes_the_table_and_one_figure_per_metric(study):
    out = study / "eval"
    table = json.loads((out / "table.json").read_text())
    assert table["meta"]["seeds"] == [1000, 1001]
    assert table["meta"]["gain_sets"] == ["paper", "tuned"]
    md = (out / "table.md").read_text()
    assert "## The paper's claims" in md and "min_jerk_2link" in md
    for metric in ("rms", "t_c", "tv_per_s", "peak_tau", "f_error_rms", "f_settle"):
        assert (out / f"{metric}.png").stat().st_size > 0
        assert f"## {metric}" in md
    for label in ("min_jerk_2link", "payload_2link"):
        for gs in ("paper", "tuned"):
            claims = table["claims"][label][gs]
            assert {"ranking", "afsnc_best", "converges", "f_hat", "chattering"} <= set(claims)


def test_evaluate_iqm_by_hand_from_the_runs(study):
    out = study / "eval"
    table = json.loads((out / "table.json").read_text())
    records, _ = read_results(out / "runs" / "payload_2link" / "results.jsonl")
    for kind in ("smc", "afsnc"):
        for p, gs in enumerate(("paper", "tuned")):
            rms = sorted(
                math.sqrt(np.mean(np.square(r["metrics"]["rms"])))
                for r in records
                if r["controller"] == kind and r["point_index"] == p
            )
            entry = table["results"]["payload_2link"][gs][kind]["rms"]
            assert entry["iqm"] == pytest.approx(np.mean(rms))  # n = 2: nothing trimmed
            assert entry["worst"] == pytest.approx(rms[-1])
            assert entry["ci"][0] >= rms[0] - 1e-15 and entry["ci"][1] <= rms[-1] + 1e-15


def test_a_tuned_run_equals_a_direct_simulation_with_the_multiplied_gains(study):
    """The tuned gains reach the suite scenario as multiplier x its own gains."""
    out = study / "eval"
    records, _ = read_results(out / "runs" / "min_jerk_2link" / "results.jsonl")
    (rec,) = [
        r
        for r in records
        if r["controller"] == "afsnc" and r["point_index"] == 1 and r["seed"] == 1000
    ]
    multipliers, _ = load_gains(study / "tune" / "best.yaml")
    sc = load_scenario(FAIR / "suite" / "min_jerk_2link.yaml")
    sc.duration = 3.0
    q0 = np.asarray(sc.initial_state.q, float) + np.random.default_rng(1000).normal(0.0, 0.02, 2)
    sc.initial_state.q = q0  # the sweep's perturbation of q(0) for seed 1000
    params = sc.controllers.afsnc
    for g, m in multipliers.get("afsnc", {}).items():
        setattr(params, g, np.asarray(getattr(default_params("afsnc"), g), float) * m)
    direct = simulate(sc, "afsnc")
    assert rec["metrics"]["rms"] == pytest.approx(direct.metrics["rms"], rel=1e-12)


def test_an_interrupted_tune_resumes_to_the_same_trials(tmp_path):
    (tmp_path / "train.yaml").write_text(TRAIN)
    text = TUNE.replace("budget: 3", "budget: 4").replace("batch: 3", "batch: 2")
    text += "space: {smc: [k1, k2], afsnc: [k1, phi2]}\n"
    (tmp_path / "tune.yaml").write_text(text)
    cfg = load_tune(tmp_path / "tune.yaml")
    whole = run_tune(cfg, tmp_path / "whole", workers=1, progress=False)
    assert whole["complete"] and whole["trials"] == 8
    part = run_tune(cfg, tmp_path / "part", workers=1, progress=False, max_rounds=1)
    assert not part["complete"] and part["trials"] == 4
    with pytest.raises(ConfigError, match="--resume"):
        run_tune(cfg, tmp_path / "part", workers=1, progress=False)
    rest = run_tune(cfg, tmp_path / "part", resume=True, workers=1, progress=False)
    assert rest["complete"] and rest["rounds_now"] == 1

    def key(t):
        return (t["controller"], t["number"], t["params"], t["value"])

    assert [key(t) for t in read_trials(tmp_path / "part")] == [
        key(t) for t in read_trials(tmp_path / "whole")
    ]


def test_the_suite_must_be_held_out(study):
    meta = json.loads((study / "tune" / "best.json").read_text())
    suite = load_suite(study / "suite.yaml")
    with pytest.raises(ConfigError, match="training seeds"):
        check_held_out(suite, [0, 1000], meta)
    suite.scenarios = [str(study / "train.yaml")]
    with pytest.raises(ConfigError, match="training scenario"):
        check_held_out(suite, [1000], meta)
    copy = study / "copy_of_train.yaml"  # the same content under another name
    copy.write_text(TRAIN.replace("duration: 3.0", "duration: 9.0"))
    suite.scenarios = [str(copy)]
    with pytest.raises(ConfigError, match="training scenario"):
        check_held_out(suite, [1000], meta)


def test_gains_files_that_change_more_than_gains_are_refused(tmp_path):
    path = tmp_path / "best.yaml"
    path.write_text("controllers:\n  afsnc: {k1: 30.0, switching: saturation}\n")
    with pytest.raises(ConfigError, match="switching"):
        load_gains(path)
    path.write_text("controllers:\n  afsnc: {k1: [30.0, 15.0]}\n")
    with pytest.raises(ConfigError, match="one multiplier"):
        load_gains(path)
    path.write_text("controllers:\n  afsnc: {k1: 30.0, phi2: 1.5}\n")
    assert load_gains(path)[0] == {"afsnc": {"k1": 2.0, "phi2": 0.5}}


def test_bad_tune_and_suite_files_exit_2_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "tune.yaml"
    bad.write_text("training: {scenarios: [paper]}\nspace: {afsnc: [k1, num_centers]}\n")
    assert main(["tune", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "space.afsnc" in capsys.readouterr().err
    bad.write_text("training: {duration: 1.0}\n")
    assert main(["tune", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "training.duration" in capsys.readouterr().err
    suite = tmp_path / "suite.yaml"
    suite.write_text("scenarios: [no_such_file.yaml]\n")
    assert main(["evaluate", str(suite), "--out", str(tmp_path / "e")]) == 2
    assert "scenarios[0]" in capsys.readouterr().err
    suite.write_text("scenarios: [paper]\n")
    assert main(["evaluate", str(suite), "--seeds", "1", "--out", str(tmp_path / "e")]) == 2
    assert "--seeds" in capsys.readouterr().err


def _table(rms_by_kind, tv_by_kind):
    """A minimal table of one scenario for paper_claims."""
    from afsnc_drake.core.stats import iqm, probability_of_improvement
    from afsnc_drake.studies.evaluate import _with_failures

    kinds = ["smc", "nnsmc", "nnsmac", "afsnc"]
    res = {
        k: {
            "rms": {
                "values": rms_by_kind[k],
                "iqm_failures_last": float(iqm(_with_failures(rms_by_kind[k]))),
            },
            "tv_per_s": {"values": tv_by_kind[k]},
            "t_c": {"values": [None if v is None else 1.0 for v in rms_by_kind[k]]},
        }
        for k in kinds
    }
    pairs = {}
    for metric, values in (("rms", rms_by_kind), ("tv_per_s", tv_by_kind)):
        pairs[metric] = {
            f"{a}<{b}": list(
                probability_of_improvement(_with_failures(values[a]), _with_failures(values[b]))
            )
            for i, a in enumerate(kinds)
            for b in kinds[i + 1 :]
        }
    return {
        "meta": {"controllers": kinds},
        "results": {"s": {"paper": res}},
        "pairs": {"s": {"paper": pairs}},
    }


def test_claim_verdicts_on_synthetic_samples():
    n = 10
    ladder = {"smc": [4.0] * n, "nnsmc": [3.0] * n, "nnsmac": [2.0] * n, "afsnc": [1.0] * n}
    flat = {k: [5.0] * n for k in ladder}
    c = paper_claims(_table(ladder, flat))["s"]["paper"]
    assert c["ranking"]["verdict"] == "holds" and c["afsnc_best"]["verdict"] == "holds"
    assert c["ranking"]["observed"] == ["smc", "nnsmc", "nnsmac", "afsnc"]
    assert c["chattering"]["verdict"] == "unresolved"  # all ties: P = 1/2
    assert c["converges"]["afsnc"][0] == 1.0
    swapped = dict(ladder, nnsmc=[5.0] * n)  # NNSMC worse than SMC on every seed
    c = paper_claims(_table(swapped, flat))["s"]["paper"]
    assert c["ranking"]["verdict"] == "contradicted"
    assert c["ranking"]["observed"] == ["nnsmc", "smc", "nnsmac", "afsnc"]
    failing = dict(ladder, afsnc=[None] * n)  # AFSNC diverges: ranked last
    c = paper_claims(_table(failing, flat))["s"]["paper"]
    assert c["afsnc_best"]["verdict"] == "contradicted" and c["converges"]["afsnc"][0] == 0.0


def test_the_studys_scenario_files():
    tune = load_tune(FAIR / "tune.yaml")
    suite = load_suite(FAIR / "suite.yaml")  # every file loads and validates
    assert tune.budget >= 32 and set(tune.space) == {"smc", "nnsmc", "nnsmac", "afsnc"}
    train = {_fingerprint(s) for s in tune.training.scenarios}
    assert not train & {_fingerprint(s) for s in suite.scenarios}
    assert not set(tune.training.seeds) & set(range(suite.first_seed, suite.first_seed + 100))
    kinds = {}
    for name in suite.scenarios:
        sc = load_scenario(name)
        arm = Path(sc.plant.model).stem
        feats = kinds.setdefault(arm, set())
        feats.add(type(sc.reference).__name__)
        feats.add(type(sc.disturbance).__name__)
        if sc.plant.payload_change is not None:
            feats.add("payload")
        if np.any(np.asarray(sc.plant.coulomb_friction) > 0):
            feats.add("friction")
        if sc.faults.sensor_noise_std is not None:
            feats.add("noise")
        if sc.faults.actuation_delay == 1:
            feats.add("delay")
        if np.any(
            np.asarray(sc.reference.frequency if hasattr(sc.reference, "frequency") else 0) > 1.0
        ):
            feats.add("fast")
    for arm in ("two_link_arm", "three_link_arm"):
        assert {"MinimumJerk", "Step", "payload", "friction", "noise", "delay", "fast"} <= kinds[
            arm
        ]
    # The 3-link files carry the hand-set gains of scenarios/three_link.yaml (docs/ARMS.md).
    ref = load_scenario(ROOT / "scenarios" / "three_link.yaml").controllers
    for name in suite.scenarios + tune.training.scenarios:
        sc = load_scenario(name)
        if Path(sc.plant.model).stem == "three_link_arm":
            for kind in ("smc", "nnsmc", "nnsmac", "afsnc"):
                assert np.array_equal(getattr(sc.controllers, kind).k1, getattr(ref, kind).k1)
                assert np.array_equal(getattr(sc.controllers, kind).k2, getattr(ref, kind).k2)


def test_evaluate_without_gains_runs_the_paper_gains_only(tmp_path):
    suite = load_suite(_write(tmp_path, SUITE.replace("duration: 3.0", "duration: 0.5")))
    suite.scenarios = suite.scenarios[:1]
    suite.controllers = ["smc", "afsnc"]
    table = run_evaluate(
        suite, tmp_path / "e", num_seeds=2, workers=1, progress=False, figures=False
    )
    assert table["meta"]["gain_sets"] == ["paper"]
    assert set(table["results"]["min_jerk_2link"]["paper"]) == {"smc", "afsnc"}


def _write(tmp_path, text, name="suite.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_report_renders_from_the_smoke_study(study):
    from helpers.repo_scripts import load_script

    report = load_script("docs/make_fair_comparison.py")
    cfg = load_tune(study / "tune.yaml")
    best = json.loads((study / "tune" / "best.json").read_text())
    table = json.loads((study / "eval" / "table.json").read_text())
    timing = {"tune_s": 1.0, "eval_s": 2.0, "total_s": 3.0, "workers": 1}
    timing.update(load_start=0.5, load_end=0.5)
    text = report.render(cfg, best, study / "tune" / "best.yaml", table, timing)
    for heading in (
        "## In short",
        "## The tuned gains",
        "## The suite, with intervals",
        "### 1. The RMS ranking SMC > NNSMC > NNSMAC > AFSNC",
        "### 4. AFSNC chatters least",
    ):
        assert heading in text
    short = text.split("## In short")[1].split("## The protocol")[0]
    assert short.count("\n| ") == 2 + 4  # header, rule, one row per claim
    assert "payload_2link" in text and "min_jerk_2link" in text


def test_the_report_counts_the_finished_evaluation_runs(study):
    # What make_fair_comparison.py reads to tell a resumed study from a fresh one: the
    # distinct run ids of every results.jsonl under eval/runs, counted here from the lines.
    from helpers.repo_scripts import load_script

    report = load_script("docs/make_fair_comparison.py")
    files = list((study / "eval" / "runs").glob("*/results.jsonl"))
    assert files
    expected = sum(
        len({json.loads(line)["id"] for line in f.read_text().splitlines() if line.strip()})
        for f in files
    )
    assert expected > 0
    assert report._finished_runs(study / "eval" / "runs") == expected
