"""Every array of the log.npz that ``afsnc-drake run`` saves, against values recomputed here
from the other saved arrays and the formulas of THEORY.md sections 2-5 (the paper's 2-link
arm, its reference and disturbance, the default gains), never from the library's math.

Swapping two arrays of the log (s and f_hat, say), shifting one by a sample, or logging the
wrong xi fails one of these tests.
"""

import numpy as np
import pytest
from helpers.independent_spec import dynamics_terms
from helpers.scopes import module_unless_mutating

from afsnc_drake.cli.app import main

KINDS = ("smc", "nnsmc", "nnsmac", "afsnc")
T = 0.005
DURATION = 0.5
N = int(round(DURATION / T))
# THEORY.md sections 2-4, the paper preset.
AMP, FREQ, PHASE = 0.1, 0.5, np.array([np.pi / 2, 0.0])
Q0 = np.array([0.09, -0.09])
K1, LAM, PHI1, PHI2, R, Q_GAIN, XI0 = 15.0, 20.0, 20.0, 3.0, 0.6, 20.0, 10.0
K2 = {"smc": 35.0, "nnsmc": 1.0, "nnsmac": 1.0, "afsnc": 1.0}
XI = {"smc": 0.0, "nnsmc": 0.0, "nnsmac": XI0, "afsnc": XI0}
CENTRES = np.linspace(-1.5, 1.5, 12)
WIDTH = np.sqrt(2.0)
# Adaptation on, for the xi recursion: gamma_xi, sigma_xi.
GAMMA, SIGMA = 200.0, 0.5


def _run(tmp_path_factory, kind, extra=""):
    base = tmp_path_factory.mktemp(f"log_{kind}")
    scenario = base / "scenario.yaml"
    scenario.write_text(f"duration: {DURATION}\n{extra}")
    out = base / "out"
    assert main(["run", str(scenario), "--controller", kind, "--out", str(out)]) == 0
    with np.load(out / "log.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope=module_unless_mutating)
def logs(tmp_path_factory):
    """The saved log of a 0.5 s paper run of each controller, read back from log.npz."""
    return {kind: _run(tmp_path_factory, kind) for kind in KINDS}


@pytest.fixture(scope=module_unless_mutating)
def adaptive_log(tmp_path_factory):
    """NNSMAC with xi adapting (gamma_xi = 200, sigma_xi = 0.5)."""
    extra = f"controllers: {{nnsmac: {{gamma_xi: {GAMMA}, sigma_xi: {SIGMA}}}}}\n"
    return _run(tmp_path_factory, "nnsmac", extra)


def _reference(t):
    """qd, vd, ad of THEORY.md section 2 at times t (rows)."""
    arg = FREQ * np.asarray(t)[:, None] + PHASE
    return AMP * np.sin(arg), AMP * FREQ * np.cos(arg), -AMP * FREQ**2 * np.sin(arg)


def _surface(kind, log):
    e, edot = log["qd"] - log["q"], log["vd"] - log["v"]
    if kind == "afsnc":
        return edot + PHI1 * e + PHI2 * np.abs(e) ** R * np.sign(e)
    return edot + LAM * e


def test_log_has_the_arrays_and_shapes_of_theory_section_5(logs):
    for kind, log in logs.items():
        keys = {"t", "q", "v", "qd", "vd", "tau", "s", "f_hat", "f", "xi", "w_norm"}
        assert set(log) == keys, kind
        for key in ("q", "v", "qd", "vd", "tau", "s", "f_hat", "f", "w_norm"):
            assert log[key].shape == (N + 1, 2), (kind, key)
        assert log["t"].shape == log["xi"].shape == (N + 1,), kind


@pytest.mark.parametrize("kind", KINDS)
def test_t_is_k_times_the_control_period(logs, kind):
    np.testing.assert_allclose(logs[kind]["t"], np.arange(N + 1) * T, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_qd_and_vd_are_the_reference_at_t(logs, kind):
    log = logs[kind]
    qd, vd, _ = _reference(log["t"])
    np.testing.assert_allclose(log["qd"], qd, rtol=0, atol=1e-13)
    np.testing.assert_allclose(log["vd"], vd, rtol=0, atol=1e-13)


@pytest.mark.parametrize("kind", KINDS)
def test_q_and_v_start_at_the_initial_state(logs, kind):
    np.testing.assert_array_equal(logs[kind]["q"][0], Q0)
    np.testing.assert_array_equal(logs[kind]["v"][0], [0.0, 0.0])


@pytest.mark.parametrize("kind", KINDS)
def test_s_is_the_surface_of_the_logged_state_and_reference(logs, kind):
    log = logs[kind]
    np.testing.assert_allclose(log["s"], _surface(kind, log), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_tau_at_row_0_by_hand(logs, kind):
    # W(0) = 0, so f_hat_0 = 0 and tau_0 = (K1 + xi) s_0 + K2 sgn(s_0), with
    # e(0) = qd(0) - q(0) = (0.1 - 0.09, 0 + 0.09), edot(0) = vd(0) = (0, 0.05).
    e0 = np.array([0.1 * np.sin(np.pi / 2) - 0.09, 0.0 + 0.09])
    edot0 = np.array([0.05 * np.cos(np.pi / 2), 0.05])
    if kind == "afsnc":
        s0 = edot0 + PHI1 * e0 + PHI2 * e0**R  # e0 > 0
    else:
        s0 = edot0 + LAM * e0  # (0.2, 1.85)
    expected = (K1 + XI[kind]) * s0 + K2[kind]  # sgn(s0) = 1
    np.testing.assert_allclose(logs[kind]["tau"][0], expected, rtol=1e-12)


def test_smc_tau_at_row_0_is_38_and_62_75(logs):
    # The same in numbers for SMC: s_0 = (0.2, 1.85); 15 s_0 + 35 = (38, 62.75).
    np.testing.assert_allclose(logs["smc"]["tau"][0], [38.0, 62.75], rtol=1e-12)


def _network_estimate(log, norms=False):
    """f_hat_k = W_k^T phi(x_k) with W_0 = 0, W_(k+1) = W_k + T phi(x_k) (Q s_k)^T, from the
    logged q, v, qd, vd, s and the reference's qd_ddot (THEORY.md section 4); with
    ``norms``, the column norms ||W_(k+1),:,i|| instead (the logged w_norm)."""
    _, _, ad = _reference(log["t"])
    x = np.hstack([log["q"], log["v"], log["qd"], log["vd"], ad])  # (N+1, 10)
    phi = np.exp(-((x[:, None, :] - CENTRES[None, :, None]) ** 2).sum(axis=2) / (2 * WIDTH**2))
    W = np.zeros((len(CENTRES), 2))
    out = np.empty_like(log["s"])
    for k in range(len(x)):
        out[k] = W.T @ phi[k]
        W = W + T * np.outer(phi[k], Q_GAIN * log["s"][k])
        if norms:
            out[k] = np.sqrt((W**2).sum(axis=0))
    return out


@pytest.mark.parametrize("kind", ("nnsmc", "nnsmac", "afsnc"))
def test_w_norm_is_the_norm_of_the_trained_weights(logs, kind):
    expected = _network_estimate(logs[kind], norms=True)
    assert np.all(np.diff(expected[:5], axis=0) != 0)  # the weights move
    np.testing.assert_allclose(logs[kind]["w_norm"], expected, rtol=1e-9, atol=1e-12)


def test_w_norm_is_zero_without_a_network(logs):
    np.testing.assert_array_equal(logs["smc"]["w_norm"], 0.0)


@pytest.mark.parametrize("kind", ("nnsmc", "nnsmac", "afsnc"))
def test_f_hat_is_the_network_trained_on_the_logged_surface(logs, kind):
    log = logs[kind]
    expected = _network_estimate(log)
    assert np.all(expected[0] == 0.0) and np.max(np.abs(expected)) > 0.1
    np.testing.assert_allclose(log["f_hat"], expected, rtol=1e-9, atol=1e-12)


def test_f_hat_is_zero_without_a_network(logs):
    np.testing.assert_array_equal(logs["smc"]["f_hat"], 0.0)


@pytest.mark.parametrize("kind", KINDS)
def test_tau_is_the_law_of_the_logged_s_f_hat_and_xi(logs, kind):
    log = logs[kind]
    expected = log["f_hat"] + (K1 + log["xi"][:, None]) * log["s"] + K2[kind] * np.sign(log["s"])
    np.testing.assert_allclose(log["tau"], expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_xi_is_constant_without_adaptation(logs, kind):
    np.testing.assert_array_equal(logs[kind]["xi"], XI[kind])


def test_xi_follows_the_bounded_update_of_the_logged_surface(adaptive_log):
    log = adaptive_log
    xi = np.empty(len(log["t"]))
    xi[0] = XI0
    for k in range(len(xi) - 1):
        s = log["s"][k]
        xi[k + 1] = min(max(xi[k] + T * (GAMMA * s @ s - SIGMA * (xi[k] - XI0)), 0.0), 100.0)
    assert xi[-1] > XI0 + 1.0  # it did adapt
    np.testing.assert_allclose(log["xi"], xi, rtol=1e-12)


def _true_f(kind, log, rows):
    """Eq. (15) with the appendix D, C, g (masses 1 kg, no friction) at the given rows."""
    _, _, ad = _reference(log["t"])
    a, b = (PHI1, PHI2) if kind == "afsnc" else (LAM, 0.0)
    out = []
    for k in rows:
        q, v, qd, vd = (log[key][k] for key in ("q", "v", "qd", "vd"))
        e, edot = qd - q, vd - v
        sig = np.abs(e) ** R * np.sign(e)
        sig_rate = R * np.maximum(np.abs(e), 1e-6) ** (R - 1) * edot
        D, C, g = dynamics_terms(q, v, 1.0, 1.0)
        out.append(D @ (ad[k] + a * edot + b * sig_rate) + C @ (vd + a * e + b * sig) + g)
    return np.array(out)


@pytest.mark.parametrize("kind", KINDS)
def test_f_is_eq_15_at_a_few_rows(logs, kind):
    rows = [0, 1, N // 2, N]
    np.testing.assert_allclose(logs[kind]["f"][rows], _true_f(kind, logs[kind], rows), rtol=1e-9)


def _one_interval(q, v, tau, t0, steps=20):
    """q, v after one control period from (q, v) with tau held, by RK4 on eq. (1) with
    the appendix model and the sinusoidal disturbance of THEORY.md section 3."""

    def rhs(t, y):
        D, C, g = dynamics_terms(y[:2], y[2:], 1.0, 1.0)
        dist = 0.5 + 0.4 * np.sin(t + np.array([0.0, np.pi / 2]))
        return np.concatenate([y[2:], np.linalg.solve(D, tau - C @ y[2:] - g - dist)])

    y, h = np.concatenate([q, v]), T / steps
    for j in range(steps):
        t = t0 + j * h
        k1 = rhs(t, y)
        k2 = rhs(t + h / 2, y + h / 2 * k1)
        k3 = rhs(t + h / 2, y + h / 2 * k2)
        k4 = rhs(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y[:2], y[2:]


@pytest.mark.parametrize("kind", ("smc", "afsnc"))
@pytest.mark.parametrize("k", [0, 1, 37, N - 1])
def test_row_k_plus_1_is_the_plant_driven_by_the_torque_of_row_k(logs, kind, k):
    # The torque of row k is held over [t_k, t_(k+1)): integrating the plant over that
    # interval from row k's state gives row k+1's state (a torque or state shifted by a
    # row, or q and v exchanged, would not). Drake's error-controlled integrator agrees with
    # this RK4 to 8e-8 rad and 5e-6 rad/s over one period; the torque of the next or the
    # previous row misses row k+1 by at least 8e-7 rad and 3e-4 rad/s (measured).
    log = logs[kind]
    q1, v1 = _one_interval(log["q"][k], log["v"][k], log["tau"][k], log["t"][k])
    np.testing.assert_allclose(log["q"][k + 1], q1, rtol=0, atol=3e-7)
    np.testing.assert_allclose(log["v"][k + 1], v1, rtol=0, atol=2e-5)


def test_simulation_result_names_its_controller_and_scenario():
    from helpers.scenarios import short_scenario

    from afsnc_drake.loop.simulation import simulate

    result = simulate(short_scenario(0.05), "nnsmc")
    assert (result.controller, result.scenario) == ("nnsmc", result.metrics["scenario"])
    assert result.scenario == "paper"


def test_arrays_leave_out_f_when_it_was_not_computed():
    from helpers.scenarios import short_scenario

    from afsnc_drake.loop.assembly import build_closed_loop
    from afsnc_drake.loop.simulation import run_loop

    result = run_loop(build_closed_loop(short_scenario(0.05), "smc"), true_f=False)
    assert list(result.arrays()) == ["t", "q", "v", "qd", "vd", "tau", "s", "f_hat", "xi", "w_norm"]
    assert result.arrays()["s"] is result.s and result.arrays()["f_hat"] is result.f_hat
