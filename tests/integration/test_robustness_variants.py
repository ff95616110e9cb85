"""The variants of the robust fault study (docs/make_robustness.py) and the drift study's
scenario (docs/make_drift_study.py): their helpers; the studies themselves are docs."""

import numpy as np
from helpers.repo_scripts import load_script

from afsnc_drake.config.scenario import load_scenario

study = load_script("docs/make_robustness.py")
drift = load_script("docs/make_drift_study.py")


def test_smc_is_the_same_in_every_variant():
    assert all(study.variant_settings(v, "smc") == {} for v in study.ABLATION)


def test_the_robust_variant_is_the_preset():
    preset = load_scenario("robust").controllers.afsnc
    settings = study.variant_settings("robust", "afsnc")
    assert settings["anti_windup"] is True and settings["leakage"] == preset.leakage
    assert settings["sigma_w"] == preset.sigma_w
    np.testing.assert_array_equal(settings["w_max"], preset.w_max)


def test_each_ablation_variant_adds_one_modification_to_anti_windup():
    for variant, field in (
        ("anti-windup + sigma", "sigma_w"),
        ("anti-windup + e", "sigma_w"),
        ("anti-windup + projection", "w_max"),
        ("anti-windup + dead zone", "dead_zone"),
    ):
        settings = study.variant_settings(variant, "nnsmac")
        assert settings.pop("anti_windup") is True
        assert field in settings and len(settings) <= 2


def test_anti_windup_is_left_off_without_a_limit(tmp_path):
    base = tmp_path / "short.yaml"
    base.write_text("duration: 0.5\n")
    none = study.Fault("none", "nothing")
    assert not study.has_limit(study.fault_scenario(none, str(base)), "nnsmc")
    r = study.run_fault(none, "nnsmc", str(base), {"anti_windup": True})
    assert r["diverged"] is None and r["anti_windup"] is False
    limited = study.Fault("limit", "40/15", (("torque_limit", [40.0, 15.0]),))
    r = study.run_fault(limited, "nnsmc", str(base), {"anti_windup": True})
    assert r["anti_windup"] is True


def test_the_drift_scenario_holds_a_set_point_without_excitation():
    sc = drift.drift_scenario(60.0)
    assert sc.duration == 60.0 and np.all(sc.reference.amplitude == 0)
    np.testing.assert_array_equal(sc.reference.offset, drift.SET_POINT)
    np.testing.assert_array_equal(sc.initial_state.q, drift.SET_POINT)
    assert sc.faults.torque_limit is None and sc.faults.sensor_noise_std is not None
