"""The numpy step of float controllers, fused: :func:`afsnc_drake.core.update.control_update`
(the reference, THEORY.md sections 4 and 10) recomputed with the same numpy operations in
the same order on the same shapes, without its Python layers.

It is what a float controller with ``step="numpy"`` runs, and what runs when the compiled
step (csrc/step.c) is not available. Scalar-converted controllers (AutoDiffXd) run the
reference itself. It takes what the compiled step takes: the parameter vector (the layout
of :data:`afsnc_drake.config.params.PARAM_VECTOR_FIELDS`) as one array, the inputs, and the
controller's state vector, which it updates in place. Nothing is kept between calls:
each call's temporaries are its own, and the module holds only constants.

What it saves against the reference (docs/PERFORMANCE.md, "The fused numpy step"): the
parameter view (:func:`~afsnc_drake.config.params.unpack_params`: a dataclass of 21
fields and an ``isinf`` per limit per call), the ``broadcast_to``/``where``/``repeat`` of
the general (float or AutoDiffXd) functions, the function calls and the
:class:`~afsnc_drake.core.update.Sample` record, and the concatenations of the state in
and out. The arithmetic is the reference's: every elementwise operation, ``**``,
``exp``, reduction and product is the same numpy call on operands of the same values,
shapes and layout, so the results are the reference's bit for bit (held to it by
tests/test_fast_step.py; only the sign of a zero could differ, where a skipped no-op
would have turned -0.0 into +0.0, and none is skipped).

Two identities the reference's branches rely on are used instead of the branches: the
torque is always clipped (``clip(x, -inf, inf)`` is ``x``, NaN included) and the columns
always compared with their bound (no norm exceeds inf), so that "no limit" (all inf)
needs no test.
"""

from __future__ import annotations

import numpy as np

#: The number of per-joint fields at the head of the parameter vector (k1 ... w_max), then
#: the scalars in this order (PARAM_VECTOR_FIELDS; tests/test_fast_step.py checks both).
NUM_PER_JOINT = 10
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
SIGN, SATURATION = 0, 1
LEAK_NONE, LEAK_SIGMA, LEAK_E = 0, 1, 2

_abs, _sign, _exp, _sqrt = np.abs, np.sign, np.exp, np.sqrt
_maximum, _minimum, _where = np.maximum, np.minimum, np.where
_outer_sub, _outer_mul, _add_reduce = np.subtract.outer, np.multiply.outer, np.add.reduce
_concatenate = np.concatenate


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
        params: the parameter vector (float64; n per-joint values of each of the ten
            per-joint fields, then the scalars of :data:`SCALAR_FIELDS`).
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
    (k1, k2, lam, phi1, phi2, r, q_gain, dead_zone, limit, w_max) = params[
        : NUM_PER_JOINT * n
    ].reshape(NUM_PER_JOINT, n)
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
    ) = params[NUM_PER_JOINT * n :].tolist()
    q, v, qd, vd = x_input[:n], x_input[n : 2 * n], x_input[2 * n : 3 * n], x_input[3 * n : 4 * n]
    xi = state[-1]
    e = qd - q
    edot = vd - v
    # surfaces.fast_surface / linear_surface (sig(e)^r = |e|^r sgn(e))
    if fast:
        s = edot + phi1 * e + phi2 * (_abs(e) ** r * _sign(e))
    else:
        s = edot + lam * e
    # laws.switching (np.clip(x, -1, 1) is min(max(x, -1), 1), NaN propagated alike)
    mode = round(switching)
    if mode == SATURATION:
        sw = _minimum(_maximum(s / boundary, -1.0), 1.0)
    elif mode == SIGN:
        sw = _sign(s)
    else:
        raise ValueError(f"switching code must be {SIGN} or {SATURATION}, got {switching}")
    xi_used = xi if adaptive else 0.0
    b = (state.shape[0] - 4 * n - 2) // n
    W = state[4 * n + 1 : 4 * n + 1 + b * n].reshape(b, n)
    if network:
        # rbf.center_levels (j * step - c_span as numpy's linspace, the last c_span)
        if b == 1:
            levels = [0.0]
        else:
            spacing = (c_span - (-c_span)) / (b - 1)
            levels = [j * spacing + (-c_span) for j in range(b - 1)] + [c_span]
        # rbf.rbf_features: (mu_j - x)^2 is (x - mu_j)^2 bit for bit
        d = _outer_sub(levels, x_input)
        phi = _exp(-_add_reduce(d * d, axis=1) / (2.0 * width * width))
        f_hat = phi @ W
    else:
        f_hat = np.zeros(n)
    # laws.sliding_torque, clip_torque, windup_frozen
    tau_raw = f_hat + (k1 + xi_used) * s + k2 * sw
    tau = _minimum(_maximum(tau_raw, -limit), limit)
    if anti_windup != 0.0:
        frozen = (_abs(tau_raw) > limit) & (s * tau_raw > 0)
        any_frozen = any(frozen.tolist())
    else:
        frozen, any_frozen = None, False
    if network:
        # laws.leakage_rate, adapting_joints; rbf.adapt_weights, project_columns
        code = round(leakage)
        if code == LEAK_NONE:
            rho = 0.0
        elif code == LEAK_SIGMA:
            rho = sigma_w
        elif code == LEAK_E:
            rho = sigma_w * _sqrt(s @ s)
        else:
            raise ValueError(f"leakage code must be 0, 1 or 2, got {leakage}")
        new = W + period * ((_outer_mul(phi, s) - rho * W) * q_gain)
        adapting = _abs(s) > dead_zone
        if frozen is not None:
            adapting &= ~frozen
        if not all(adapting.tolist()):
            new = _where(adapting, new, W)
        norms = _sqrt(_add_reduce(new * new, axis=0))
        over = norms > w_max
        if any(over.tolist()):
            new = new * _where(over, w_max / _where(over, norms, 1.0), 1.0)
            norms = _sqrt(_add_reduce(new * new, axis=0))
    else:
        new = W
        norms = _sqrt(_add_reduce(W * W, axis=0))
    # laws.xi_update, unchanged while a joint is frozen
    if adaptive and not any_frozen:
        xi_next = xi + period * (gamma_xi * (s @ s) - sigma_xi * (xi - xi0))
        xi_next = min(max(xi_next, 0.0), xi_max)
    else:
        xi_next = xi
    state[:] = _concatenate((tau, s, f_hat, (xi_used,), norms, new.ravel(), (xi_next,)))
