"""Sliding surfaces and the signed power sig(e)^r (THEORY.md section 4).

Plain numpy functions, elementwise over joints: the reference form of the math, which the
numpy control step runs and the compiled step (csrc/step.c) is tested against. They also
work on numpy object arrays of pydrake's AutoDiffXd (scalar conversion, THEORY.md section
12). Error convention: ``e = qd - q``, ``edot = qd_dot - q_dot``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

#: Floor on |e| inside |e|^(r-1) when r < 1 (THEORY.md section 5), so that the derivative of
#: sig(e)^r stays finite at e = 0.
ABS_FLOOR = 1e-6


def power(base: npt.ArrayLike, exponent: npt.ArrayLike) -> np.ndarray:
    """``base ** exponent`` elementwise, for floats and for AutoDiffXd entries in either
    (pydrake has no AutoDiffXd ** AutoDiffXd): with an AutoDiffXd exponent the derivative
    ``base^r ln(base) dr`` is added (0 where base = 0, the limit for r > 0).

    Args:
        base: array of values >= 0.
        exponent: scalar or per-element array.
    """
    base, exponent = np.asarray(base), np.asarray(exponent)
    if base.dtype != object and exponent.dtype != object:
        return base**exponent
    base, exponent = np.broadcast_arrays(base, exponent)
    return np.array(
        [_power_ad(b, r) for b, r in zip(base.ravel(), exponent.ravel())], dtype=object
    ).reshape(base.shape)


def _power_ad(b: Any, r: Any) -> Any:
    if not hasattr(r, "derivatives"):
        return b ** float(r)
    autodiff = type(r)  # pydrake's AutoDiffXd, taken from the value: core imports no Drake
    value = b ** r.value()  # AutoDiffXd ** float carries the base's derivative
    rd = r.derivatives()
    bv = b.value() if hasattr(b, "value") else float(b)
    if bv <= 0.0 or not np.any(rd):
        return value
    vv = value.value() if hasattr(value, "value") else float(value)
    d = value.derivatives() if hasattr(value, "derivatives") else np.zeros(0)
    extra = vv * np.log(bv) * rd
    return autodiff(vv, extra if d.size == 0 else d + extra)


def sig(e: npt.ArrayLike, r: npt.ArrayLike) -> np.ndarray:
    """Signed power ``sig(e)^r = |e|^r * sgn(e)``, elementwise (``sig(0) = 0``).

    On AutoDiffXd entries the derivative with respect to e is the one :func:`sig_rate`
    uses: ``r max(|e|, ABS_FLOOR)^(r-1)``, finite at e = 0 (where |e|^r with r < 1 has
    none: AutoDiffXd would give inf or NaN, and so would ``Linearize`` at rest). The
    values are unchanged, and so is everything computed in float.

    Args:
        e: array of errors.
        r: positive exponent (scalar or per-element array).
    """
    e_arr = np.asarray(e)
    if e_arr.dtype == object:
        e_b, r_b = np.broadcast_arrays(e_arr, np.asarray(r))
        return np.array(
            [_sig_ad(x, y) for x, y in zip(e_b.ravel(), r_b.ravel())], dtype=object
        ).reshape(e_b.shape)
    return power(np.abs(e), r) * np.sign(e)


def _sig_ad(e: Any, r: Any) -> Any:
    """sig(e)^r of one AutoDiffXd (or float) e with a finite derivative at e = 0."""
    if not hasattr(e, "derivatives"):
        return power(np.abs(np.asarray(e)), np.asarray(r)) * np.sign(e)
    rv = r.value() if hasattr(r, "value") else float(r)
    ev = e.value()
    if rv >= 1.0 or abs(ev) >= ABS_FLOOR:
        return power(np.abs(np.asarray(e)), np.asarray(r))[()] * np.sign(ev)
    autodiff = type(e)
    value = abs(ev) ** rv * np.sign(ev)
    slope = rv * ABS_FLOOR ** (rv - 1.0)
    d = slope * e.derivatives()
    if hasattr(r, "derivatives") and ev != 0.0 and np.any(r.derivatives()):
        d = d + value * np.log(abs(ev)) * r.derivatives()
    return autodiff(value, d)


def sig_rate(e: npt.ArrayLike, edot: npt.ArrayLike, r: float | np.ndarray) -> np.ndarray:
    """Time derivative of sig(e)^r: ``r |e|^(r-1) edot``.

    For r < 1, |e| is floored at :data:`ABS_FLOOR` inside |e|^(r-1) (THEORY.md section 5).

    Args:
        e: array of errors.
        edot: array of error rates.
        r: positive exponent.
    """
    mag = np.abs(e)
    mag = np.where(np.asarray(r) < 1.0, np.maximum(mag, ABS_FLOOR), mag)
    return r * power(mag, r - 1.0) * edot


def linear_surface(e: np.ndarray, edot: np.ndarray, lam: npt.ArrayLike) -> np.ndarray:
    """Linear sliding surface ``s = edot + lam * e``.

    Args:
        e: position error qd - q.
        edot: velocity error qd_dot - q_dot.
        lam: positive slope Lambda (scalar or per joint).
    """
    return edot + lam * e


def fast_surface(
    e: np.ndarray, edot: np.ndarray, phi1: npt.ArrayLike, phi2: npt.ArrayLike, r: npt.ArrayLike
) -> np.ndarray:
    """Fast sliding surface of eq. (6): ``s = edot + phi1 e + phi2 sig(e)^r``.

    Args:
        e: position error qd - q.
        edot: velocity error qd_dot - q_dot.
        phi1: linear gain (scalar or per joint).
        phi2: power-term gain (scalar or per joint).
        r: exponent; r < 1 gives the finite-time (terminal) surface.
    """
    return edot + phi1 * e + phi2 * sig(e, r)
