"""Robust adaptation and actuator limits (THEORY.md section 10) in the closed loop: the
``robust`` preset, what anti-windup, projection and leakage do to the weights of a run,
the independent implementation of section 10 (tests/helpers/independent_robust.py), and the
paper scenario unchanged with every option at its default."""

import re
from pathlib import Path

import numpy as np
import pytest
from helpers.independent_robust import RobustSpec, robust_rms
from pydrake.systems.analysis import Simulator

from afsnc_drake.config.params import default_params
from afsnc_drake.config.scenario import PRESETS, Uniform, load_scenario
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import reset_context, run_loop, simulate
from afsnc_drake.model.resolve import validate_scenario

ROOT = Path(__file__).resolve().parents[2]
NETWORK_KINDS = ("nnsmc", "nnsmac", "afsnc")
SECTION_10_DEFAULTS = (
    "torque_limit: null, anti_windup: false, leakage: none, sigma_w: 0.0, "
    "w_max: null, dead_zone: 0.0"
)


# --- the preset -------------------------------------------------------------------------------
def test_robust_preset_loads_and_validates():
    assert "robust" in PRESETS
    sc = load_scenario("robust")
    validate_scenario(sc)
    assert sc.faults.torque_limit is not None  # anti-windup needs a limit
    for kind in NETWORK_KINDS:
        p = getattr(sc.controllers, kind)
        assert p.anti_windup and p.leakage == "sigma" and p.w_max is not None
        assert p.torque_limit is None  # it takes the actuator's (section 10)
        # The discrete-time leakage bound T q sigma_w < 2, with a wide margin.
        assert sc.control_period * np.max(p.q_gain) * p.sigma_w < 0.01
    smc, paper_smc = sc.controllers.smc, default_params("smc")
    assert smc.anti_windup is False and smc.leakage == "none" and smc.w_max is None
    assert float(smc.k2) == float(paper_smc.k2)


# --- anti-windup --------------------------------------------------------------------------------
def _step_samples(sc, kind, count, W0=None):
    """Runs ``count`` samples of the loop one by one (from the weights ``W0``, None: the
    controller's own); per sample k the controller's s_k, f_hat_k, tau_k (clipped), and
    the weights before (W_k) and after (W_(k+1)) its update."""
    loop = build_closed_loop(sc, kind)
    sim = Simulator(loop.diagram)
    ctx = sim.get_mutable_context()
    reset_context(loop, ctx)
    ctrl = loop.controller
    if W0 is not None:
        ctrl.set_weights(ctx, W0)
    cctx = ctrl.GetMyContextFromRoot(ctx)
    T = sc.control_period
    out = {k: [] for k in ("s", "f_hat", "tau", "W_before", "W_after")}
    W = ctrl.get_weights(ctx)
    sim.Initialize()
    for k in range(count):
        sim.AdvanceTo(k * T + 0.5 * T)  # past sample k, before sample k + 1
        for name, port in (("s", "sliding_surface"), ("f_hat", "nn_estimate")):
            out[name].append(ctrl.GetOutputPort(port).Eval(cctx).copy())
        out["tau"].append(ctrl.GetOutputPort("generalized_force").Eval(cctx).copy())
        out["W_before"].append(W)
        W = ctrl.get_weights(ctx)
        out["W_after"].append(W)
    return {k: np.array(v) for k, v in out.items()}


#: Starting weights: zero (NNSMC's transient saturates along s), or joint 1's estimate
#: about three times gravity (the arm is pushed up, so the torque is also saturated
#: against s, where adaptation must go on and unwind the estimate).
START = {"zero": None, "overestimate": np.outer(np.ones(12), [20.0, 0.0])}


@pytest.mark.parametrize("start", list(START))
@pytest.mark.parametrize("anti_windup", [True, False])
def test_anti_windup_freezes_the_weights_of_joints_saturated_along_s(anti_windup, start):
    sc = load_scenario("paper")
    sc.faults.torque_limit = np.array([40.0, 15.0])
    sc.controllers.nnsmc.anti_windup = anti_windup
    x = _step_samples(sc, "nnsmc", 200, START[start])
    p = sc.controllers.nnsmc
    limit = sc.faults.torque_limit
    # The unclipped torque from the logged s and f_hat (NNSMC: xi = 0, sgn switching).
    tau_raw = x["f_hat"] + float(p.k1) * x["s"] + float(p.k2) * np.sign(x["s"])
    np.testing.assert_allclose(x["tau"], np.clip(tau_raw, -limit, limit), atol=1e-9)
    saturated = np.abs(tau_raw) > limit
    along_s = saturated & (x["s"] * tau_raw > 0)
    assert along_s.sum() > 20  # the test sees saturation along s
    if start == "overestimate":
        assert (saturated & ~along_s)[:, 0].sum() > 20  # and against s on joint 1
    else:
        assert along_s[:, 0].any() and along_s[:, 1].any()
    changed = np.any(x["W_after"] != x["W_before"], axis=1)  # (samples, joints)
    if anti_windup:
        assert not np.any(changed & along_s)
        assert np.all(changed[~along_s])
    else:
        assert np.all(changed)


def test_anti_windup_holds_xi_while_any_joint_is_frozen():
    sc = load_scenario("paper")
    sc.duration = 0.5
    sc.faults.torque_limit = np.array([35.0, 12.0])  # saturates some of the samples
    p = sc.controllers.nnsmac
    p.anti_windup, p.gamma_xi = True, 5.0
    r = simulate(sc, "nnsmac")
    limit = sc.faults.torque_limit
    tau_raw = r.f_hat + (float(p.k1) + r.xi[:, None]) * r.s + float(p.k2) * np.sign(r.s)
    frozen = ((np.abs(tau_raw) > limit) & (r.s * tau_raw > 0)).any(axis=1)[:-1]
    held = r.xi[1:] == r.xi[:-1]  # row k + 1 holds xi_(k+1)
    assert frozen.sum() > 5 and (~frozen).sum() > 5
    assert r.xi.max() < p.xi_max  # so that only anti-windup holds it
    assert np.all(held[frozen])
    assert not np.any(held[~frozen])


# --- projection ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", NETWORK_KINDS)
def test_projection_keeps_w_norm_within_w_max(kind):
    sc = load_scenario("paper")
    sc.duration = 2.0
    w_max = np.array([8.0, 3.0])  # below what the weights reach without it (~18 / 6)
    plain = simulate(sc, kind)
    getattr(sc.controllers, kind).w_max = w_max
    bounded = simulate(sc, kind)
    assert np.all(plain.w_norm.max(axis=0) > 1.5 * w_max)
    assert np.all(bounded.w_norm <= w_max * (1 + 1e-12))
    np.testing.assert_allclose(bounded.w_norm.max(axis=0), w_max, rtol=1e-12)


# --- leakage ----------------------------------------------------------------------------------
def _noisy_set_point(kind, sigma_w):
    """The arm held at (0.2, -0.2) rad (no excitation) for 20 s with large sensor noise
    and a random disturbance, so that the plain weights drift within the run."""
    sc = load_scenario("paper")
    sc.duration = 20.0
    sc.reference.amplitude = np.zeros(2)
    sc.reference.offset = sc.initial_state.q = np.array([0.2, -0.2])
    sc.faults.sensor_noise_std = np.array([1e-2, 1e-2, 1e-1, 1e-1])
    sc.disturbance = Uniform(low=np.zeros(2), high=np.ones(2), period=0.005, seed=1)
    if sigma_w:
        p = getattr(sc.controllers, kind)
        p.leakage, p.sigma_w = "sigma", sigma_w
    return simulate(sc, kind)


def _slope(r, joint, t0=5.0):
    late = r.t >= t0
    return np.polyfit(r.t[late], r.w_norm[late, joint], 1)[0]


def test_leakage_stops_the_drift_of_the_weights():
    plain = _noisy_set_point("afsnc", 0.0)
    leaky = _noisy_set_point("afsnc", 0.05)
    # Plain: joint 2's weight norm keeps growing after the arm has settled.
    assert _slope(plain, 1) > 0.05  # per second
    assert plain.w_norm[-1, 1] > 1.2 * plain.w_norm[plain.t.searchsorted(5.0), 1]
    # With the leak it does not: its trend is a small fraction of the plain one, and
    # the norm ends below the plain norm on both joints.
    assert abs(_slope(leaky, 1)) < 0.25 * _slope(plain, 1)
    assert np.all(leaky.w_norm[-1] < plain.w_norm[-1])


# --- against the independent implementation of section 10 --------------------------------
# (id, controller, the section-10 fields, the actuator limit)
CASES = [
    ("anti_windup", "nnsmc", dict(anti_windup=True), [25.0, 8.0]),
    ("sigma_leakage", "nnsmac", dict(leakage="sigma", sigma_w=0.5), None),
    ("e_leakage_dead_zone", "afsnc", dict(leakage="e", sigma_w=2.0, dead_zone=0.01), None),
    ("projection", "afsnc", dict(w_max=[5.0, 2.0]), [30.0, 12.0]),
]


@pytest.mark.parametrize("name, kind, fields, limit", CASES, ids=[c[0] for c in CASES])
def test_rms_matches_the_independent_implementation(name, kind, fields, limit):
    sc = load_scenario("paper")
    sc.duration = 2.0
    if limit is not None:
        sc.faults.torque_limit = np.array(limit)
    p = getattr(sc.controllers, kind)
    for field, value in fields.items():
        setattr(p, field, np.asarray(value) if isinstance(value, list) else value)
    ours = simulate(sc, kind).metrics["rms"]
    expected = robust_rms(RobustSpec(kind, duration=2.0, torque_limit=limit, **fields))
    np.testing.assert_allclose(ours, expected, rtol=0.05)


#: Issue #14's numbers from an independent implementation of section 10: the 20 s paper
#: scenario, faults.torque_limit [40, 15], anti_windup on the network controllers; RMS
#: joint 1 / joint 2 (rad), printed to 4 decimals.
ISSUE_14_RMS = {
    "smc": (0.0061, 0.0174),
    "nnsmc": (0.0158, 0.0066),
    "nnsmac": (0.0066, 0.0049),
    "afsnc": (0.0042, 0.0043),
}


@pytest.mark.parametrize("kind", list(ISSUE_14_RMS))
def test_issue_14_independent_numbers(kind):
    sc = load_scenario("paper")
    sc.faults.torque_limit = np.array([40.0, 15.0])
    if kind != "smc":
        getattr(sc.controllers, kind).anti_windup = True
    rms = simulate(sc, kind).metrics["rms"]
    np.testing.assert_allclose(rms, ISSUE_14_RMS[kind], atol=5e-5)


# --- the paper scenario with every option at its default ---------------------------------
def _reproduction_rms():
    """The RMS table of docs/REPRODUCTION.md: kind -> (joint 1, joint 2) as printed."""
    text = (ROOT / "docs" / "REPRODUCTION.md").read_text()
    table = text.split("### RMS of the tracking error")[1].split("###")[0]
    rows = re.findall(
        r"^\| (SMC|NNSMC|NNSMAC|AFSNC) \| ([\d.]+) \| [\d.]+ \| ([\d.]+) \|", table, re.M
    )
    assert len(rows) == 4
    return {k.lower(): (float(a), float(b)) for k, a, b in rows}


@pytest.mark.parametrize("kind", ["smc", "nnsmc", "nnsmac", "afsnc"])
def test_paper_rms_unchanged_with_every_option_at_its_default(tmp_path, kind):
    path = tmp_path / "defaults.yaml"
    path.write_text(f"controllers:\n  {kind}: {{{SECTION_10_DEFAULTS}}}\n")
    spelled = run_loop(build_closed_loop(load_scenario(path), kind), true_f=False)
    absent = run_loop(build_closed_loop(load_scenario("paper"), kind), true_f=False)
    for key in ("q", "tau", "w_norm"):
        np.testing.assert_array_equal(getattr(spelled, key), getattr(absent, key))
    printed = _reproduction_rms()[kind]
    np.testing.assert_allclose(spelled.metrics["rms"], printed, atol=5e-5)
