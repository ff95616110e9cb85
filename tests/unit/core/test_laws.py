"""Switching functions, the shared torque law and the xi update."""

import numpy as np
import pytest

from afsnc_drake.core.laws import sliding_torque, switching, xi_update


def test_sign_switching_has_sign_zero_at_zero():
    np.testing.assert_array_equal(switching(np.array([-2.0, 0.0, 0.3])), [-1, 0, 1])


def test_saturation_is_linear_inside_the_boundary_layer():
    np.testing.assert_allclose(
        switching(np.array([-1.0, 0.01, 0.05, 0.2]), "saturation", 0.05), [-1.0, 0.2, 1.0, 1.0]
    )


def test_unknown_switching_mode_is_refused():
    with pytest.raises(ValueError, match="switching"):
        switching(np.zeros(2), "tanh")


def test_sliding_torque_by_hand():
    # f_hat + (K1 + xi) s + K2 sw = (1, -2) + 25 * (0.1, -0.2) + 35 * (1, -1)
    tau = sliding_torque(
        np.array([0.1, -0.2]), np.array([1.0, -2.0]), 15.0, 35.0, 10.0, np.array([1.0, -1.0])
    )
    np.testing.assert_allclose(tau, [1 + 2.5 + 35, -2 - 5 - 35], rtol=1e-15)


def test_xi_constant_with_zero_rates():
    assert xi_update(10.0, np.array([3.0, 4.0]), 0.0, 0.0, 10.0, 100.0, 0.005) == 10.0


def test_xi_update_by_hand():
    # 10 + 0.005 * (2 * 25 - 0.5 * (10 - 4)) = 10 + 0.005 * 47 = 10.235
    assert xi_update(10.0, np.array([3.0, 4.0]), 2.0, 0.5, 4.0, 100.0, 0.005) == pytest.approx(
        10.235, rel=1e-15
    )


@pytest.mark.parametrize(
    "xi, gamma, sigma, expected",
    [
        (99.9, 1000.0, 0.0, 100.0),  # 99.9 + 0.005 * 1000 * 2 = 109.9 -> clipped at xi_max
        (10.0, 0.0, 1000.0, 0.0),  # 10 + 0.005 * (-1000 * 10) = -40 -> clipped at 0
    ],
)
def test_xi_update_is_bounded(xi, gamma, sigma, expected):
    assert xi_update(xi, np.array([1.0, 1.0]), gamma, sigma, 0.0, 100.0, 0.005) == expected


def test_implicit_switching_by_hand():
    from afsnc_drake.core.laws import implicit_switching

    # m / T - (K1 + xi) = 1 / 0.005 - 25 = 175; K2 = 1: 175 s, projected onto [-1, 1].
    s = np.array([0.001, -0.004, 0.01, 0.0])
    sw = implicit_switching(s, 15.0, 1.0, 10.0, 1.0, 0.005)
    np.testing.assert_allclose(sw, [0.175, -0.7, 1.0, 0.0], rtol=1e-15)


def test_implicit_switching_lands_the_nominal_sliding_dynamics_on_the_surface():
    """On the model it predicts with, s_(k+1) = s_k - (T/m)((K1 + xi) s_k + K2 sw) (the
    explicit Euler step of m s_dot = -(K1 + xi) s - K2 sw), the implicit term reaches
    s = 0 and stays there; the sign term chatters around it."""
    from afsnc_drake.core.laws import implicit_switching, switching

    T, m, k1, k2, xi = 0.005, 0.5, 15.0, 2.0, 5.0
    for law in ("implicit", "sign"):
        s, history = np.array([0.3]), []
        for _ in range(400):
            if law == "implicit":
                sw = implicit_switching(s, k1, k2, xi, m, T)
            else:
                sw = switching(s, "sign")
            s = s - (T / m) * ((k1 + xi) * s + k2 * sw)
            history.append(float(s[0]))
        tail = np.abs(history[-100:])
        if law == "implicit":
            assert tail.max() < 1e-15
        else:
            assert tail.min() > 1e-4  # |s| >= the reach T K2 / m times a fraction
