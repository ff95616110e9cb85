"""The benchmark scripts still run and describe what they measured (no timing is
asserted: speed is reported by the scripts themselves, see docs/PERFORMANCE.md)."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from afsnc_drake.core import kernel

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _load(name):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmark_runs_every_paper_case(tmp_path, capsys):
    out = tmp_path / "r.json"
    _load("benchmark").main(
        ["--repeats", "1", "--duration", "0.3", "--only", "paper", "--out", str(out)]
    )
    res = json.loads(out.read_text())
    cases = res["cases"]
    expected = {
        f"paper/{k}"
        for k in (
            "smc",
            "nnsmc",
            "nnsmac",
            "afsnc",
            "cpp",
            "afsnc-step-monitor",
            "afsnc-no-monitor",
            "afsnc-numpy-step",
            "replay-no-monitor",
        )
    }
    assert set(cases) == expected
    assert cases["paper/cpp"]["ratio_to_cpp"]["median"] == 1.0
    assert cases["paper/afsnc-numpy-step"]["control_step"] == "numpy"
    assert cases["paper/cpp"]["control_step"] is None
    if kernel.resolve_step("auto") == "compiled":  # not with AFSNC_DRAKE_STEP=numpy
        assert cases["paper/afsnc"]["control_step"] == "compiled"
    # The two steps track alike (rounding only).
    np.testing.assert_allclose(
        cases["paper/afsnc"]["rms"], cases["paper/afsnc-numpy-step"]["rms"], rtol=1e-6
    )
    assert "| paper/afsnc-numpy-step |" in capsys.readouterr().out


def test_update_cost_times_both_steps(tmp_path):
    if not kernel.available():
        pytest.skip(f"no compiled step: {kernel.unavailable_reason()}")
    out = tmp_path / "u.json"
    _load("update_cost").main(["--repeats", "1", "--out", str(out)])
    res = json.loads(out.read_text())
    assert set(res) == {"compiled", "numpy", "timer only"}
    assert all(r["median_us"] > 0 for r in res.values())


def test_numba_dispatch_times_the_kernel(capsys, monkeypatch):
    if not kernel.available():
        pytest.skip(f"no compiled step: {kernel.unavailable_reason()}")
    module = _load("numba_dispatch")
    monkeypatch.setattr(module, "CALLS", 100)
    module.kernel_cost()
    assert "step(), a whole AFSNC sample" in capsys.readouterr().out


def test_benchmark_times_simulate_against_building_the_cpp_diagram(tmp_path):
    out = tmp_path / "s.json"
    _load("benchmark").main(
        ["--repeats", "1", "--duration", "0.3", "--only", "simulate", "--out", str(out)]
    )
    cases = json.loads(out.read_text())["cases"]
    assert set(cases) == {"simulate/afsnc", "simulate/cpp"}
    assert cases["simulate/cpp"]["ratio_to_cpp"]["median"] == 1.0
    assert cases["simulate/afsnc"]["wall_s"]["median"] > 0


def test_figures_startup_measures_compare_help_and_import(tmp_path, capsys):
    short = tmp_path / "short.yaml"
    short.write_text("duration: 0.2\n")
    out = tmp_path / "f.json"
    doc = _load("figures_startup").main(
        [
            "--runs",
            "1",
            "--scenario",
            str(short),
            "--root",
            f"here={BENCH.parent}",
            "--out",
            str(out),
        ]
    )
    assert json.loads(out.read_text()) == json.loads(json.dumps(doc))
    res = doc["roots"]["here"]
    for key in ("figures", "no_figures", "ratio", "help", "import", "python", "make_figures"):
        for k in (key, key + "_cpu"):
            assert len(res[k]["runs"]) == 1 and res[k]["median"] > 0, k
    assert res["ratio"]["runs"][0] == res["figures"]["runs"][0] / res["no_figures"]["runs"][0]
    assert "| ratio, per pair |" in capsys.readouterr().out
