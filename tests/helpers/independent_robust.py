"""A test-only, independent implementation of docs/THEORY.md section 10 (torque limit,
anti-windup, leakage, projection, dead zone) for the paper's 2-link arm.

Written from the section's text alone, in plain numpy and without importing any of
afsnc_drake's math: the sampled update of section 4.9 with the five steps of section 10
written out inline, the actuator's saturation at the same limit, and fixed-step RK4
between the samples with the torque held. The arm, the reference and the disturbance are
those of :mod:`independent_spec` (also written from the spec alone).
"""

import numpy as np

from helpers.independent_spec import Spec, hold_period, sample_terms


class RobustSpec(Spec):
    """:class:`independent_spec.Spec` plus the fields of section 10 (defaults: all off).

    Attributes:
        torque_limit: per-joint |tau| limit of the controller and of the actuator, or None.
        anti_windup: freeze adaptation while saturated in the direction of s.
        leakage: ``none``, ``sigma`` or ``e``.
        sigma_w: the leakage coefficient.
        w_max: per-joint column-norm bound, or None.
        dead_zone: per-joint dead-zone width.
    """

    def __init__(self, kind, **fields):
        robust = {
            "torque_limit": None,
            "anti_windup": False,
            "leakage": "none",
            "sigma_w": 0.0,
            "w_max": None,
            "dead_zone": 0.0,
        }
        for name in list(fields):
            if name in robust:
                robust[name] = fields.pop(name)
        super().__init__(kind, **fields)
        for name, value in robust.items():
            setattr(self, name, value)


def simulate_robust(spec, substeps=10):
    """Runs the sampled-data loop of ``spec`` with the updates of section 10.

    Args:
        spec: a :class:`RobustSpec`.
        substeps: RK4 steps per control period.

    Returns:
        A dict of per-sample arrays: ``t`` (N+1), ``e`` (qd - q), ``tau`` (the clipped
        output), ``w_norm`` (column norms after the sample's update), ``frozen``
        (booleans), each (N+1, 2) but ``t``.
    """
    T = spec.period
    N = int(round(spec.duration / T))
    n = 2
    levels = np.linspace(-spec.c_span, spec.c_span, spec.b)
    W = np.zeros((spec.b, n))
    xi = spec.xi0
    uses_net = spec.kind != "smc"
    uses_xi = spec.kind in ("nnsmac", "afsnc")
    limit = None if spec.torque_limit is None else np.asarray(spec.torque_limit, float)
    dead = np.broadcast_to(np.asarray(spec.dead_zone, float), (n,))
    w_max = None if spec.w_max is None else np.broadcast_to(np.asarray(spec.w_max, float), (n,))
    q, qdot = spec.q0.copy(), spec.v0.copy()
    out = {"t": [], "e": [], "tau": [], "w_norm": [], "frozen": []}
    for k in range(N + 1):
        t = k * T
        e, _, s, phi, f_hat = sample_terms(spec, levels, W, t, q, qdot)
        xi_k = xi if uses_xi else 0.0
        tau_raw = f_hat + (spec.k1 + xi_k) * s + spec.k2 * np.sign(s)
        # 1. the controller's own limit
        tau = tau_raw.copy() if limit is None else np.minimum(np.maximum(tau_raw, -limit), limit)
        # 2. saturated in the direction of s
        frozen = np.zeros(n, dtype=bool)
        if spec.anti_windup:
            for i in range(n):
                frozen[i] = abs(tau_raw[i]) > limit[i] and s[i] * tau_raw[i] > 0
        # 3. leakage, dead zone, the update of the joints that adapt
        if uses_net:
            rho = {"none": 0.0, "sigma": spec.sigma_w, "e": spec.sigma_w * np.linalg.norm(s)}[
                spec.leakage
            ]
            W_new = W.copy()
            for i in range(n):
                if not frozen[i] and abs(s[i]) > dead[i]:
                    W_new[:, i] = W[:, i] + T * spec.q_gain * (phi * s[i] - rho * W[:, i])
            # 4. projection of each column onto its ball
            if w_max is not None:
                for i in range(n):
                    norm = np.linalg.norm(W_new[:, i])
                    if norm > w_max[i]:
                        W_new[:, i] *= w_max[i] / norm
            W = W_new
        # 5. xi, held while any joint is frozen
        if uses_xi and not frozen.any():
            xi = min(
                max(xi + T * (spec.gamma_xi * s @ s - spec.sigma_xi * (xi - spec.xi0)), 0.0),
                spec.xi_max,
            )
        for name, value in (
            ("t", t),
            ("e", e),
            ("tau", tau),
            ("w_norm", np.linalg.norm(W, axis=0)),
            ("frozen", frozen),
        ):
            out[name].append(value)
        if k == N:
            break
        # The actuator saturates at the same limit: clip(tau) = tau.
        q, qdot = hold_period(spec, t, q, qdot, tau, substeps)
    return {name: np.array(values) for name, values in out.items()}


def robust_rms(spec):
    """Per-joint RMS of e over all control samples of :func:`simulate_robust`."""
    e = simulate_robust(spec)["e"]
    return np.sqrt(np.mean(e**2, axis=0))
