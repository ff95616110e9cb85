"""The statistics of the fair comparison against independent computations: the IQM by
hand and against scipy, the bootstrap interval against scipy.stats.bootstrap, normal
theory and the exact bootstrap distribution of a small sample, the Wilson interval against
published values."""

import itertools
import math

import numpy as np
import pytest
import scipy.stats

from afsnc_drake.core.stats import (
    bootstrap_ci,
    iqm,
    probability_of_improvement,
    summarize,
    wilson_interval,
)


def test_iqm_by_hand():
    assert iqm([8, 1, 7, 2, 6, 3, 5, 4]) == pytest.approx((3 + 4 + 5 + 6) / 4)
    assert iqm([5, 1, 4, 2, 3]) == pytest.approx((2 + 3 + 4) / 3)  # floor(5 / 4) = 1 cut
    assert iqm([3.0, 1.0, 2.0]) == pytest.approx(2.0)  # nothing cut below 4 values
    assert iqm([1.0, 2.0, 3.0, math.inf]) == pytest.approx(2.5)  # one inf is trimmed


@pytest.mark.parametrize("n", [4, 7, 10, 23])
def test_iqm_equals_scipy_trim_mean(n):
    x = np.random.default_rng(n).lognormal(size=n)
    assert iqm(x) == pytest.approx(scipy.stats.trim_mean(x, 0.25), rel=1e-12)


def test_bootstrap_of_the_mean_agrees_with_scipy_and_normal_theory():
    x = np.random.default_rng(1).normal(3.0, 2.0, size=60)
    low, high = bootstrap_ci(x, statistic=np.mean, n_resamples=20000)
    ref = scipy.stats.bootstrap(
        (x,), np.mean, method="percentile", n_resamples=20000, random_state=5
    ).confidence_interval
    se = x.std(ddof=1) / math.sqrt(x.size)
    # Two Monte Carlo estimates of a 2.5 % quantile differ by ~0.03 se (1 sd) here.
    assert low == pytest.approx(ref.low, abs=0.1 * se)
    assert high == pytest.approx(ref.high, abs=0.1 * se)
    # Normal theory: mean +- 1.96 se, to within the bootstrap's small-sample difference.
    assert low == pytest.approx(x.mean() - 1.96 * se, abs=0.15 * se)
    assert high == pytest.approx(x.mean() + 1.96 * se, abs=0.15 * se)


def test_bootstrap_equals_the_exact_bootstrap_of_a_small_sample():
    x = np.array([0.0, 1.0, 3.0, 10.0])
    # The exact bootstrap distribution: all 4^4 resamples, equally likely.
    means = np.sort([np.mean(c) for c in itertools.product(x, repeat=4)])
    cdf = np.arange(1, means.size + 1) / means.size
    exact_low = means[np.searchsorted(cdf, 0.025 - 1e-12)]
    exact_high = means[np.searchsorted(cdf, 0.975 - 1e-12)]
    assert (exact_low, exact_high) == (0.5, 7.75)
    assert bootstrap_ci(x, statistic=np.mean, n_resamples=20000) == (exact_low, exact_high)


def test_bootstrap_with_infinite_values_gives_an_infinite_bound_not_nan():
    low, high = bootstrap_ci([1.0, 2.0, math.inf, math.inf, 3.0])
    assert math.isfinite(low) and high == math.inf


def test_wilson_interval_published_values():
    # Wilson (1927) / Newcombe (1998), 95 %: 0/10 -> [0, 0.2775]; 5/10 -> [0.2366, 0.7634].
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and high == pytest.approx(0.2775, abs=5e-5)
    low, high = wilson_interval(5, 10)
    assert (low, high) == pytest.approx((0.2366, 0.7634), abs=5e-5)
    assert wilson_interval(10, 10)[1] == 1.0


def test_probability_of_improvement_counts_ties_half_and_failures_last():
    p, low, high = probability_of_improvement([1.0, 2.0, 3.0], [2.0, 2.0, math.inf])
    assert p == pytest.approx(2.5 / 3)
    assert (low, high) == wilson_interval(2.5, 3)
    # Ten wins of ten: the Wilson interval [z^2 ... ]: n / (n + z^2) = 10 / 13.84 = 0.7225.
    p, low, high = probability_of_improvement([1.0] * 10, [2.0] * 10)
    assert p == 1.0 and high == 1.0 and low == pytest.approx(10 / (10 + 1.959964**2), abs=1e-6)


def test_summarize_counts_failures_and_the_worst_case():
    s = summarize([0.1, 0.3, 0.2, 0.4], failures=1)
    assert (s["n"], s["ok"], s["failures"]) == (5, 4, 1)
    assert s["failure_rate"] == pytest.approx(0.2)
    assert s["worst"] == 0.4 and s["iqm"] == pytest.approx(0.25)
    assert s["ci"][0] <= s["iqm"] <= s["ci"][1]
    empty = summarize([], failures=3)
    assert empty["failure_rate"] == 1.0 and math.isnan(empty["iqm"])


def test_estimate_settling_time_of_an_exponential_approach():
    from afsnc_drake.core.metrics import estimate_settling_time

    t = np.arange(0.0, 6.0 + 1e-9, 0.005)
    f = np.column_stack([np.full_like(t, 2.0), np.full_like(t, -1.0)])
    f_hat = f * (1.0 - np.exp(-t))[:, None] * np.array([1.0, 0.0])  # joint 2 never learns
    # |f - f_hat| = 2 exp(-t) <= 0.1 * 2 from t = ln 10 on; the first sample after it:
    expected = t[np.argmax(t > math.log(10.0))]
    for window in (None, 0.1):  # f is constant: its moving average is f
        t1, t2 = estimate_settling_time(t, f, f_hat, window_s=window)
        assert t1 == pytest.approx(expected) and t2 is None
