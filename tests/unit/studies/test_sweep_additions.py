"""The sweep options the fair comparison (THEORY.md section 13) builds on: explicit
points, ``scale.`` keys that multiply a scenario's own (per-joint) values, ``true_f`` and
the ``extra_metrics`` hook."""

import copy

import numpy as np
import pytest
from helpers.repo_scripts import ROOT

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.studies.sweep.config import expand_runs, parameter_points
from afsnc_drake.studies.sweep.results import read_results
from afsnc_drake.studies.sweep.run import run_sweep
from afsnc_drake.studies.sweep.study import load_sweep


def _write(tmp_path, text, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def probe_metrics(result):
    """An ``extra_metrics`` hook for the test: the number of samples and the last xi."""
    return {"samples": len(result.t), "last_xi": float(result.xi[-1])}


def test_points_are_combined_with_the_grid(tmp_path):
    cfg = load_sweep(
        _write(
            tmp_path,
            "controllers: [smc]\nduration: 0.2\ngrid: {controller.k2: [1.0, 2.0]}\n"
            "points:\n  - {scale.controller.k1: 0.5}\n  - {controller.lam: 10.0}\n"
            "  - {scale.controller.k1: 2.0, controller.lam: 30.0}\n",
        )
    )
    points = parameter_points(cfg)
    assert len(points) == 3 * 2 and len(expand_runs(cfg)) == 6
    assert points[0] == {"scale.controller.k1": 0.5, "controller.k2": 1.0}
    assert points[5] == {"scale.controller.k1": 2.0, "controller.lam": 30.0, "controller.k2": 2.0}


@pytest.mark.parametrize(
    "text, field",
    [
        ("points:\n  - {scale.controller.nope: 1.0}\n", "points[0].scale.controller.nope"),
        ("points:\n  - {controller.k1: .inf}\n", "points[0].controller.k1"),
        (
            "grid: {controller.k1: [1.0]}\npoints:\n  - {controller.k1: 2.0}\n",
            "points[0].controller.k1",
        ),
        ("extra_metrics: no_colon\n", "extra_metrics"),
    ],
)
def test_bad_points_and_hooks_name_the_field(tmp_path, text, field):
    with pytest.raises(ConfigError) as info:
        load_sweep(_write(tmp_path, text))
    assert info.value.field == field


def test_a_scale_point_multiplies_per_joint_gains_on_the_three_link_arm(tmp_path):
    three = ROOT / "scenarios" / "three_link.yaml"
    text = (
        f"scenario: {three}\nduration: 0.4\ncontrollers: [nnsmc]\n"
        "points:\n  - {scale.controllers.nnsmc.k1: 0.5, scale.controllers.nnsmc.q_gain: 1.5}\n"
    )
    run_sweep(load_sweep(_write(tmp_path, text)), tmp_path / "out", workers=1, progress=False)
    ((record,), _) = read_results(tmp_path / "out" / "results.jsonl")
    sc = load_scenario(three)
    sc.duration = 0.4
    params = copy.deepcopy(sc.controllers.nnsmc)
    assert params.k1.tolist() == [45.0, 25.0, 10.0]
    params.k1 = np.array([22.5, 12.5, 5.0])  # by hand
    params.q_gain = np.array(30.0)
    sc.controllers.nnsmc = params
    direct = simulate(sc, "nnsmc")
    assert record["metrics"]["rms"] == direct.metrics["rms"]


def test_true_f_and_the_extra_metrics_hook(tmp_path):
    text = (
        "duration: 2.5\ncontrollers: [afsnc]\ntrue_f: true\n"
        "extra_metrics: test_sweep_additions:probe_metrics\n"
    )
    import sys

    sys.modules.setdefault("test_sweep_additions", sys.modules[__name__])
    run_sweep(load_sweep(_write(tmp_path, text)), tmp_path / "out", workers=1, progress=False)
    ((record,), _) = read_results(tmp_path / "out" / "results.jsonl")
    sc = load_scenario("paper")
    sc.duration = 2.5
    direct = simulate(sc, "afsnc")
    assert record["status"] == "ok"
    np.testing.assert_allclose(record["metrics"]["f_error_rms"], direct.metrics["f_error_rms"])
    assert record["metrics"]["samples"] == 501
    assert record["metrics"]["last_xi"] == 10.0
