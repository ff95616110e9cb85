"""The numpy step of float controllers, fused: :func:`afsnc_drake.core.update.control_update`
(the reference, THEORY.md sections 4 and 10) recomputed with the same arithmetic in the
same order, without its Python layers and with few numpy calls.

It is what a float controller with ``step="numpy"`` runs, and what runs when the compiled
step (csrc/step.c) is not available. Scalar-converted controllers (AutoDiffXd) run the
reference itself. It takes what the compiled step takes: the parameter vector (the layout
of :data:`afsnc_drake.config.params.PARAM_VECTOR_FIELDS`) as one array, the inputs, and the
controller's state vector, which it updates in place. Nothing is kept between calls:
each call's temporaries are its own, and the module holds only constants.

What it saves against the reference (docs/PERFORMANCE.md, "The fused numpy step"): the
parameter view (:func:`~afsnc_drake.config.params.unpack_params`: a dataclass of 21
fields and an ``isinf`` per limit per call), the ``broadcast_to``/``where``/``repeat`` of
the general (float or AutoDiffXd) functions, the function calls, the
:class:`~afsnc_drake.core.update.Sample` record, the concatenations of the state in and
out, and most numpy calls: a ufunc call on a few values costs thousands of instructions,
a Python float operation a few dozen. The arithmetic is the reference's, so the results
are the reference's bit for bit (held to it by tests/unit/core/test_fast_step.py):

- the per-joint operations (e, s, sw, the torque, its clip, anti-windup, the dead zone,
  the xi step) in Python floats: +, -, *, /, abs, comparisons, sqrt and min/max are
  exactly rounded, the same in Python as in numpy, in the reference's order;
- what is not (``**``, ``exp``, the sums of a reduction, the BLAS products
  ``phi @ W`` and ``s @ s``) and the (b, n) weight update as the reference's numpy call
  on operands of the same values, shapes and layout.

Two identities the reference's branches rely on are used instead of the branches: the
torque is always clipped (``clip(x, -inf, inf)`` is ``x``, NaN included) and the columns
always compared with their bound (no norm exceeds inf), so that "no limit" (all inf)
needs no test.
"""

from __future__ import annotations

import math

import numpy as np

#: The number of per-joint fields at the head of the parameter vector (k1 ... inertia), then
#: the scalars in this order (PARAM_VECTOR_FIELDS; tests/unit/core/test_fast_step.py checks both).
NUM_PER_JOINT = 13
SCALAR_FIELDS = (
    "width",
    "c_span",
    "xi0",
    "gamma_xi",
    "sigma_xi",
    "xi_max",
    "switching",
    "boundary",
    "anti_windup",
    "leakage",
    "sigma_w",
)
#: The codes of the mode fields (their index in laws.SWITCHING_MODES / LEAKAGE_MODES).
SIGN, SATURATION, IMPLICIT = 0, 1, 2
LEAK_NONE, LEAK_SIGMA, LEAK_E = 0, 1, 2

_array, _power, _exp, _sqrt, _where = np.array, np.power, np.exp, np.sqrt, np.where
_outer_sub, _outer_mul, _add_reduce = np.subtract.outer, np.multiply.outer, np.add.reduce


def step(
    period: float,
    params: np.ndarray,
    x_input: np.ndarray,
    state: np.ndarray,
    *,
    fast: bool,
    network: bool,
    adaptive: bool,
) -> None:
    """One sample of a float controller, in place on its state vector: the values of
    :func:`~afsnc_drake.core.update.control_update` on the same inputs.

    Args:
        period: the control period T.
        params: the parameter vector (float64; n per-joint values of each of the
            :data:`NUM_PER_JOINT` per-joint fields, then the scalars of :data:`SCALAR_FIELDS`).
        x_input: ``[q, v, qd, vd, qd_ddot]`` (5 n floats): the measured and the desired
            state and the desired acceleration (zeros when not connected), which is also
            the network input of eq. (16).
        state: the controller's state vector ``[tau, s, f_hat, xi_used, w_norm, W (b n,
            row-major), xi]`` (float64, writable): W_k and xi_k are read from it and
            sample k's outputs, W_(k+1) and xi_(k+1) written into it.
        fast: the fast surface of eq. (6) (else the linear one).
        network: whether the controller has the RBF network.
        adaptive: whether it uses (and adapts) xi.
    """
    n = x_input.shape[0] // 5
    P = params.tolist()
    k1, k2, lam, phi1, phi2 = (P[i * n : (i + 1) * n] for i in range(5))
    dead_zone, limit, w_max = (P[i * n : (i + 1) * n] for i in range(7, 10))
    inertia = P[12 * n : 13 * n]
    (
        width,
        c_span,
        xi0,
        gamma_xi,
        sigma_xi,
        xi_max,
        switching,
        boundary,
        anti_windup,
        leakage,
        sigma_w,
    ) = P[NUM_PER_JOINT * n :]
    X = x_input.tolist()
    xi = state[-1].item()
    xi_used = xi if adaptive else 0.0
    # surfaces.fast_surface / linear_surface; e = qd - q, edot = vd - v
    e = [X[2 * n + i] - X[i] for i in range(n)]
    edot = [X[3 * n + i] - X[n + i] for i in range(n)]
    if fast:
        # sig(e)^r = |e|^r sgn(e); the power by numpy (its pow, not the C library's)
        pw = _power(_array([abs(x) for x in e]), params[5 * n : 6 * n]).tolist()
        s = [edot[i] + phi1[i] * e[i] + phi2[i] * (pw[i] * _sgn(e[i])) for i in range(n)]
    else:
        s = [edot[i] + lam[i] * e[i] for i in range(n)]
    # laws.switching (np.clip(x, -1, 1) is min(max(x, -1), 1), NaN propagated alike)
    mode = round(switching)
    if mode == SATURATION:
        sw = [min(max(x / boundary, -1.0), 1.0) for x in s]
    elif mode == SIGN:
        sw = [_sgn(x) for x in s]
    elif mode == IMPLICIT:
        # laws.implicit_switching: proj((m / T - (K1 + xi)) s / K2)
        sw = [
            min(max((inertia[i] / period - (k1[i] + xi_used)) * s[i] / k2[i], -1.0), 1.0)
            for i in range(n)
        ]
    else:
        raise ValueError(
            f"switching code must be {SIGN}, {SATURATION} or {IMPLICIT}, got {switching}"
        )
    b = (state.shape[0] - 4 * n - 2) // n
    W = state[4 * n + 1 : -1].reshape(b, n)
    if network:
        # rbf.center_levels (j * step - c_span as numpy's linspace, the last c_span)
        if b == 1:
            levels = [0.0]
        else:
            spacing = (c_span - (-c_span)) / (b - 1)
            levels = [j * spacing + (-c_span) for j in range(b - 1)] + [c_span]
        # rbf.rbf_features: (mu_j - x)^2 is (x - mu_j)^2, -S / D is S / -D, bit for bit
        d = _outer_sub(levels, x_input)
        phi = _exp(_add_reduce(d * d, axis=1) / -(2.0 * width * width))
        f_hat = (phi @ W).tolist()
    else:
        f_hat = [0.0] * n
    # laws.sliding_torque, clip_torque, windup_frozen
    gain = [k + xi_used for k in k1]
    tau_raw = [f_hat[i] + gain[i] * s[i] + k2[i] * sw[i] for i in range(n)]
    tau = [min(max(tau_raw[i], -limit[i]), limit[i]) for i in range(n)]
    if anti_windup != 0.0:
        frozen = [abs(tau_raw[i]) > limit[i] and s[i] * tau_raw[i] > 0 for i in range(n)]
        any_frozen = any(frozen)
    else:
        frozen, any_frozen = [False] * n, False
    s_arr = _array(s)
    if network:
        # laws.leakage_rate, adapting_joints; rbf.adapt_weights, project_columns
        code = round(leakage)
        if code == LEAK_NONE:
            rho = 0.0
        elif code == LEAK_SIGMA:
            rho = sigma_w
        elif code == LEAK_E:
            rho = sigma_w * math.sqrt(s_arr @ s_arr)
        else:
            raise ValueError(f"leakage code must be 0, 1 or 2, got {leakage}")
        adapting = [abs(s[i]) > dead_zone[i] and not frozen[i] for i in range(n)]
        new = W + period * ((_outer_mul(phi, s_arr) - rho * W) * params[6 * n : 7 * n])
        if not all(adapting):
            new = _where(adapting, new, W)
        norms = _sqrt(_add_reduce(new * new, axis=0)).tolist()
        over = [norms[i] > w_max[i] for i in range(n)]
        if any(over):
            scale = [w_max[i] / norms[i] if over[i] else 1.0 for i in range(n)]
            new = new * _array(scale)
            norms = _sqrt(_add_reduce(new * new, axis=0)).tolist()
        W[...] = new
    else:
        norms = _sqrt(_add_reduce(W * W, axis=0)).tolist()
    # laws.xi_update, unchanged while a joint is frozen
    if adaptive and not any_frozen:
        xi_next = xi + period * (gamma_xi * (s_arr @ s_arr).item() - sigma_xi * (xi - xi0))
        xi_next = min(max(xi_next, 0.0), xi_max)
    else:
        xi_next = xi
    state[: 4 * n + 1] = tau + s + f_hat + [xi_used] + norms
    state[-1] = xi_next


def _sgn(x: float) -> float:
    """np.sign of one float: 1, -1, 0 (+0.0 for either zero) or NaN."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x
