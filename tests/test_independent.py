"""Scenarios that change the reference, the gains, the period, the adaptation and the
masses: ``simulate`` against the independent numpy implementation of the spec
(tests/independent_spec.py), within 5 % RMS per joint."""

import numpy as np
import pytest
from independent_spec import Spec, spec_rms

from afsnc_drake import load_scenario, simulate

DURATION = 3.0

# (id, controller, scenario YAML, the same change for the independent implementation)
CASES = [
    (
        "reference",
        "afsnc",
        "reference: {amplitude: [0.3, 0.2], frequency: [1.5, 1.0], offset: [0.2, -0.1]}",
        dict(ref_amp=(0.3, 0.2), ref_freq=(1.5, 1.0), ref_offset=(0.2, -0.1)),
    ),
    (
        "gains",
        "nnsmac",
        "controllers: {nnsmac: {k1: 25.0, k2: 2.0, lam: 12.0, q_gain: 30.0}}",
        dict(k1=25.0, k2=2.0, lam=12.0, q_gain=30.0),
    ),
    (
        "fast_surface_gains",
        "afsnc",
        "controllers: {afsnc: {phi1: 10.0, phi2: 5.0, r: 0.7}}",
        dict(phi1=10.0, phi2=5.0, r=0.7),
    ),
    # SMC's quasi-sliding band scales with T: RMS (0.0168, 0.0135) at 5 ms, about half at 2 ms.
    ("period", "smc", "control_period: 0.002", dict(period=0.002)),
    ("period_afsnc", "afsnc", "control_period: 0.01", dict(period=0.01)),
    (
        "adaptation",
        "afsnc",
        "controllers: {afsnc: {gamma_xi: 200.0, sigma_xi: 0.5, xi_max: 100.0}}",
        dict(gamma_xi=200.0, sigma_xi=0.5),
    ),
    ("masses", "nnsmc", "plant: {masses: [1.0, 1.5]}", dict(masses=(1.0, 1.5))),
    ("masses_smc", "smc", "plant: {masses: [1.3, 0.8]}", dict(masses=(1.3, 0.8))),
]


@pytest.mark.parametrize("name, kind, yaml_text, change", CASES, ids=[c[0] for c in CASES])
def test_rms_matches_independent_implementation(tmp_path, name, kind, yaml_text, change):
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"duration: {DURATION}\n{yaml_text}\n")
    ours = simulate(load_scenario(path), kind).metrics["rms"]
    expected = spec_rms(Spec(kind, duration=DURATION, **change))
    np.testing.assert_allclose(ours, expected, rtol=0.05)
