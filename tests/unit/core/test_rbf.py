"""RBF network of eq. (16)-(17), (24) against hand computations."""

import numpy as np
import pytest

from afsnc_drake.core.rbf import network_input, rbf_centers, rbf_features, weight_update


def test_centers_spread_evenly_with_equal_coordinates():
    c = rbf_centers(5, 1.5, 10)
    assert c.shape == (5, 10)
    np.testing.assert_allclose(c[:, 0], [-1.5, -0.75, 0.0, 0.75, 1.5])
    assert np.all(c == c[:, :1])  # every coordinate of a centre is equal


def test_single_center_sits_at_zero():
    np.testing.assert_array_equal(rbf_centers(1, 1.5, 4), np.zeros((1, 4)))


def test_features_by_hand():
    # x = (1, 0), centres at (0, 0) and (1, 1), sigma = 1:
    # ||x - mu_1||^2 = 1, ||x - mu_2||^2 = 1 -> both exp(-1/2); a third at (1, 0): 1.
    centers = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0]])
    phi = rbf_features(np.array([1.0, 0.0]), centers, 1.0)
    np.testing.assert_allclose(phi, [np.exp(-0.5), np.exp(-0.5), 1.0], rtol=1e-15)


def test_feature_width_scales_distance():
    # sigma = sqrt(2): exp(-d^2 / 4) with d^2 = 2 -> exp(-0.5)
    phi = rbf_features(np.array([1.0, 1.0]), np.zeros((1, 2)), np.sqrt(2.0))
    assert phi[0] == pytest.approx(np.exp(-0.5), rel=1e-15)


def test_network_input_order():
    x = network_input(*[np.full(2, k) for k in range(5)])
    np.testing.assert_array_equal(x, [0, 0, 1, 1, 2, 2, 3, 3, 4, 4])


def test_weight_update_by_hand():
    # W + T phi s^T Q: phi = (1, 2), s = (3, -1), Q = (20, 10), T = 0.005
    W = np.ones((2, 2))
    W1 = weight_update(
        W, np.array([1.0, 2.0]), np.array([3.0, -1.0]), np.array([20.0, 10.0]), 0.005
    )
    expected = 1.0 + 0.005 * np.array([[1 * 3 * 20, 1 * -1 * 10], [2 * 3 * 20, 2 * -1 * 10]])
    np.testing.assert_allclose(W1, expected, rtol=1e-15)
