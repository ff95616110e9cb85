"""The in-place variants of the math (used by the controllers' update) against the plain
functions of surfaces.py, rbf.py and laws.py, which stay the reference."""

import numpy as np
import pytest

from afsnc_drake.laws import sliding_torque, sliding_torque_into, switching, switching_into
from afsnc_drake.rbf import (
    RbfFeatureMap,
    rbf_centers,
    rbf_features,
    weight_update,
    weight_update_into,
)
from afsnc_drake.surfaces import (
    fast_surface,
    fast_surface_into,
    linear_surface,
    linear_surface_into,
)


def _errors(n, seed):
    rng = np.random.default_rng(seed)
    e = rng.normal(scale=0.05, size=n)
    e[0] = 0.0  # sig(0) = 0 must come out exactly
    return e, rng.normal(scale=0.5, size=n)


@pytest.mark.parametrize("n", [1, 2, 7])
@pytest.mark.parametrize("r", [0.6, 5 / 3, "per-joint"])
def test_fast_surface_into_is_bitwise_fast_surface(n, r):
    e, edot = _errors(n, n)
    r = np.linspace(0.3, 1.7, n) if r == "per-joint" else r
    phi1, phi2 = np.full(n, 20.0), np.linspace(1.0, 3.0, n)
    out, work = np.empty(n), np.empty(n)
    fast_surface_into(e, edot, phi1, phi2, r, out, work)
    np.testing.assert_array_equal(out, fast_surface(e, edot, phi1, phi2, r))


@pytest.mark.parametrize("n", [1, 3])
def test_linear_surface_into_is_bitwise_linear_surface(n):
    e, edot = _errors(n, 10 + n)
    lam = np.linspace(5.0, 20.0, n)
    out = np.empty(n)
    linear_surface_into(e, edot, lam, out)
    np.testing.assert_array_equal(out, linear_surface(e, edot, lam))


@pytest.mark.parametrize("mode", ["sign", "saturation"])
def test_switching_into_equals_switching(mode):
    s = np.array([-1.0, -0.01, 0.0, 0.02, 3.0])
    out = np.empty(5)
    switching_into(s, mode, 0.05, out)
    np.testing.assert_array_equal(out, switching(s, mode, 0.05))


def test_switching_into_rejects_unknown_mode():
    with pytest.raises(ValueError, match="switching"):
        switching_into(np.zeros(2), "tanh", 0.05, np.empty(2))


@pytest.mark.parametrize("with_network", [True, False])
def test_sliding_torque_into_is_bitwise_sliding_torque(with_network):
    rng = np.random.default_rng(3)
    s, f_hat = rng.normal(size=3), rng.normal(size=3)
    k1, k2, xi = np.array([15.0, 12.0, 9.0]), np.array([1.0, 2.0, 35.0]), 10.0
    sw = np.sign(s)
    out, work = np.empty(3), np.empty(3)
    sliding_torque_into(s, f_hat if with_network else None, k1, k2, xi, sw, out, work)
    expected = sliding_torque(s, f_hat if with_network else np.zeros(3), k1, k2, xi, sw)
    np.testing.assert_array_equal(out, expected)


@pytest.mark.parametrize(
    "b,n,c_span,width",
    [(12, 2, 1.5, np.sqrt(2)), (192, 2, 1.5, 0.5), (48, 7, 3.0, 2.0), (1, 1, 1.5, 1.0)],
)
def test_feature_map_equals_rbf_features(b, n, c_span, width):
    centers = rbf_centers(b, c_span, 5 * n)
    fmap = RbfFeatureMap(centers, width)
    rng = np.random.default_rng(b + n)
    for _ in range(20):
        x = rng.normal(scale=1.0, size=5 * n)
        fmap.x[:] = x
        phi = fmap.evaluate()
        expected = rbf_features(x, centers, width)
        # Equal up to rounding in the exponent: relative error ~1e-15 for such inputs.
        np.testing.assert_allclose(phi, expected, rtol=1e-13, atol=1e-300)


def test_feature_map_with_general_centres():
    rng = np.random.default_rng(7)
    centers = rng.normal(size=(10, 6))  # not the spec's equal-coordinate centres
    fmap = RbfFeatureMap(centers, 1.3)
    x = rng.normal(size=6)
    fmap.x[:] = x
    np.testing.assert_allclose(
        fmap.evaluate(float(x @ x)), rbf_features(x, centers, 1.3), rtol=1e-13
    )


@pytest.mark.parametrize("b,n", [(12, 2), (192, 7)])
def test_weight_update_into_equals_weight_update(b, n):
    rng = np.random.default_rng(b)
    W = rng.normal(size=(b, n))
    phi, s = rng.random(b), rng.normal(size=n)
    q_gain, T = np.linspace(10.0, 30.0, n), 0.005
    expected = weight_update(W, phi, s, q_gain, T)
    weight_update_into(W, phi, s, q_gain * T, np.empty((1, n)), np.empty((b, n)))
    # Folding T into Q changes only the rounding of each increment.
    np.testing.assert_allclose(W, expected, rtol=1e-15, atol=1e-15)
