"""Sliding surfaces and sig(e)^r against values worked out by hand."""

import numpy as np
import pytest

from afsnc_drake.core.surfaces import ABS_FLOOR, fast_surface, linear_surface, sig, sig_rate


@pytest.mark.parametrize(
    "e, r, expected",
    [
        (8.0, 1.0 / 3.0, 2.0),  # cube root of 8
        (-8.0, 1.0 / 3.0, -2.0),  # the sign is kept
        (0.0, 0.6, 0.0),  # sig(0) = 0
        (0.25, 0.5, 0.5),
        (-0.5, 2.0, -0.25),  # |e|^2 sgn(e), not e^2
    ],
)
def test_sig_by_hand(e, r, expected):
    assert sig(np.array([e]), r)[0] == pytest.approx(expected, rel=1e-15)


def test_sig_rate_is_derivative_of_sig():
    e, edot, r = np.array([0.3, -0.2]), np.array([1.5, 0.7]), 0.6
    h = 1e-7
    numeric = (sig(e + h * edot, r) - sig(e - h * edot, r)) / (2 * h)
    np.testing.assert_allclose(sig_rate(e, edot, r), numeric, rtol=1e-6)


def test_sig_rate_floors_abs_e_for_r_below_one():
    # r |e|^(r-1) edot with |e| floored at 1e-6: 0.6 * (1e-6)^(-0.4) * 2.
    assert sig_rate(np.array([0.0]), np.array([2.0]), 0.6)[0] == pytest.approx(
        0.6 * ABS_FLOOR**-0.4 * 2.0
    )


def test_linear_surface_by_hand():
    # s = edot + lam e = [0.5 + 20 * 0.01, -0.1 + 20 * (-0.02)]
    s = linear_surface(np.array([0.01, -0.02]), np.array([0.5, -0.1]), 20.0)
    np.testing.assert_allclose(s, [0.7, -0.5], rtol=1e-14)


def test_fast_surface_by_hand():
    # e = 0.001: 0.001^0.6 = 10^-1.8 = 0.0158489...; s = 0.2 + 20e + 3 * that.
    e, edot = np.array([0.001]), np.array([0.2])
    expected = 0.2 + 20 * 0.001 + 3 * 10**-1.8
    assert fast_surface(e, edot, 20.0, 3.0, 0.6)[0] == pytest.approx(expected, rel=1e-14)


def test_fast_surface_reduces_to_linear_without_power_term():
    e, edot = np.array([0.3, -0.1]), np.array([0.2, 0.4])
    np.testing.assert_allclose(fast_surface(e, edot, 20.0, 0.0, 0.6), linear_surface(e, edot, 20.0))
