"""Gaussian RBF network of eq. (16)-(17) and its weight update: eq. (24) and the robust
modifications of THEORY.md section 10 (leakage, dead zone, anti-windup, projection).

Plain numpy functions: the reference form of the math, which the numpy control step runs
and the compiled step (csrc/step.c) is tested against. They also work on numpy object
arrays of pydrake's AutoDiffXd (scalar conversion, THEORY.md section 12).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt


def rbf_centers(num_centers: int, c_span: Any, input_size: int) -> np.ndarray:
    """Centres of THEORY.md section 4: centre j has all ``input_size`` coordinates equal
    to ``linspace(-c_span, c_span, num_centers)[j]``.

    Args:
        num_centers: number of nodes b (>= 1); one node sits at 0.
        c_span: half-width of the spread of the centres.
        input_size: length of the network input (5 n).

    Returns:
        A (b, input_size) array.
    """
    return np.repeat(np.asarray(center_levels(num_centers, c_span))[:, None], input_size, axis=1)


def center_levels(num_centers: int, c_span: Any) -> np.ndarray:
    """The levels ``linspace(-c_span, c_span, num_centers)`` (0 for one centre), computed
    as numpy's linspace does (``j * step - c_span``, the last one exactly ``c_span``) so
    that they are the same for a float and work for an AutoDiffXd ``c_span``.

    Args:
        num_centers: number of nodes b (>= 1).
        c_span: half-width of the spread.

    Returns:
        A length-b array (object dtype for an AutoDiffXd ``c_span``).
    """
    if num_centers == 1:
        return np.zeros(1)
    step = (c_span - (-c_span)) / (num_centers - 1)
    levels = np.arange(num_centers) * step + (-c_span)
    levels[-1] = c_span
    return levels


def rbf_features(x: np.ndarray, centers: np.ndarray, width: Any) -> np.ndarray:
    """Gaussian features ``phi_j(x) = exp(-||x - mu_j||^2 / (2 sigma^2))``.

    Args:
        x: network input of length m.
        centers: (b, m) array of centres mu_j.
        width: sigma (> 0).

    Returns:
        A length-b array.
    """
    d = x[None, :] - centers
    return np.exp(-np.sum(d * d, axis=1) / (2.0 * width * width))


def network_input(
    q: npt.ArrayLike, v: npt.ArrayLike, qd: npt.ArrayLike, vd: npt.ArrayLike, ad: npt.ArrayLike
) -> np.ndarray:
    """The input ``x = [q, q_dot, qd, qd_dot, qd_ddot]`` (5 n values)."""
    return np.concatenate([q, v, qd, vd, ad])


def weight_update(
    W: npt.ArrayLike, phi: np.ndarray, s: np.ndarray, q_gain: npt.ArrayLike, period: float
) -> np.ndarray:
    """One sampled step of eq. (24): ``W + T phi s^T Q`` with Q = diag(q_gain).

    Args:
        W: (b, n) weights.
        phi: length-b features at this sample.
        s: length-n sliding surface at this sample.
        q_gain: learning rate per joint (scalar or length n).
        period: control period T.
    """
    return W + period * np.outer(phi, s * q_gain)


def adapt_weights(
    W: npt.ArrayLike,
    phi: np.ndarray,
    s: np.ndarray,
    q_gain: npt.ArrayLike,
    period: float,
    rho: Any = 0.0,
    adapting: npt.ArrayLike | None = None,
    w_max: npt.ArrayLike | None = None,
) -> np.ndarray:
    """One sampled step of the robust weight update of THEORY.md section 10:

    ``W_:,i + T q_i (phi s_i - rho W_:,i)`` for each joint i that adapts, ``W_:,i``
    unchanged for the others, then each column whose norm exceeds ``w_max_i`` scaled
    back to that norm (projection onto the ball).

    With ``rho = 0``, every joint adapting and no bound, this is :func:`weight_update`
    (eq. (24)).

    Args:
        W: (b, n) weights.
        phi: length-b features at this sample.
        s: length-n sliding surface at this sample.
        q_gain: learning rate per joint (scalar or length n).
        period: control period T.
        rho: the leakage rate (:func:`~afsnc_drake.core.laws.leakage_rate`; 0: none).
        adapting: length-n booleans, the joints that adapt at this sample
            (:func:`~afsnc_drake.core.laws.adapting_joints`); None: all.
        w_max: length-n column-norm bounds (inf: none), or None for none.

    Returns:
        The new (b, n) weights.
    """
    W = np.asarray(W)
    q = np.broadcast_to(q_gain, np.shape(s))
    new = W + period * ((phi[:, None] * s[None, :] - rho * W) * q[None, :])
    if adapting is not None:
        new = np.where(np.asarray(adapting, dtype=bool)[None, :], new, W)
    if w_max is not None:
        new = project_columns(new, w_max)
    return new


def column_norms(W: npt.ArrayLike) -> np.ndarray:
    """The Euclidean norm of each column of W, ``||W_:,i||_2`` (n values): the size of
    joint i's weights (``w_norm`` in the logs, THEORY.md section 10).

    Args:
        W: (b, n) weights.
    """
    W = np.asarray(W)
    squares = np.sum(W * W, axis=0)
    if W.dtype != object:
        return np.sqrt(squares)
    # AutoDiffXd: sqrt has no derivative at 0; the norm of a zero column is 0.
    return np.array([np.sqrt(x) if x > 0 else 0.0 * x for x in squares], dtype=object)


def project_columns(W: npt.ArrayLike, w_max: npt.ArrayLike) -> np.ndarray:
    """Scales each column of W whose norm exceeds ``w_max_i`` down to norm ``w_max_i``
    (the projection onto the ball of radius w_max_i); other columns are unchanged.

    Args:
        W: (b, n) weights.
        w_max: length-n bounds (> 0; inf for no bound).

    Returns:
        The projected (b, n) weights.
    """
    W = np.asarray(W)
    norms = column_norms(W)
    bound = np.broadcast_to(w_max, norms.shape)
    over = norms > bound
    if not np.any(over):
        return W
    scale = np.where(over, bound / np.where(over, norms, 1.0), 1.0)
    return W * scale[None, :]
