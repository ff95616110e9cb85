"""The matrix forms of the surface and the torque (SurfaceMap, TorqueMap, used by the
controllers' update) against the plain functions of surfaces.py and laws.py."""

import numpy as np
import pytest
from test_inplace_math import _errors  # the same random errors (e[0] = 0)

from afsnc_drake.laws import TorqueMap, sliding_torque
from afsnc_drake.surfaces import SurfaceMap, fast_surface, linear_surface


@pytest.mark.parametrize("n", [1, 2, 7])
@pytest.mark.parametrize("r", [0.6, 5 / 3, "per-joint"])
def test_fast_surface_map_equals_fast_surface(n, r):
    e, edot = _errors(n, n)
    r = np.linspace(0.3, 1.7, n) if r == "per-joint" else r
    phi1, phi2 = np.full(n, 20.0), np.linspace(1.0, 3.0, n)
    smap = SurfaceMap(n, "fast", phi1=phi1, phi2=phi2, r=r)
    smap.err[:] = np.concatenate([e, edot])
    out = smap.evaluate(np.empty(n))
    expected = fast_surface(e, edot, phi1, phi2, r)
    # The same three terms, summed in another order: equal up to the last bits.
    np.testing.assert_allclose(out, expected, rtol=1e-14, atol=1e-15 * np.abs(expected).max())


@pytest.mark.parametrize("n, lam", [(1, 20.0), (3, np.array([5.0, 10.0, 20.0]))])
def test_linear_surface_map_equals_linear_surface(n, lam):
    e, edot = _errors(n, 10 + n)
    smap = SurfaceMap(n, "linear", lam=lam)
    smap.e[:], smap.edot[:] = e, edot
    np.testing.assert_allclose(
        smap.evaluate(np.empty(n)), linear_surface(e, edot, lam), rtol=1e-14, atol=1e-16
    )


def test_surface_map_by_hand():
    # s = edot + 20 e + 3 sig(e)^0.5 at e = (0.04, -0.25), edot = (1, 0).
    smap = SurfaceMap(2, "fast", phi1=20.0, phi2=3.0, r=0.5)
    smap.err[:] = [0.04, -0.25, 1.0, 0.0]
    np.testing.assert_allclose(
        smap.evaluate(np.empty(2)), [1.0 + 0.8 + 3 * 0.2, -5.0 - 3 * 0.5], rtol=1e-15
    )


@pytest.mark.parametrize("with_network", [True, False])
def test_torque_map_equals_sliding_torque(with_network):
    rng = np.random.default_rng(3)
    k1, k2 = np.array([15.0, 12.0, 9.0]), np.array([1.0, 2.0, 35.0])
    tmap = TorqueMap(3, k1, k2)
    for xi in (10.0, 10.0, 12.5, 0.0):  # repeated and changing xi
        s = rng.normal(size=3)
        f_hat = rng.normal(size=3) if with_network else np.zeros(3)
        tmap.s[:], tmap.sw[:], tmap.f_hat[:] = s, np.sign(s), f_hat
        expected = sliding_torque(s, f_hat, k1, k2, xi, np.sign(s))
        np.testing.assert_allclose(
            tmap.evaluate(xi, np.empty(3)),
            expected,
            rtol=1e-14,
            atol=1e-15 * np.abs(expected).max(),
        )


def test_torque_map_by_hand():
    # tau = f_hat + (K1 + xi) s + K2 sgn(s) with scalar gains K1 = 15, K2 = 1, xi = 10.
    tmap = TorqueMap(2, 15.0, 1.0)
    tmap.s[:], tmap.sw[:], tmap.f_hat[:] = [0.2, -1.0], [1.0, -1.0], [0.5, 0.25]
    np.testing.assert_allclose(
        tmap.evaluate(10.0, np.empty(2)), [0.5 + 25 * 0.2 + 1.0, 0.25 - 25.0 - 1.0], rtol=1e-15
    )
