"""Metrics of THEORY.md section 5 on synthetic signals whose answers are known by hand."""

import numpy as np
import pytest

from afsnc_drake.core.metrics import (
    compute_metrics,
    convergence_time,
    high_frequency_fraction,
    rms,
    rms_after,
    total_variation_rate,
)

T = 0.005


def _time(duration=10.0):
    return np.arange(int(round(duration / T)) + 1) * T


@pytest.mark.parametrize("amplitude", [0.1, 2.0])
def test_rms_of_sine_over_whole_periods_is_amplitude_over_sqrt2(amplitude):
    t = np.arange(2000) * T  # 10 s = 10 periods of a 1 Hz sine
    x = amplitude * np.sin(2 * np.pi * t)
    assert rms(x[:, None])[0] == pytest.approx(amplitude / np.sqrt(2), rel=1e-12)


def test_rms_after_ignores_samples_before_two_seconds():
    t = _time(4.0)
    x = np.where(t < 2.0, 100.0, 0.3)[:, None]
    assert rms_after(t, x)[0] == pytest.approx(0.3, rel=1e-12)


def test_total_variation_of_square_wave():
    # A +-1 square wave of 1 Hz switches twice a second, each switch a jump of 2:
    # total variation 4 per second.
    t = _time(12.0)
    x = np.sign(np.sin(2 * np.pi * (t + T / 2)))[:, None]
    assert total_variation_rate(t, x)[0] == pytest.approx(4.0, rel=0.01)


def test_total_variation_of_ramp_is_its_slope():
    t = _time(6.0)
    x = np.column_stack([3.0 * t, -0.5 * t])
    np.testing.assert_allclose(total_variation_rate(t, x), [3.0, 0.5], rtol=1e-9)


@pytest.mark.parametrize("freq_hz, expected", [(10.0, 1.0), (1.0, 0.0), (3.0, 0.0)])
def test_high_frequency_share_of_a_pure_tone(freq_hz, expected):
    t = _time(12.0)[:-1]  # 2000 samples from t = 2 s: whole periods, no leakage
    x = (5.0 + np.sin(2 * np.pi * freq_hz * t))[:, None]  # the mean does not count
    assert high_frequency_fraction(t, x)[0] == pytest.approx(expected, abs=1e-9)


def test_high_frequency_share_of_two_tones_is_their_energy_ratio():
    # Energy of a sin(w t) is a^2 / 2: a 10 Hz tone of amplitude 1 beside a 1 Hz tone of
    # amplitude 2 holds 1 / (1 + 4) of the energy.
    t = _time(12.0)[:-1]
    x = (2.0 * np.sin(2 * np.pi * t) + np.sin(2 * np.pi * 10 * t))[:, None]
    assert high_frequency_fraction(t, x)[0] == pytest.approx(0.2, abs=1e-9)


def test_high_frequency_share_of_constant_is_zero():
    t = _time(4.0)
    assert high_frequency_fraction(t, np.full((len(t), 1), 7.0))[0] == 0.0


def test_convergence_time_of_decaying_exponential():
    # |e| = 0.1 exp(-t) enters the 0.002 band at t = ln(50) = 3.912 s; the first logged
    # time inside is the next multiple of T.
    t = _time(10.0)
    e = 0.1 * np.exp(-t)[:, None]
    expected = np.ceil(np.log(50.0) / T) * T
    assert convergence_time(t, e)[0] == pytest.approx(expected, abs=1e-9)


def test_convergence_time_is_after_the_last_excursion():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    e = np.array([0.5, 0.001, 0.003, -0.001, 0.0015, 0.0])[:, None]
    assert convergence_time(t, e) == [3.0]


def test_convergence_time_is_none_when_the_last_sample_is_outside():
    t = np.array([0.0, 1.0, 2.0])
    e = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, -0.01]])
    assert convergence_time(t, e) == [0.0, None]


def test_compute_metrics_has_every_per_joint_key_of_spec_section_5():
    t = _time(3.0)
    q = np.column_stack([np.zeros_like(t), 0.01 * np.ones_like(t)])
    qd = np.zeros_like(q)
    m = compute_metrics(t, q, qd, tau=np.ones_like(q), f=np.ones_like(q), f_hat=np.zeros_like(q))
    assert set(m) == {
        "rms",
        "rms_late",
        "t_c",
        "tv_per_s",
        "hf_fraction",
        "peak_tau",
        "f_error_rms",
    }
    assert all(len(v) == 2 for v in m.values())
    assert m["rms"] == pytest.approx([0.0, 0.01])
    assert m["f_error_rms"] == pytest.approx([1.0, 1.0])
    assert m["t_c"] == [0.0, None]


def test_compute_metrics_without_network_has_no_f_error():
    t = _time(3.0)
    z = np.zeros((len(t), 2))
    assert compute_metrics(t, z, z, z)["f_error_rms"] == [None, None]


# --- edge cases: a window that starts one sample early or late gives another answer ------

#: Samples k = 0..600 of a 3 s run at T = 5 ms; k = 400 is t = 2 s, the first late sample.
K2S = 400


def _boundary_signal(at_2s=10.0, before=7.0):
    """(t, x): x is 0 except ``before`` at k = 399 (t = 1.995 s) and ``at_2s`` at
    k = 400 (t = 2 s), on two columns (the second one scaled by -2)."""
    t = _time(3.0)
    x = np.zeros(len(t))
    x[K2S - 1], x[K2S] = before, at_2s
    return t, np.column_stack([x, -2.0 * x])


@pytest.mark.parametrize("t_2s", [2.0, np.nextafter(2.0, 0.0)], ids=["exact", "rounded_below"])
def test_rms_late_counts_the_sample_at_two_seconds_and_not_the_one_before(t_2s):
    # Samples with t >= 2 s: k = 400..600, 201 of them; only k = 400 is non-zero (10).
    # Starting one sample late would give 0, one sample early sqrt((49 + 100) / 202).
    # A logged time that rounds just below 2 s is still the sample at 2 s.
    t, x = _boundary_signal()
    t[K2S] = t_2s
    np.testing.assert_allclose(rms_after(t, x), [10 / np.sqrt(201), 20 / np.sqrt(201)], rtol=1e-13)


def test_rms_late_is_nan_without_a_sample_after_two_seconds():
    t = _time(1.995)
    assert np.all(np.isnan(rms_after(t, np.ones((len(t), 2)))))


def test_rms_is_over_every_sample_per_column():
    # 601 samples, two non-zero: sqrt((49 + 100) / 601) and twice that.
    t, x = _boundary_signal()
    expected = np.sqrt(149 / 601) * np.array([1.0, 2.0])
    np.testing.assert_allclose(rms(x), expected, rtol=1e-13)


def test_f_error_rms_is_rms_of_f_minus_f_hat_over_the_late_window():
    # f - f_hat is the boundary signal: f = 3 + x, f_hat = 3 (so f + f_hat or the whole
    # run would give other numbers).
    t, x = _boundary_signal()
    zeros = np.zeros_like(x)
    m = compute_metrics(t, zeros, zeros, zeros, f=3.0 + x, f_hat=np.full_like(x, 3.0))
    np.testing.assert_allclose(m["f_error_rms"], [10 / np.sqrt(201), 20 / np.sqrt(201)], rtol=1e-13)


def test_rms_late_of_compute_metrics_is_of_qd_minus_q():
    t, x = _boundary_signal()
    m = compute_metrics(t, q=1.0 - x, qd=np.ones_like(x), tau=np.zeros_like(x))
    np.testing.assert_allclose(m["rms_late"], [10 / np.sqrt(201), 20 / np.sqrt(201)], rtol=1e-13)
    np.testing.assert_allclose(m["rms"], np.sqrt(149 / 601) * np.array([1.0, 2.0]), rtol=1e-13)


@pytest.mark.parametrize(
    "tau, expected",
    [
        ([[1.0, -1.0], [-5.0, 2.0], [3.0, -0.5]], [5.0, 2.0]),
        ([[-0.1, -7.0], [-0.2, -6.0], [-0.3, -8.0]], [0.3, 8.0]),
    ],
    ids=["mixed_signs", "all_negative"],
)
def test_peak_tau_is_the_largest_magnitude_of_a_signed_torque(tau, expected):
    t = np.array([0.0, 0.005, 0.01])
    z = np.zeros((3, 2))
    assert compute_metrics(t, z, z, np.array(tau))["peak_tau"] == expected


@pytest.mark.parametrize(
    "e, expected",
    [
        # in the band from the start
        ([0.0, 0.001, -0.002, 0.002], 0.0),
        # |e| = tol is inside: the last excursion is the -0.0021 at t = 1
        ([0.01, -0.0021, 0.002, -0.002], 2.0),
        # a negative excursion counts as much as a positive one
        ([0.0, 0.0, -0.003, 0.0], 3.0),
        # converged, then lost at the last sample
        ([0.0, 0.0, 0.0, 0.0021], None),
        ([0.0, 0.0, 0.0, -0.5], None),
    ],
    ids=["always_inside", "band_is_inclusive", "negative_excursion", "lost_last", "lost_last_neg"],
)
def test_convergence_time_edge_cases(e, expected):
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert convergence_time(t, np.array(e)[:, None]) == [expected]


def test_convergence_time_uses_the_logged_times_not_the_sample_index():
    t = np.array([0.5, 0.75, 1.25])
    assert convergence_time(t, np.array([[0.1, 0.0], [0.0, 0.1], [0.0, 0.0]])) == [0.75, 1.25]


def test_total_variation_counts_a_jump_just_after_the_window_start_only():
    # x = -3 before 2 s, 0 at t = 2 s, 5 from t = 2.005 s on: over t >= 2 s the total
    # variation is 5 over a 1 s span. Starting one sample early adds the jump of 3 (8 / 1.005);
    # one sample late loses the jump (0).
    t = _time(3.0)
    x = np.where(t < 2.0 - 1e-9, -3.0, 5.0)
    x[K2S] = 0.0
    np.testing.assert_allclose(total_variation_rate(t, np.column_stack([x, -x])), [5.0, 5.0])


def test_total_variation_is_divided_by_the_span_of_the_late_window():
    # One jump of 4 after 2 s, in a run of 6 s: 4 over a span of 4 s.
    t = _time(6.0)
    x = np.where(t < 3.0, 1.0, 5.0)[:, None]
    assert total_variation_rate(t, x)[0] == pytest.approx(1.0, rel=1e-12)


def test_chattering_metrics_are_nan_with_one_late_sample():
    t = _time(2.0)  # the last sample is t = 2 s
    x = np.ones((len(t), 2))
    assert np.all(np.isnan(total_variation_rate(t, x)))
    assert np.all(np.isnan(high_frequency_fraction(t, x)))


def _late_tones(samples_late=200, amp_low=2.0, amp_high=1.0):
    """x = 0 before 2 s; from t = 2 s on, ``amp_low`` sin(2 pi 1 Hz (t - 2)) +
    ``amp_high`` sin(2 pi 10 Hz (t - 2)) over ``samples_late`` samples (200 = 1 s, whole
    periods of both tones)."""
    t = np.arange(K2S + samples_late) * T
    tl = t - 2.0
    x = amp_low * np.sin(2 * np.pi * tl) + amp_high * np.sin(2 * np.pi * 10 * tl)
    x[:K2S] = 0.0
    return t, x[:, None]


def test_hf_fraction_is_over_the_late_window_exactly():
    # Over the 200 samples from t = 2 s the two tones hold whole periods: the energy ratio
    # is 1^2 / (1^2 + 2^2) = 0.2 exactly. One sample early (a 0 before the tones) or late
    # (199 samples, not whole periods) leaks and moves it by more than 1e-4.
    t, x = _late_tones()
    assert high_frequency_fraction(t, x)[0] == pytest.approx(0.2, abs=1e-12)


def test_hf_fraction_counts_the_nyquist_bin_once():
    # An even count of samples: +-1 alternating (100 Hz = Nyquist, mean square 1) beside a
    # 1 Hz tone of amplitude 2 (mean square 2): 1 / (1 + 2) of the energy is above 5 Hz.
    t = np.arange(K2S + 200) * T
    x = 2.0 * np.sin(2 * np.pi * (t - 2.0)) + (-1.0) ** np.arange(len(t))
    assert high_frequency_fraction(t, x[:, None])[0] == pytest.approx(1 / 3, abs=1e-12)


def test_hf_fraction_does_not_count_a_tone_at_the_cutoff():
    # "above 5 Hz": a 5 Hz tone over whole periods sits exactly on the cutoff bin.
    t = np.arange(K2S + 200) * T
    x = np.sin(2 * np.pi * 5.0 * (t - 2.0))[:, None]
    assert high_frequency_fraction(t, x)[0] == pytest.approx(0.0, abs=1e-12)


def _hf_by_definition(x, dt, cutoff=5.0):
    """Share of sum |X_k|^2 over the two-sided DFT bins with |f_k| > cutoff, the DFT of
    x - mean(x) written out as a matrix (Parseval: the energy of x - mean)."""
    n = len(x)
    k = np.arange(n)
    dft = np.exp(-2j * np.pi * np.outer(k, k) / n)
    power = np.abs(dft @ (x - x.mean())) ** 2
    freq = np.where(k <= n // 2, k, k - n) / (n * dt)
    return power[np.abs(freq) > cutoff].sum() / power.sum()


@pytest.mark.parametrize("samples_late", [199, 200, 201, 250])
def test_hf_fraction_equals_the_definition_on_a_leaky_window(samples_late):
    # Two-sided DFT sums computed here from the definition, on windows that are not whole
    # periods (odd and even counts), with a step at 2 s before the window.
    t, x = _late_tones(samples_late)
    x[:K2S] = 9.0
    expected = _hf_by_definition(x[K2S:, 0], T)
    assert high_frequency_fraction(t, x)[0] == pytest.approx(expected, rel=1e-10)


def test_rms_late_of_one_late_sample_is_its_magnitude():
    # THEORY.md section 5: the RMS over t >= 2 s, defined for a single sample too.
    t = _time(2.0)
    x = np.zeros((len(t), 2))
    x[-1] = [0.3, -4.0]
    np.testing.assert_allclose(rms_after(t, x), [0.3, 4.0], rtol=1e-15)


def test_chattering_metrics_of_two_late_samples():
    # From t = 2 s: (1, -1): a jump of 2 in T, and all the energy at the Nyquist bin.
    t = _time(2.005)
    x = np.zeros((len(t), 1))
    x[-2:, 0] = [1.0, -1.0]
    assert total_variation_rate(t, x)[0] == pytest.approx(2.0 / T, rel=1e-9)
    assert high_frequency_fraction(t, x)[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("t0", [1.0, 2.5])
def test_chattering_metrics_use_the_window_start_they_are_given(t0):
    # A jump of 4 at t = 1.5 s: inside the window from 1 s (over a 2 s span), outside
    # the one from 2.5 s.
    t = _time(3.0)
    x = np.where(t < 1.5, 0.0, 4.0)[:, None]
    assert total_variation_rate(t, x, t0=t0)[0] == pytest.approx(2.0 if t0 < 1.5 else 0.0)
    step = high_frequency_fraction(t, x, t0=t0)[0]
    assert (step > 0.01) if t0 < 1.5 else (step == 0.0)


def test_hf_fraction_is_per_column_with_its_own_mean():
    # Column 1: offset 5 and a 10 Hz tone (all of its energy above 5 Hz); column 2:
    # offset -3, a 1 Hz tone of amplitude 2 beside a 10 Hz tone of amplitude 1 (0.2).
    t = np.arange(K2S + 200) * T
    tl = t - 2.0
    hi = np.sin(2 * np.pi * 10 * tl)
    x = np.column_stack([5.0 + hi, -3.0 + 2.0 * np.sin(2 * np.pi * tl) + hi])
    np.testing.assert_allclose(high_frequency_fraction(t, x), [1.0, 0.2], atol=1e-12)


def test_hf_fraction_of_a_small_signal():
    # Scale does not matter: a 10 Hz tone of amplitude 1e-3 is all above 5 Hz.
    t = np.arange(K2S + 200) * T
    x = 1e-3 * np.sin(2 * np.pi * 10 * (t - 2.0))[:, None]
    assert high_frequency_fraction(t, x)[0] == pytest.approx(1.0, abs=1e-12)


def test_t_c_of_compute_metrics_is_of_qd_minus_q():
    # q = qd = 1 everywhere: e = 0, in the band from the start (qd + q would be 2).
    t = _time(0.1)
    ones = np.ones((len(t), 2))
    assert compute_metrics(t, ones, ones, ones)["t_c"] == [0.0, 0.0]


def test_hf_fraction_of_constant_columns_is_zero_and_warns_nothing():
    # A constant column (no energy) beside a 10 Hz tone: 0 and 1, with no warning (numpy
    # warns about an uninitialised output if the division is not given one).
    import warnings

    t = np.arange(K2S + 200) * T
    x = np.column_stack([np.full(len(t), 7.0), np.sin(2 * np.pi * 10 * (t - 2.0))])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(high_frequency_fraction(t, x), [0.0, 1.0])
