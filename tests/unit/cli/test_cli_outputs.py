"""What the command line writes, checked by its effect: ``metrics.json`` against the
metrics recomputed from the saved ``log.npz`` with the formulas of THEORY.md section 5
(tests/helpers/metric_formulas.py), and ``compare --no-figures`` drawing nothing."""

import json

import numpy as np
import pytest
from helpers import metric_formulas as mf
from helpers.scopes import module_unless_mutating

from afsnc_drake.cli.app import main

T = 0.005


@pytest.fixture(scope=module_unless_mutating)
def run_dir(tmp_path_factory):
    """``afsnc-drake run`` of AFSNC and SMC on the paper scenario shortened to 2.5 s."""
    base = tmp_path_factory.mktemp("run")
    (base / "short.yaml").write_text("duration: 2.5\n")
    for kind in ("afsnc", "smc"):
        out = base / kind
        assert main(["run", str(base / "short.yaml"), "--controller", kind, "--out", str(out)]) == 0
    return base


def _read(run_dir, kind):
    with np.load(run_dir / kind / "log.npz") as data:
        log = {k: data[k] for k in data.files}
    return log, json.loads((run_dir / kind / "metrics.json").read_text())


@pytest.mark.parametrize("kind", ["afsnc", "smc"])
def test_metrics_json_rms_is_of_qd_minus_q_in_the_log(run_dir, kind):
    log, m = _read(run_dir, kind)
    e = log["qd"] - log["q"]
    np.testing.assert_allclose(m["rms"], mf.rms(e), rtol=1e-12)
    np.testing.assert_allclose(m["rms_late"], mf.rms(e[mf.late_rows(log["t"])]), rtol=1e-12)


@pytest.mark.parametrize("kind", ["afsnc", "smc"])
def test_metrics_json_peak_tau_is_the_largest_logged_torque_magnitude(run_dir, kind):
    log, m = _read(run_dir, kind)
    assert m["peak_tau"] == np.abs(log["tau"]).max(axis=0).tolist()


@pytest.mark.parametrize("kind", ["afsnc", "smc"])
def test_metrics_json_t_c_is_of_the_logged_error(run_dir, kind):
    log, m = _read(run_dir, kind)
    assert m["t_c"] == mf.convergence_time(log["t"], log["qd"] - log["q"])


@pytest.mark.parametrize("kind", ["afsnc", "smc"])
def test_metrics_json_chattering_is_of_the_logged_torque(run_dir, kind):
    log, m = _read(run_dir, kind)
    np.testing.assert_allclose(m["tv_per_s"], mf.tv_per_s(log["t"], log["tau"]), rtol=1e-12)
    np.testing.assert_allclose(
        m["hf_fraction"], mf.hf_fraction(log["t"], log["tau"], T), rtol=1e-9, atol=1e-12
    )


def test_metrics_json_f_error_rms_is_of_the_logged_f_and_f_hat(run_dir):
    log, m = _read(run_dir, "afsnc")
    late = mf.late_rows(log["t"])
    expected = mf.rms((log["f"] - log["f_hat"])[late])
    np.testing.assert_allclose(m["f_error_rms"], expected, rtol=1e-12)


def test_smc_has_no_f_error_although_it_logs_f(run_dir):
    log, m = _read(run_dir, "smc")
    assert m["f_error_rms"] == [None, None]
    assert np.all(np.isfinite(log["f"])) and np.any(log["f"] != 0)


def test_metrics_json_names_the_run(run_dir):
    _, m = _read(run_dir, "afsnc")
    assert m["controller"] == "afsnc" and m["scenario"] == "short"
    assert m["control_step"] in ("compiled", "numpy")
    assert m["realtime_factor"] == pytest.approx(2.5 / m["wall_time_s"], rel=1e-9)


@pytest.fixture(scope=module_unless_mutating)
def no_figures(tmp_path_factory):
    base = tmp_path_factory.mktemp("nofig")
    (base / "short.yaml").write_text("duration: 0.2\n")
    out = base / "out"
    assert main(["compare", str(base / "short.yaml"), "--out", str(out), "--no-figures"]) == 0
    return out


def test_compare_no_figures_writes_no_png(no_figures):
    assert sorted(p.name for p in no_figures.rglob("*.png")) == []


def test_compare_no_figures_still_writes_the_table_and_every_log(no_figures):
    assert (no_figures / "table.md").stat().st_size > 0
    for kind in ("smc", "nnsmc", "nnsmac", "afsnc"):
        assert (no_figures / kind / "log.npz").is_file()
        assert (no_figures / kind / "metrics.json").is_file()
