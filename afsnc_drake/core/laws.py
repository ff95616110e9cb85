"""Control laws of THEORY.md sections 4 and 10: the switching function, the torque
shared by the four controllers, the bounded update of the adaptive gain xi, and the
actuator-limit and robust-adaptation rules (torque clipping, anti-windup, leakage, dead
zone).

Plain numpy functions: the reference form of the math, which the numpy control step runs
and the compiled step (csrc/step.c) is tested against. They also work on numpy object
arrays of pydrake's AutoDiffXd (scalar conversion, THEORY.md section 12).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

#: The switching functions: ``sign``, the boundary layer ``saturation`` and the implicit
#: (backward-Euler) discretisation ``implicit`` (THEORY.md section 14).
SWITCHING_MODES = ("sign", "saturation", "implicit")
#: Leakage modes of the weight update (THEORY.md section 10).
LEAKAGE_MODES = ("none", "sigma", "e")


def switching(s: np.ndarray, mode: str = "sign", boundary: Any = 0.05) -> np.ndarray:
    """Switching function ``sgn(s)`` or the boundary layer ``sat(s / boundary)``.

    The ``implicit`` mode needs more than s (the gains, xi and the period): it is
    :func:`implicit_switching`, which :func:`afsnc_drake.core.update.control_update` calls.

    Args:
        s: sliding surface.
        mode: ``"sign"`` or ``"saturation"``.
        boundary: boundary-layer width Phi (> 0), used with ``"saturation"``.
    """
    if mode == "sign":
        return np.sign(s)
    if mode == "saturation":
        return np.clip(s / boundary, -1.0, 1.0)
    raise ValueError(f"switching must be one of {SWITCHING_MODES}, got {mode!r}")


def implicit_switching(
    s: np.ndarray,
    k1: npt.ArrayLike,
    k2: npt.ArrayLike,
    xi: Any,
    inertia: npt.ArrayLike,
    period: float,
) -> np.ndarray:
    """The implicit (backward-Euler) switching term (THEORY.md section 14): the projection
    onto [-1, 1] of the sliding variable predicted one sample ahead, in units of the
    switching term's reach over one sample,
    ``proj((inertia / T - (K1 + xi)) s / K2)``.

    The prediction is the nominal sliding dynamics of each joint with inertia m_i
    (``inertia``), the estimate f_hat taken to cancel the dynamics it is there for:
    ``s_(k+1) = s_k - (T / m_i) ((K1 + xi) s_k + K2 sw)`` with ``sw`` in Sgn(s_(k+1)); its
    solution is ``sw = proj(m_i s~ / (T K2))`` with ``s~ = s_k - (T / m_i)(K1 + xi) s_k``,
    which is the expression above. On the surface (|s~| within the reach) the predicted
    s_(k+1) is 0 and sw is the exact value that puts it there: no chattering.

    Args:
        s: sliding surface s_k (n).
        k1: proportional gain K1 (scalar or n).
        k2: switching gain K2 (scalar or n).
        xi: the adaptive gain used at this sample (0 without adaptation).
        inertia: the nominal inertia m_i of each joint (kg m^2, > 0; scalar or n).
        period: the control period T (s).
    """
    m: Any = inertia  # (Any: float or AutoDiffXd entries, scalar or per joint)
    return np.clip((m / period - (k1 + xi)) * s / k2, -1.0, 1.0)


def sliding_torque(
    s: np.ndarray,
    f_hat: npt.ArrayLike,
    k1: npt.ArrayLike,
    k2: npt.ArrayLike,
    xi: Any,
    sw: np.ndarray,
) -> np.ndarray:
    """The torque all four controllers share: ``f_hat + (K1 + xi) s + K2 sw(s)``.

    SMC is the case f_hat = 0, xi = 0; NNSMC has xi = 0.

    Args:
        s: sliding surface (n).
        f_hat: network estimate (n), zeros without a network.
        k1: proportional gain K1 (scalar or n).
        k2: switching gain K2 (scalar or n).
        xi: adaptive gain (scalar), 0 without adaptation.
        sw: switching function value sw(s) (n).
    """
    return f_hat + (k1 + xi) * s + k2 * sw


def xi_update(
    xi: Any, s: np.ndarray, gamma_xi: Any, sigma_xi: Any, xi0: Any, xi_max: Any, period: float
) -> Any:
    """One sampled step of the bounded adaptive gain:
    ``clip(xi + T (gamma ||s||^2 - sigma (xi - xi0)), 0, xi_max)``.

    With gamma_xi = sigma_xi = 0 (the default) xi stays constant.

    Args:
        xi: the adaptive gain xi_k.
        s: sliding surface s_k (n).
        gamma_xi: adaptation rate (>= 0).
        sigma_xi: leakage towards xi0 (>= 0).
        xi0: rest value.
        xi_max: upper bound.
        period: control period T.
    """
    xi_next = xi + period * (gamma_xi * (s @ s) - sigma_xi * (xi - xi0))
    return min(max(xi_next, 0.0), xi_max)


def clip_torque(tau_raw: np.ndarray, limit: npt.ArrayLike | None) -> np.ndarray:
    """The torque the controller outputs under its own limit (THEORY.md section 10, step
    1): ``clip(tau_raw, -limit, limit)``.

    Args:
        tau_raw: the unclipped torque (n).
        limit: per-joint limit (n values > 0; inf for none), or None for none.
    """
    if limit is None:
        return tau_raw
    return np.clip(tau_raw, -np.asarray(limit), np.asarray(limit))


def windup_frozen(
    tau_raw: np.ndarray, s: np.ndarray, limit: npt.ArrayLike | None, anti_windup: bool
) -> npt.NDArray[np.bool_]:
    """The joints whose adaptation anti-windup freezes (THEORY.md section 10, step 2):
    those saturated in the direction of s, ``|tau_raw_i| > limit_i`` and
    ``s_i tau_raw_i > 0``.

    Args:
        tau_raw: the unclipped torque (n).
        s: sliding surface (n).
        limit: per-joint limit (n values; inf for none), or None for none.
        anti_windup: whether anti-windup is on.

    Returns:
        A length-n boolean array (all False when off or without a limit).
    """
    n = np.shape(s)[0]
    if not anti_windup or limit is None:
        return np.zeros(n, dtype=bool)
    return np.asarray((np.abs(tau_raw) > limit) & (s * tau_raw > 0), dtype=bool)


def leakage_rate(leakage: str, sigma_w: Any, s: np.ndarray) -> Any:
    """The leakage rate rho of the weight update (THEORY.md section 10, step 3): 0
    (``none``), ``sigma_w`` (``sigma``, sigma-modification) or ``sigma_w ||s||_2``
    (``e``, e-modification).

    Args:
        leakage: ``none``, ``sigma`` or ``e``.
        sigma_w: the leakage coefficient (>= 0).
        s: sliding surface (n).
    """
    if leakage == "none":
        return 0.0
    if leakage == "sigma":
        return sigma_w
    if leakage == "e":
        return sigma_w * np.sqrt(s @ s)
    raise ValueError(f"leakage must be one of {LEAKAGE_MODES}, got {leakage!r}")


def adapting_joints(
    s: npt.ArrayLike, dead_zone: npt.ArrayLike, frozen: npt.ArrayLike
) -> npt.NDArray[np.bool_]:
    """The joints whose weights adapt at this sample (THEORY.md section 10, step 3): not
    frozen by anti-windup and outside the dead zone, ``|s_i| > dead_zone_i``.

    Args:
        s: sliding surface (n).
        dead_zone: per-joint width (>= 0).
        frozen: length-n booleans from :func:`windup_frozen`.

    Returns:
        A length-n boolean array.
    """
    return np.asarray((np.abs(s) > dead_zone) & ~np.asarray(frozen, dtype=bool), dtype=bool)
