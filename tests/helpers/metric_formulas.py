"""The metrics of THEORY.md section 5 written out again from the text, for tests only
(no code shared with afsnc_drake.core.metrics): per joint, from samples at the control
instants; the late window is t >= 2 s."""

import numpy as np

LATE = 2.0
TOL = 0.002
CUTOFF_HZ = 5.0


def late_rows(t):
    """Rows of the samples at t >= 2 s (a time within 1e-9 s below 2 s is 2 s)."""
    return np.flatnonzero(np.asarray(t) > LATE - 1e-9)


def rms(x):
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=0))


def convergence_time(t, e):
    """First logged time after which |e_i| <= 0.002 for the rest of the run, else None."""
    out = []
    for j in range(e.shape[1]):
        if abs(e[-1, j]) > TOL:
            out.append(None)
            continue
        k = len(t) - 1
        while k > 0 and abs(e[k - 1, j]) <= TOL:
            k -= 1
        out.append(float(t[k]))
    return out


def tv_per_s(t, tau):
    rows = late_rows(t)
    x = tau[rows]
    return np.abs(x[1:] - x[:-1]).sum(axis=0) / (t[rows[-1]] - t[rows[0]])


def hf_fraction(t, tau, dt):
    """Share of the energy of tau - mean above 5 Hz: two-sided DFT sums by Parseval."""
    x = tau[late_rows(t)]
    n = len(x)
    k = np.arange(n)
    dft = np.exp(-2j * np.pi * np.outer(k, k) / n)
    power = np.abs(dft @ (x - x.mean(axis=0))) ** 2
    freq = np.where(k <= n // 2, k, k - n) / (n * dt)
    return power[np.abs(freq) > CUTOFF_HZ].sum(axis=0) / power.sum(axis=0)
