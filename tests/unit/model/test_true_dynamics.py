"""f(x) of eq. (15) from the plant model, checked against the paper's appendix formulas."""

import numpy as np
import pytest
from helpers.scenarios import short_scenario

from afsnc_drake.config.params import default_params, resolve_params
from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.model.plant import apply_masses, make_plant
from afsnc_drake.model.true_dynamics import (
    TrueDynamics,
    coriolis_times,
    surface_coefficients,
    true_f,
    true_f_samples,
)

G = 9.8


def appendix_D_C_g(q, v, m1=1.0, m2=1.0, l1=1.0, l2=1.0):
    """The appendix's D(q), C(q, v), g(q), typed from the paper."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    D = np.array(
        [
            [
                (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2,
                m2 * l2**2 + m2 * l1 * l2 * c2,
            ],
            [m2 * l2**2 + m2 * l1 * l2 * c2, m2 * l2**2],
        ]
    )
    h = m2 * l1 * l2 * s2
    C = np.array([[-v[1] * h, -(v[0] + v[1]) * h], [v[0] * h, 0.0]])
    g = np.array(
        [
            (m1 + m2) * G * l1 * np.cos(q[0]) + m2 * G * l2 * np.cos(q[0] + q[1]),
            m2 * G * l2 * np.cos(q[0] + q[1]),
        ]
    )
    return D, C, g


def _plant(masses=None):
    plant = make_plant(PlantConfig(masses=masses))
    context = plant.CreateDefaultContext()
    apply_masses(plant, context, masses)
    return plant, context


@pytest.mark.parametrize("seed", range(5))
def test_coriolis_times_matches_appendix_matrix(seed):
    rng = np.random.default_rng(seed)
    q, v, w = rng.uniform(-3, 3, 2), rng.uniform(-4, 4, 2), rng.uniform(-4, 4, 2)
    plant, context = _plant()
    plant.SetPositions(context, q)
    _, C, _ = appendix_D_C_g(q, v)
    np.testing.assert_allclose(coriolis_times(plant, context, v, w), C @ w, rtol=0, atol=1e-12)


def _f_by_hand(q, v, qd, vd, ad, a, b, r, masses=(1.0, 1.0), fv=0.0, fc=0.0):
    D, C, g = appendix_D_C_g(q, v, *masses)
    e, edot = qd - q, vd - v
    power = np.abs(e) ** r * np.sign(e)
    power_rate = r * np.abs(e) ** (r - 1) * edot
    return (
        D @ (ad + a * edot + b * power_rate)
        + C @ (vd + a * e + b * power)
        + fv * v
        + fc * np.sign(v)
        + g
    )


@pytest.mark.parametrize("kind", ["smc", "nnsmac", "afsnc"])
@pytest.mark.parametrize("seed", range(3))
def test_true_f_matches_eq15_with_appendix_model(kind, seed):
    rng = np.random.default_rng(10 + seed)
    q, v, qd, vd, ad = (rng.uniform(-1, 1, 2) for _ in range(5))
    p = resolve_params(default_params(kind), 2)
    plant, context = _plant()
    a, b, r = (20.0, 3.0, 0.6) if kind == "afsnc" else (20.0, 0.0, 1.0)
    expected = _f_by_hand(q, v, qd, vd, ad, a, b, r)
    got = true_f(plant, context, q, v, qd, vd, ad, *surface_coefficients(kind, p))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-10)


def test_system_uses_masses_and_friction_of_the_scenario():
    config = PlantConfig(
        masses=[2.0, 0.5],
        viscous_friction=np.array([0.3, 0.2]),
        coulomb_friction=np.array([0.1, 0.4]),
    )
    p = resolve_params(default_params("afsnc"), 2)
    system = TrueDynamics(config, "afsnc", p)
    context = system.CreateDefaultContext()
    q, v = np.array([0.2, -0.4]), np.array([0.5, -1.5])
    qd, vd, ad = np.array([0.1, 0.0]), np.array([0.0, 0.05]), np.array([-0.025, 0.0])
    system.get_input_port(0).FixValue(context, np.r_[q, v])
    system.get_input_port(1).FixValue(context, np.r_[qd, vd])
    system.get_input_port(2).FixValue(context, ad)
    got = system.get_output_port().Eval(context)
    expected = _f_by_hand(
        q,
        v,
        qd,
        vd,
        ad,
        20.0,
        3.0,
        0.6,
        masses=(2.0, 0.5),
        fv=np.array([0.3, 0.2]),
        fc=np.array([0.1, 0.4]),
    )
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-10)


def test_logged_f_is_eq15_at_the_logged_state():
    # The closed loop logs f beside f_hat: row k must be eq. (15) at row k's state and
    # reference (qd_ddot from the paper's reference qd = 0.1 (cos 0.5t, sin 0.5t)).
    result = simulate(short_scenario(0.5), "afsnc")
    for k in (0, 37, len(result.t) - 1):
        t = result.t[k]
        ad = -0.1 * 0.25 * np.array([np.cos(0.5 * t), np.sin(0.5 * t)])
        expected = _f_by_hand(
            result.q[k], result.v[k], result.qd[k], result.vd[k], ad, 20.0, 3.0, 0.6
        )
        np.testing.assert_allclose(result.f[k], expected, rtol=1e-9, atol=1e-9)


def test_true_f_samples_equals_true_f_row_by_row():
    rng = np.random.default_rng(5)
    rows = [rng.uniform(-1, 1, (6, 2)) for _ in range(5)]
    plant, context = _plant()
    a, b, r = np.array([20.0, 15.0]), np.array([3.0, 1.0]), np.array([0.6, 0.6])
    got = true_f_samples(plant, context, *rows, a, b, r, np.array([0.3, 0.1]), 0.2)
    for k in range(6):
        expected = true_f(plant, context, *(x[k] for x in rows), a, b, r, np.array([0.3, 0.1]), 0.2)
        np.testing.assert_allclose(got[k], expected, rtol=1e-13, atol=1e-13)
