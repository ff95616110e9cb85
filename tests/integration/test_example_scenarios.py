"""The example scenarios in scenarios/ load, and set what their comments say."""

from pathlib import Path

import numpy as np
import pytest

from afsnc_drake.config.scenario import Uniform, load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _load(name):
    return load_scenario(SCENARIOS / f"{name}.yaml")


def test_literal_initial_state_reads_x0_as_q1_q1dot_q2_q2dot():
    # x(0) = [0.9, 0.4, 0.5, 3.0, ...] in the order q1, q1dot, q2, q2dot.
    init = _load("literal_initial_state").initial_state
    np.testing.assert_array_equal(init.q, [0.9, 0.5])
    np.testing.assert_array_equal(init.v, [0.4, 3.0])


def test_uniform_disturbance_is_uniform_in_0_1():
    d = _load("uniform_disturbance").disturbance
    assert isinstance(d, Uniform)
    np.testing.assert_array_equal(d.low, [0.0, 0.0])
    np.testing.assert_array_equal(d.high, [1.0, 1.0])


@pytest.mark.parametrize("kind", ["smc", "nnsmc", "nnsmac", "afsnc"])
def test_boundary_layer_switches_with_saturation(kind):
    params = getattr(_load("boundary_layer").controllers, kind)
    assert params.switching == "saturation" and params.boundary == 0.05


@pytest.mark.parametrize(
    "kind, adapts", [("nnsmac", True), ("afsnc", True), ("smc", False), ("nnsmc", False)]
)
def test_adaptive_xi_adapts_only_the_xi_controllers(kind, adapts):
    params = getattr(_load("adaptive_xi").controllers, kind)
    assert (params.gamma_xi > 0) == adapts


def test_heavy_payload_overrides_the_masses():
    np.testing.assert_array_equal(_load("heavy_payload").plant.masses, [1.0, 1.5])


def test_paper_printed_5ms_has_the_printed_gains_at_5ms():
    sc = _load("paper_printed_5ms")
    assert sc.control_period == 0.005
    assert float(sc.controllers.afsnc.r) == pytest.approx(5 / 3)
    assert float(sc.controllers.afsnc.phi2) == 3000.0


def test_fast_reference_changes_reference_gains_and_period():
    sc = _load("fast_reference")
    assert sc.control_period == 0.002
    np.testing.assert_array_equal(sc.reference.amplitude, [0.3, 0.2])
    assert float(sc.controllers.afsnc.k1) == 25.0
    # Untouched fields keep the kind's defaults (K2 = 35 for SMC).
    assert float(sc.controllers.smc.k2) == 35.0
