"""Statistics of the fair comparison (THEORY.md section 13): robust central values with
95 % bootstrap confidence intervals, failure rates with Wilson intervals, and paired
probabilities of improvement (sign tests with Wilson intervals), for small samples (one
value per seed).

The central value is the interquartile mean (IQM, the mean of the middle 50 % of the
sorted values; Agarwal et al., "Deep reinforcement learning at the edge of the
statistical precipice", NeurIPS 2021): less sensitive than the mean to one bad seed, and
less noisy than the median. Intervals are percentile bootstraps over the seeds, computed
with numpy (``numpy.random.default_rng(seed)``, ``n_resamples`` resamples); the
quantiles are order statistics of the resampled values (``method="inverted_cdf"``), so
an infinite value (a run that never converged, a failure ranked last) gives an infinite
bound rather than NaN. ``tests/unit/core/test_stats.py`` checks them against
``scipy.stats.bootstrap`` and against the exact bootstrap distribution of a small sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

#: Confidence level of every interval.
CONFIDENCE = 0.95
#: Bootstrap resamples.
N_RESAMPLES = 4000


def iqm(x: npt.ArrayLike, axis: int = -1) -> float | npt.NDArray[np.float64]:
    """Interquartile mean: the mean of the values left after cutting ``floor(n / 4)``
    from each end of the sorted sample (as ``scipy.stats.trim_mean(x, 0.25)``).

    Args:
        x: values (an infinite value is sorted to its end like any other).
        axis: the axis of the sample.

    Returns:
        The IQM along ``axis`` (NaN for an empty 1-d sample).
    """
    x = np.sort(np.asarray(x, dtype=float), axis=axis)
    n = x.shape[axis]
    if n == 0:
        return math.nan
    cut = n // 4
    kept = np.take(x, np.arange(cut, n - cut), axis=axis)
    with np.errstate(invalid="ignore"):
        return np.mean(kept, axis=axis)


def bootstrap_ci(
    x: npt.ArrayLike,
    statistic: Callable[..., Any] = iqm,
    confidence: float = CONFIDENCE,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of ``statistic`` over the sample ``x``.

    Args:
        x: (n,) values, one per seed.
        statistic: a function of an array that reduces its last axis (e.g. :func:`iqm`,
            ``np.mean``).
        confidence: the interval's level.
        n_resamples: number of resamples (with replacement, n values each).
        seed: seed of the resampling.

    Returns:
        (low, high); (NaN, NaN) for an empty sample, (x0, x0) for one value.
    """
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    index = rng.integers(0, x.size, size=(n_resamples, x.size))
    values = statistic(x[index], axis=-1)
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(values, [alpha, 1.0 - alpha], method="inverted_cdf")
    return (float(low), float(high))


def wilson_interval(k: float, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of a proportion k / n (a failure rate).

    Args:
        k: successes (here: failures) counted.
        n: trials.
        confidence: the interval's level.

    Returns:
        (low, high) within [0, 1]; (NaN, NaN) for n = 0.
    """
    if n == 0:
        return (math.nan, math.nan)
    from statistics import NormalDist

    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # At k = 0 (k = n) the bound is 0 (1) exactly; the formula leaves a rounding error.
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return (low, high)


def probability_of_improvement(
    a: npt.ArrayLike, b: npt.ArrayLike, confidence: float = CONFIDENCE
) -> tuple[float, float, float]:
    """P(a < b) over paired samples (the same seeds): the share of seeds on which ``a`` is
    lower (better) than ``b``, ties counting one half, with the Wilson interval of that
    share (a paired sign test). Unlike a bootstrap over the pairs, whose interval
    collapses to [1, 1] when every pair agrees, it stays honest for a few seeds: 10 wins
    out of 10 give [0.72, 1], 2 out of 2 only [0.34, 1].

    Args:
        a: (n,) values of one controller, one per seed (a failure as ``inf``).
        b: (n,) values of the other on the same seeds.
        confidence: the interval's level.

    Returns:
        (p, low, high).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in shape: {a.shape} and {b.shape}")
    if a.size == 0:
        return (math.nan, math.nan, math.nan)
    p = float(np.mean((a < b) + 0.5 * (a == b)))
    low, high = wilson_interval(p * a.size, a.size, confidence)
    return (p, low, high)


def summarize(values: npt.ArrayLike, failures: int, seed: int = 0) -> dict[str, Any]:
    """The statistics of one metric of one controller on one scenario.

    Args:
        values: the metric of each run that finished (``inf`` allowed, e.g. never
            converged), one per seed.
        failures: the number of runs that diverged (no value).
        seed: seed of the bootstrap.

    Returns:
        A dict: ``n`` (runs), ``ok``, ``failures``, ``failure_rate`` and its Wilson
        ``failure_ci``; over the finished runs ``iqm`` with its bootstrap ``ci``,
        ``mean``, ``median`` and ``worst`` (the largest value).
    """
    x = np.asarray(values, dtype=float)
    n = int(x.size + failures)
    out = {
        "n": n,
        "ok": int(x.size),
        "failures": int(failures),
        "failure_rate": failures / n if n else math.nan,
        "failure_ci": list(wilson_interval(failures, n)),
    }
    if x.size:
        with np.errstate(invalid="ignore"):
            out.update(
                iqm=float(iqm(x)),
                ci=list(bootstrap_ci(x, seed=seed)),
                mean=float(np.mean(x)),
                median=float(np.median(x)),
                worst=float(np.max(x)),
            )
    else:
        out.update(iqm=math.nan, ci=[math.nan, math.nan], mean=math.nan, median=math.nan)
        out["worst"] = math.nan
    return out
