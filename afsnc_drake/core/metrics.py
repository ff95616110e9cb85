"""Metrics of THEORY.md section 5, computed from logged arrays by plain functions.

Every per-joint metric returns a list of n floats (or None entries where undefined).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

#: Start (s) of the "late" window of the metrics that THEORY.md section 5 takes over t >= 2 s.
LATE_START = 2.0


def rms(x: npt.ArrayLike, axis: int = 0) -> npt.NDArray[np.float64]:
    """Root mean square along ``axis``.

    Args:
        x: array of values.
        axis: the axis to average over (0: per column).
    """
    x = np.asarray(x, dtype=float)
    return np.sqrt(np.mean(x * x, axis=axis))


def rms_after(
    t: npt.ArrayLike, x: npt.ArrayLike, t0: float = LATE_START
) -> npt.NDArray[np.float64]:
    """RMS of each column of ``x`` over the samples with ``t >= t0`` (NaN, written as
    null, when no sample is that late).

    Args:
        t: (N,) sample times.
        x: (N, n) values.
        t0: start of the window (s).
    """
    x = np.asarray(x, dtype=float)
    late = x[np.asarray(t) >= t0 - 1e-12]
    if len(late) == 0:
        return np.full(x.shape[1:], np.nan)
    return rms(late)


def peak(x: npt.ArrayLike) -> np.ndarray:
    """max |x| per column.

    Args:
        x: (N, n) values.
    """
    return np.max(np.abs(np.asarray(x)), axis=0)


#: |e_i| tolerance (rad) of the convergence time t_c.
CONVERGENCE_TOL = 0.002
#: Frequency (Hz) above which torque energy counts as chattering in ``hf_fraction``.
HF_CUTOFF_HZ = 5.0


def _late(
    t: npt.ArrayLike, x: npt.ArrayLike, t0: float = LATE_START
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    t = np.asarray(t, dtype=float)
    keep = t >= t0 - 1e-12
    return t[keep], np.asarray(x, dtype=float)[keep]


def convergence_time(
    t: npt.ArrayLike, e: npt.ArrayLike, tol: float = CONVERGENCE_TOL
) -> list[float | None]:
    """``t_c`` per joint: the first logged time after which ``|e_i| <= tol`` for the rest
    of the run; None where the last sample is outside the band.

    Args:
        t: (N,) sample times.
        e: (N, n) tracking errors.
        tol: the band (rad).

    Returns:
        A list of n floats or None.
    """
    t = np.asarray(t, dtype=float)
    outside = np.abs(np.atleast_2d(np.asarray(e, dtype=float).T).T) > tol
    out: list[float | None] = []
    for column in outside.T:
        bad = np.flatnonzero(column)
        if bad.size == 0:
            out.append(float(t[0]))
        elif bad[-1] == len(t) - 1:
            out.append(None)
        else:
            out.append(float(t[bad[-1] + 1]))
    return out


def total_variation_rate(
    t: npt.ArrayLike, x: npt.ArrayLike, t0: float = LATE_START
) -> npt.NDArray[np.float64]:
    """``tv_per_s``: total variation of each column of ``x`` over ``t >= t0``, divided by
    the time span of those samples (the chattering measure of THEORY.md section 5).

    Args:
        t: (N,) sample times.
        x: (N, n) signal (the torque).
        t0: start of the window (s).

    Returns:
        An (n,) array; NaN (null in JSON) with fewer than 2 samples after t0.
    """
    tw, xw = _late(t, x, t0)
    if len(tw) < 2:
        return np.full(xw.shape[1:], np.nan)
    span = tw[-1] - tw[0]
    return np.sum(np.abs(np.diff(xw, axis=0)), axis=0) / span


def high_frequency_fraction(
    t: npt.ArrayLike, x: npt.ArrayLike, cutoff_hz: float = HF_CUTOFF_HZ, t0: float = LATE_START
) -> npt.NDArray[np.float64]:
    """``hf_fraction``: the share of the energy of ``x_i - mean(x_i)`` above ``cutoff_hz``,
    over ``t >= t0``, from the discrete Fourier transform of the (uniformly spaced)
    samples. 0 for a constant signal; NaN (null in JSON) with fewer than 2 samples
    after t0.

    Args:
        t: (N,) sample times, uniformly spaced.
        x: (N, n) signal (the torque).
        cutoff_hz: the frequency above which energy counts (Hz).
        t0: start of the window (s).
    """
    tw, xw = _late(t, x, t0)
    if len(tw) < 2:
        return np.full(xw.shape[1:], np.nan)
    dt = (tw[-1] - tw[0]) / (len(tw) - 1)
    xw = xw - xw.mean(axis=0)
    spectrum = np.abs(np.fft.rfft(xw, axis=0)) ** 2
    freqs = np.fft.rfftfreq(len(tw), dt)
    # One-sided spectrum: every bin but DC (and Nyquist, for an even count) stands for
    # two conjugate bins (Parseval).
    weight = np.full(len(freqs), 2.0)
    weight[0] = 1.0
    if len(tw) % 2 == 0:
        weight[-1] = 1.0
    energy = weight[:, None] * spectrum
    total = energy.sum(axis=0)
    high = energy[freqs > cutoff_hz].sum(axis=0)
    return np.divide(high, total, out=np.zeros_like(total), where=total > 0)


def tracking_metrics(
    t: npt.ArrayLike, q: npt.ArrayLike, qd: npt.ArrayLike, tau: npt.ArrayLike
) -> dict[str, list[float | None]]:
    """The basic metrics: ``rms``, ``rms_late`` of e = qd - q, and ``peak_tau``.

    Args:
        t: (N,) sample times.
        q: (N, n) positions.
        qd: (N, n) desired positions.
        tau: (N, n) torques.
    """
    e = np.asarray(qd) - np.asarray(q)
    return {
        "rms": rms(e).tolist(),
        "rms_late": rms_after(t, e).tolist(),
        "peak_tau": peak(tau).tolist(),
    }


def compute_metrics(
    t: npt.ArrayLike,
    q: npt.ArrayLike,
    qd: npt.ArrayLike,
    tau: npt.ArrayLike,
    f: npt.ArrayLike | None = None,
    f_hat: npt.ArrayLike | None = None,
) -> dict[str, list[float | None]]:
    """Every per-joint metric of THEORY.md section 5 from the logged arrays.

    ``rms``, ``rms_late``, ``t_c`` of e = qd - q; ``tv_per_s``, ``hf_fraction`` and
    ``peak_tau`` of tau; ``f_error_rms`` (RMS of f - f_hat over t >= 2 s) when both
    ``f`` and ``f_hat`` are given (network controllers), else a list of None.

    Args:
        t: (N,) sample times (the control instants).
        q: (N, n) positions.
        qd: (N, n) desired positions.
        tau: (N, n) torques.
        f: (N, n) true f(x) of eq. (15), or None.
        f_hat: (N, n) network estimate, or None (controllers without a network).

    Returns:
        A dict of per-joint lists.
    """
    e = np.asarray(qd) - np.asarray(q)
    out = tracking_metrics(t, q, qd, tau)
    out["t_c"] = convergence_time(t, e)
    out["tv_per_s"] = total_variation_rate(t, tau).tolist()
    out["hf_fraction"] = high_frequency_fraction(t, tau).tolist()
    if f is not None and f_hat is not None:
        out["f_error_rms"] = rms_after(t, np.asarray(f) - np.asarray(f_hat)).tolist()
    else:
        out["f_error_rms"] = [None] * e.shape[1]
    return out


def weight_norm_metrics(w_norm: npt.ArrayLike | None) -> dict[str, list[float] | None]:
    """``w_norm_final`` and ``w_norm_peak`` per joint (THEORY.md section 10): the norm of
    each joint's weights ||W_:,i||_2 at the last sample and its maximum over the run, so
    that drift and windup are visible.

    Args:
        w_norm: (N, n) logged weight norms, or None (no network: both lists of None).

    Returns:
        A dict of two per-joint lists.
    """
    if w_norm is None:
        return {"w_norm_final": None, "w_norm_peak": None}
    w = np.asarray(w_norm, dtype=float)
    return {"w_norm_final": w[-1].tolist(), "w_norm_peak": w.max(axis=0).tolist()}


#: Window (s) of the moving average of f (f of the fast surface chatters: Fig. 6).
AVERAGE_S = 0.1
#: Tolerance of the estimate's settling time, relative to the RMS of f over t >= 2 s.
F_SETTLE_REL_TOL = 0.1


def moving_average(
    x: np.ndarray, t: np.ndarray, window_s: float = AVERAGE_S
) -> npt.NDArray[np.float64]:
    """Centred moving average of a uniformly sampled signal over ``window_s`` seconds
    (shorter windows at the ends).

    Args:
        x: (N,) samples.
        t: (N,) uniformly spaced times.
        window_s: window length (s).
    """
    dt = (t[-1] - t[0]) / max(len(t) - 1, 1)
    k = max(int(round(window_s / dt)), 1)
    kernel = np.ones(k)
    return np.convolve(x, kernel, mode="same") / np.convolve(np.ones_like(x), kernel, mode="same")


def estimate_settling_time(
    t: np.ndarray,
    f: npt.ArrayLike,
    f_hat: npt.ArrayLike,
    rel_tol: float = F_SETTLE_REL_TOL,
    window_s: float | None = AVERAGE_S,
) -> list[float | None]:
    """When the network's estimate settles: per joint, the first time after which
    ``|f_i - f_hat_i|`` stays within ``rel_tol`` times the RMS of f_i over t >= 2 s for
    the rest of the run (:func:`convergence_time` with that band), f being averaged over
    ``window_s`` (:func:`moving_average`; 0 or None: the raw f).

    Args:
        t: (N,) sample times.
        f: (N, n) true f(x) of eq. (15).
        f_hat: (N, n) the estimate.
        rel_tol: the band relative to the RMS of f.
        window_s: moving-average window (s) applied to f, or 0/None.

    Returns:
        A list of n floats or None (never settles).
    """
    f = np.asarray(f, dtype=float)
    if window_s:
        f_ref = np.column_stack([moving_average(f[:, i], t, window_s) for i in range(f.shape[1])])
    else:
        f_ref = f
    tol = rel_tol * rms_after(t, f)
    err = f_ref - np.asarray(f_hat, dtype=float)
    return [convergence_time(t, err[:, [i]], tol[i])[0] for i in range(f.shape[1])]
