"""Metrics of THEORY.md section 5 on synthetic signals whose answers are known by hand."""

import numpy as np
import pytest

from afsnc_drake.metrics import (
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
