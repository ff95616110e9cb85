"""``simulate`` against the independent numpy implementation of the spec
(tests/helpers/independent_spec.py), at the agreement the two really have, on cases that each
change one number of the scenario or the gains.

Measured agreement of the per-joint RMS over 1 s runs: 1e-7 to 2.2e-6 relative (SMC's
sampled relay is the most sensitive: Drake's error-controlled RK3 against a fixed-step
RK4). The tolerance is RTOL = 2e-5. Each case moves the spec's RMS away from its baseline
(the defaults, or the case's own base) by more than 10 RTOL
(test_each_case_changes_the_spec_rms_beyond_the_tolerance), so that a library that ignored
or misread that one number would fail test_rms_matches_independent_implementation.
"""

import functools

import numpy as np
import pytest
from helpers.independent_spec import Spec, spec_rms

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.loop.simulation import simulate

DURATION = 1.0
RTOL = 2e-5


def _case(name, kind, yaml_text, change, base=None):
    return pytest.param(kind, yaml_text, change, base or {}, id=name)


CASES = [
    # THEORY.md section 2: the reference
    _case("ref_amplitude", "afsnc", "reference: {amplitude: [0.3, 0.2]}", dict(ref_amp=(0.3, 0.2))),
    _case(
        "ref_frequency", "afsnc", "reference: {frequency: [1.5, 1.0]}", dict(ref_freq=(1.5, 1.0))
    ),
    _case("ref_phase", "nnsmac", "reference: {phase: [0.5, 1.0]}", dict(ref_phase=(0.5, 1.0))),
    _case("ref_offset", "afsnc", "reference: {offset: [0.2, -0.1]}", dict(ref_offset=(0.2, -0.1))),
    # section 5: the initial state
    _case("q0", "nnsmc", "initial_state: {q: [0.0, 0.1]}", dict(q0=(0.0, 0.1))),
    _case("v0", "smc", "initial_state: {v: [0.2, -0.1]}", dict(v0=(0.2, -0.1))),
    # section 3: the disturbance
    _case(
        "dist_offset",
        "smc",
        "disturbance: !Sinusoidal {offset: [0.2, 0.8], phase: [0.0, 1.5707963267948966]}",
        dict(dist_offset=(0.2, 0.8)),
    ),
    _case(
        "dist_amplitude",
        "afsnc",
        "disturbance: !Sinusoidal {amplitude: [0.9, 0.1], phase: [0.0, 1.5707963267948966]}",
        dict(dist_amp=(0.9, 0.1)),
    ),
    _case(
        "dist_frequency",
        "afsnc",
        "disturbance: !Sinusoidal {frequency: [5.0, 3.0], phase: [0.0, 1.5707963267948966]}",
        dict(dist_freq=(5.0, 3.0)),
    ),
    _case(
        "dist_phase",
        "afsnc",
        "disturbance: !Sinusoidal {phase: [1.0, 0.0]}",
        dict(dist_phase=(1.0, 0.0)),
    ),
    # section 1: the plant
    _case("masses", "nnsmc", "plant: {masses: [1.0, 1.5]}", dict(masses=(1.0, 1.5))),
    _case("masses_smc", "smc", "plant: {masses: [1.3, 0.8]}", dict(masses=(1.3, 0.8))),
    _case("gravity", "afsnc", "plant: {gravity: 9.0}", dict(gravity=9.0)),
    _case(
        "viscous_friction", "afsnc", "plant: {viscous_friction: [2.0, 1.0]}", dict(fv=(2.0, 1.0))
    ),
    _case(
        "coulomb_friction", "nnsmac", "plant: {coulomb_friction: [0.5, 0.3]}", dict(fc=(0.5, 0.3))
    ),
    # the control period
    _case("period", "smc", "control_period: 0.002", dict(period=0.002)),
    _case("period_afsnc", "afsnc", "control_period: 0.01", dict(period=0.01)),
    # section 4: each gain
    _case("k1", "nnsmac", "controllers: {nnsmac: {k1: 25.0}}", dict(k1=25.0)),
    _case(
        "k1_per_joint",
        "afsnc",
        "controllers: {afsnc: {k1: [10.0, 20.0]}}",
        dict(k1=np.array([10.0, 20.0])),
    ),
    _case("k2_smc", "smc", "controllers: {smc: {k2: 40.0}}", dict(k2=40.0)),
    _case("k2", "afsnc", "controllers: {afsnc: {k2: 3.0}}", dict(k2=3.0)),
    _case("lam", "nnsmac", "controllers: {nnsmac: {lam: 12.0}}", dict(lam=12.0)),
    _case("lam_smc", "smc", "controllers: {smc: {lam: 30.0}}", dict(lam=30.0)),
    _case("phi1", "afsnc", "controllers: {afsnc: {phi1: 10.0}}", dict(phi1=10.0)),
    _case("phi2", "afsnc", "controllers: {afsnc: {phi2: 5.0}}", dict(phi2=5.0)),
    _case("r", "afsnc", "controllers: {afsnc: {r: 0.7}}", dict(r=0.7)),
    _case("q_gain", "nnsmc", "controllers: {nnsmc: {q_gain: 30.0}}", dict(q_gain=30.0)),
    _case("num_centers", "nnsmc", "controllers: {nnsmc: {num_centers: 7}}", dict(b=7)),
    _case("width", "afsnc", "controllers: {afsnc: {width: 0.8}}", dict(width=0.8)),
    _case("c_span", "nnsmc", "controllers: {nnsmc: {c_span: 0.5}}", dict(c_span=0.5)),
    _case("xi0", "nnsmac", "controllers: {nnsmac: {xi0: 4.0}}", dict(xi0=4.0)),
    _case("gamma_xi", "afsnc", "controllers: {afsnc: {gamma_xi: 200.0}}", dict(gamma_xi=200.0)),
    _case(
        "sigma_xi",
        "afsnc",
        "controllers: {afsnc: {gamma_xi: 200.0, sigma_xi: 5.0}}",
        dict(gamma_xi=200.0, sigma_xi=5.0),
        base=dict(gamma_xi=200.0),
    ),
    _case(
        "xi_max",
        "nnsmac",
        "controllers: {nnsmac: {gamma_xi: 200.0, xi_max: 10.5}}",
        dict(gamma_xi=200.0, xi_max=10.5),
        base=dict(gamma_xi=200.0),
    ),
    # the boundary layer (SMC's K2 = 35 with a wide layer; NNSMC with K2 = 5)
    _case(
        "switching",
        "smc",
        "controllers: {smc: {switching: saturation, boundary: 0.5}}",
        dict(switching="saturation", boundary=0.5),
        base=dict(boundary=0.5),
    ),
    _case(
        "boundary",
        "nnsmc",
        "controllers: {nnsmc: {k2: 5.0, switching: saturation, boundary: 0.2}}",
        dict(k2=5.0, switching="saturation", boundary=0.2),
        base=dict(k2=5.0, switching="saturation"),
    ),
]


@functools.lru_cache(maxsize=None)
def _spec_rms(kind, items):
    """The spec's RMS for a change given as sorted (name, hashable value) pairs, computed
    once per session (the baselines are shared by many cases)."""
    change = {k: np.array(v) if isinstance(v, tuple) else v for k, v in items}
    return spec_rms(Spec(kind, duration=DURATION, **change))


def _spec(kind, change):
    items = (
        (k, tuple(np.asarray(v, dtype=float)) if isinstance(v, (tuple, np.ndarray)) else v)
        for k, v in change.items()
    )
    return _spec_rms(kind, tuple(sorted(items)))


@pytest.mark.parametrize("kind, yaml_text, change, base", CASES)
def test_rms_matches_independent_implementation(tmp_path, kind, yaml_text, change, base):
    path = tmp_path / "case.yaml"
    path.write_text(f"duration: {DURATION}\n{yaml_text}\n")
    ours = simulate(load_scenario(path), kind).metrics["rms"]
    np.testing.assert_allclose(ours, _spec(kind, change), rtol=RTOL)


@pytest.mark.parametrize("kind, yaml_text, change, base", CASES)
def test_each_case_changes_the_spec_rms_beyond_the_tolerance(kind, yaml_text, change, base):
    moved = np.abs(_spec(kind, change) / _spec(kind, base) - 1.0)
    assert np.max(moved) > 10 * RTOL
