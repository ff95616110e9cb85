"""A test-only, independent implementation of docs/THEORY.md for the paper's 2-link arm.

Written from the spec's text alone, in plain numpy, without importing any of
afsnc_drake's math: the appendix formulas for D(q), C(q, q_dot), g(q); the reference of
section 2; the sinusoidal disturbance of section 3; the four control laws, the RBF
network and the sampled updates of section 4; fixed-step RK4 between the control
samples with the torque held (the disturbance varies inside the interval).
"""

import numpy as np

GRAVITY = 9.8
LENGTHS = (1.0, 1.0)


def dynamics_terms(q, qdot, m1, m2, gravity=GRAVITY):
    """Appendix: D(q), C(q, q_dot) (the matrix) and g(q) of the 2-link arm."""
    l1, l2 = LENGTHS
    cos2, sin2 = np.cos(q[1]), np.sin(q[1])
    d11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * cos2
    d12 = m2 * l2**2 + m2 * l1 * l2 * cos2
    D = np.array([[d11, d12], [d12, m2 * l2**2]])
    h = m2 * l1 * l2 * sin2
    C = np.array([[-qdot[1] * h, -(qdot[0] + qdot[1]) * h], [qdot[0] * h, 0.0]])
    g = np.array(
        [
            (m1 + m2) * gravity * l1 * np.cos(q[0]) + m2 * gravity * l2 * np.cos(q[0] + q[1]),
            m2 * gravity * l2 * np.cos(q[0] + q[1]),
        ]
    )
    return D, C, g


class Spec:
    """The scenario's numbers, with the paper defaults of THEORY.md sections 2-5."""

    def __init__(
        self,
        kind,
        duration=3.0,
        period=0.005,
        masses=(1.0, 1.0),
        q0=(0.09, -0.09),
        v0=(0.0, 0.0),
        ref_amp=(0.1, 0.1),
        ref_freq=(0.5, 0.5),
        ref_phase=(np.pi / 2, 0.0),
        ref_offset=(0.0, 0.0),
        dist_offset=(0.5, 0.5),
        dist_amp=(0.4, 0.4),
        dist_freq=(1.0, 1.0),
        dist_phase=(0.0, np.pi / 2),
        gravity=GRAVITY,
        fv=(0.0, 0.0),
        fc=(0.0, 0.0),
        **gains,
    ):
        self.kind = kind
        self.duration, self.period = duration, period
        self.masses = masses
        self.q0, self.v0 = np.array(q0, float), np.array(v0, float)
        self.ref = [np.array(x, float) for x in (ref_amp, ref_freq, ref_phase, ref_offset)]
        self.dist = [np.array(x, float) for x in (dist_offset, dist_amp, dist_freq, dist_phase)]
        self.gravity = gravity
        self.fv, self.fc = np.array(fv, float), np.array(fc, float)
        self.k1 = 15.0
        self.k2 = 35.0 if kind == "smc" else 1.0
        self.lam, self.phi1, self.phi2, self.r = 20.0, 20.0, 3.0, 0.6
        self.q_gain, self.b, self.width, self.c_span = 20.0, 12, np.sqrt(2.0), 1.5
        self.xi0, self.gamma_xi, self.sigma_xi, self.xi_max = 10.0, 0.0, 0.0, 100.0
        self.switching, self.boundary = "sign", 0.05
        for name, value in gains.items():
            if not hasattr(self, name):
                raise AttributeError(name)
            setattr(self, name, value)


def reference(spec, t):
    amp, freq, phase, offset = spec.ref
    arg = freq * t + phase
    return (offset + amp * np.sin(arg), amp * freq * np.cos(arg), -amp * freq**2 * np.sin(arg))


def disturbance(spec, t):
    offset, amp, freq, phase = spec.dist
    return offset + amp * np.sin(freq * t + phase)


def switching(spec, s):
    if spec.switching == "sign":
        return np.sign(s)
    return np.clip(s / spec.boundary, -1.0, 1.0)


def sample_terms(spec, levels, W, t, q, qdot):
    """One sample's e, e_dot, the surface s, the RBF features (None for SMC) and f_hat."""
    qd, vd, ad = reference(spec, t)
    e, edot = qd - q, vd - qdot
    if spec.kind == "afsnc":
        s = edot + spec.phi1 * e + spec.phi2 * np.abs(e) ** spec.r * np.sign(e)
    else:
        s = edot + spec.lam * e
    if spec.kind == "smc":
        return e, edot, s, None, np.zeros(q.size)
    x = np.concatenate([q, qdot, qd, vd, ad])
    phi = np.array([np.exp(-np.sum((x - c) ** 2) / (2 * spec.width**2)) for c in levels])
    return e, edot, s, phi, W.T @ phi


def hold_period(spec, t, q, qdot, tau, substeps):
    """The plant over [t, t + T) with tau held: classical RK4 in ``substeps`` steps."""
    n = q.size
    m1, m2 = spec.masses

    def rhs(ti, yi):
        D, C, g = dynamics_terms(yi[:n], yi[n:], m1, m2, spec.gravity)
        friction = spec.fv * yi[n:] + spec.fc * np.sign(yi[n:])
        acc = np.linalg.solve(D, tau - C @ yi[n:] - g - disturbance(spec, ti) - friction)
        return np.concatenate([yi[n:], acc])

    h = spec.period / substeps
    y = np.concatenate([q, qdot])
    for j in range(substeps):
        tj = t + j * h
        k1 = rhs(tj, y)
        k2 = rhs(tj + h / 2, y + h / 2 * k1)
        k3 = rhs(tj + h / 2, y + h / 2 * k2)
        k4 = rhs(tj + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y[:n], y[n:]


def simulate_spec(spec, substeps=10):
    """Runs the spec's sampled-data loop; returns (t_k, e_k = qd - q at t_k)."""
    T = spec.period
    N = int(round(spec.duration / T))
    n = 2
    levels = np.linspace(-spec.c_span, spec.c_span, spec.b)
    W = np.zeros((spec.b, n))
    xi = spec.xi0
    uses_net = spec.kind != "smc"
    uses_xi = spec.kind in ("nnsmac", "afsnc")
    q, qdot = spec.q0.copy(), spec.v0.copy()
    times, errors = [], []
    for k in range(N + 1):
        t = k * T
        e, _, s, phi, f_hat = sample_terms(spec, levels, W, t, q, qdot)
        times.append(t)
        errors.append(e)
        xi_used = xi if uses_xi else 0.0
        tau = f_hat + (spec.k1 + xi_used) * s + spec.k2 * switching(spec, s)
        if uses_net:
            W = W + T * np.outer(phi, spec.q_gain * s)
        if uses_xi:
            xi = min(
                max(xi + T * (spec.gamma_xi * s @ s - spec.sigma_xi * (xi - spec.xi0)), 0.0),
                spec.xi_max,
            )
        if k == N:
            break
        q, qdot = hold_period(spec, t, q, qdot, tau, substeps)
    return np.array(times), np.array(errors)


def spec_rms(spec):
    """Per-joint RMS of e over all control samples."""
    _, e = simulate_spec(spec)
    return np.sqrt(np.mean(e**2, axis=0))
