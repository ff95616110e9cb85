"""One sample of a controller (THEORY.md sections 4 and 10) as one plain numpy function,
composed of the plain functions of surfaces.py, rbf.py and laws.py.

This is the controllers' *numpy step*: the reference the compiled step (csrc/step.c) is
held to, and the math of the scalar-converted controllers (AutoDiffXd entries: THEORY.md
section 12). Float controllers on the numpy step (``step="numpy"``, or no C compiler)
run its fused form, :func:`afsnc_drake.core.fast_step.step`: the same numpy operations
without the Python layers, held to this function bit for bit (tests/unit/core/test_fast_step.py).

Sample k, with the weights W_k and the gain xi_k of the state:

1. e = qd - q, edot = vd - v; s_k on the controller's surface; sw(s_k) (the implicit
   switching also reads K1, K2, xi_k, the nominal inertia and T);
2. phi(x_k) and f_hat_k = W_k^T phi (network controllers);
3. tau_raw = f_hat + (K1 + xi_k) s + K2 sw(s); tau_k = clip(tau_raw, +-torque_limit);
4. the joints frozen by anti-windup, the leakage rate rho, the joints that adapt;
   W_(k+1) by the (robust) weight update, projected onto ||W_:,i|| <= w_max_i;
5. xi_(k+1) by the bounded gain update, unchanged while any joint is frozen.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from afsnc_drake.core.laws import (
    adapting_joints,
    clip_torque,
    implicit_switching,
    leakage_rate,
    sliding_torque,
    switching,
    windup_frozen,
    xi_update,
)
from afsnc_drake.core.rbf import (
    adapt_weights,
    center_levels,
    column_norms,
    network_input,
    rbf_features,
)
from afsnc_drake.core.surfaces import fast_surface, linear_surface


@dataclasses.dataclass(frozen=True)
class Sample:
    """What one sample computes.

    Attributes:
        tau: the torque tau_k held until the next sample (n).
        s: the sliding surface s_k (n).
        f_hat: the estimate W_k^T phi(x_k) (n; zeros without a network).
        xi_used: the gain xi_k used in tau_k (0 without adaptation).
        W: the weights W_(k+1) for the next sample ((b, n)).
        xi: the gain xi_(k+1) for the next sample.
        w_norm: the column norms of W_(k+1) (n).
        frozen: the joints anti-windup froze at this sample (n booleans).
    """

    tau: np.ndarray
    s: np.ndarray
    f_hat: np.ndarray
    xi_used: object
    W: np.ndarray
    xi: object
    w_norm: np.ndarray
    frozen: np.ndarray


def control_update(
    gains: Any,
    x_state: np.ndarray,
    x_desired: np.ndarray,
    accel: np.ndarray,
    W: np.ndarray,
    xi: Any,
    period: float,
    *,
    fast: bool,
    network: bool,
    adaptive: bool,
) -> Sample:
    """One sample of a controller.

    Args:
        gains: the controller's parameters as a
            :class:`~afsnc_drake.config.params.GainView` (or ResolvedParams).
        x_state: measured [q, v] (2n).
        x_desired: [qd, vd] (2n).
        accel: qd_ddot (n).
        W: the weights W_k ((b, n)).
        xi: the gain xi_k.
        period: the control period T.
        fast: the fast surface of eq. (6) (else the linear one).
        network: whether the controller has the RBF network.
        adaptive: whether it uses (and adapts) xi.

    Returns:
        A :class:`Sample`.
    """
    p = gains
    n = len(accel)
    q, v = x_state[:n], x_state[n:]
    qd, vd = x_desired[:n], x_desired[n:]
    e, edot = qd - q, vd - v
    s = fast_surface(e, edot, p.phi1, p.phi2, p.r) if fast else linear_surface(e, edot, p.lam)
    xi_used = xi if adaptive else 0.0
    if p.switching == "implicit":
        sw = implicit_switching(s, p.k1, p.k2, xi_used, p.inertia, period)
    else:
        sw = switching(s, p.switching, p.boundary)
    if network:
        x = network_input(q, v, qd, vd, accel)
        levels = center_levels(W.shape[0], p.c_span)
        centers = np.repeat(np.asarray(levels)[:, None], x.shape[0], axis=1)
        phi = rbf_features(x, centers, p.width)
        f_hat = phi @ W
    else:
        f_hat = np.zeros(n)
    tau_raw = sliding_torque(s, f_hat, p.k1, p.k2, xi_used, sw)
    tau = clip_torque(tau_raw, p.torque_limit)
    frozen = windup_frozen(tau_raw, s, p.torque_limit, p.anti_windup)
    if network:
        rho = leakage_rate(p.leakage, p.sigma_w, s)
        adapting = adapting_joints(s, p.dead_zone, frozen)
        W_next = adapt_weights(W, phi, s, p.q_gain, period, rho, adapting, p.w_max)
    else:
        W_next = W
    if adaptive and not np.any(frozen):
        xi_next = xi_update(xi, s, p.gamma_xi, p.sigma_xi, p.xi0, p.xi_max, period)
    else:
        xi_next = xi
    return Sample(tau, s, f_hat, xi_used, W_next, xi_next, column_norms(W_next), frozen)
