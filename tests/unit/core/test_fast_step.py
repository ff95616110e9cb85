"""The fused numpy step of float controllers (afsnc_drake.core.fast_step) against the
reference, :func:`afsnc_drake.core.update.control_update` (the plain functions of
surfaces.py, rbf.py and laws.py).

The fused step repeats the reference's numpy operations in the same order on the same
shapes, so it must equal it bit for bit: on many random controllers of every kind and
mode (both surfaces, the three switching functions, xi fixed, adapting and clipped at both
bounds, per-joint gains, 1 to 7 joints, 1 to 48 centres, the torque limit, anti-windup,
both leakages, the dead zone and the projection), over sequences of samples that start
from random weights and hit e = 0 exactly, and in the closed loop (the paper and robust
scenarios, every kind: the whole logs). Speed is not tested (docs/PERFORMANCE.md).
"""

import dataclasses

import numpy as np
import pytest
from helpers.scenarios import with_robust_adaptation

import afsnc_drake.systems.controllers as controllers
from afsnc_drake.config.params import (
    LEAKAGE_MODES,
    PARAM_VECTOR_FIELDS,
    SWITCHING_MODES,
    default_params,
    pack_params,
    resolve_params,
    unpack_params,
)
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.core import fast_step
from afsnc_drake.core.update import control_update
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop

KINDS = ("smc", "nnsmc", "nnsmac", "afsnc")
LOGS = ("q", "v", "tau", "s", "f_hat", "xi", "w_norm")


def reference_step(period, params, x_input, state, *, fast, network, adaptive):
    """:func:`fast_step.step`'s contract computed by control_update (the reference)."""
    n = x_input.shape[0] // 5
    b = (state.size - 4 * n - 2) // n
    sample = control_update(
        unpack_params(params, n),
        x_input[: 2 * n],
        x_input[2 * n : 4 * n],
        x_input[4 * n :],
        state[4 * n + 1 : -1].reshape(b, n).copy(),
        state[-1],
        period,
        fast=fast,
        network=network,
        adaptive=adaptive,
    )
    state[:] = np.concatenate(
        [
            sample.tau,
            sample.s,
            sample.f_hat,
            [sample.xi_used],
            sample.w_norm,
            np.asarray(sample.W).ravel(),
            [sample.xi],
        ]
    )
    return sample


def test_the_layout_is_the_parameter_vector():
    per_joint = [name for name, pj in PARAM_VECTOR_FIELDS if pj]
    scalars = tuple(name for name, pj in PARAM_VECTOR_FIELDS if not pj)
    assert len(per_joint) == fast_step.NUM_PER_JOINT
    assert [name for name, _ in PARAM_VECTOR_FIELDS[: len(per_joint)]] == per_joint
    assert scalars == fast_step.SCALAR_FIELDS
    assert SWITCHING_MODES.index("sign") == fast_step.SIGN
    assert SWITCHING_MODES.index("saturation") == fast_step.SATURATION
    assert SWITCHING_MODES.index("implicit") == fast_step.IMPLICIT
    assert [LEAKAGE_MODES.index(m) for m in ("none", "sigma", "e")] == [
        fast_step.LEAK_NONE,
        fast_step.LEAK_SIGMA,
        fast_step.LEAK_E,
    ]


def random_controller(rng):
    """A random kind, size and set of modes: (kind, n, resolved params, flags)."""
    kind = KINDS[rng.integers(4)]
    n = int(rng.integers(1, 8))
    p = default_params(kind)

    def per_joint(low, high):
        return rng.uniform(low, high, n) if rng.random() < 0.5 else float(rng.uniform(low, high))

    changes = {
        "k1": per_joint(1.0, 20.0),
        "k2": per_joint(0.1, 3.0),
        "lam": per_joint(1.0, 20.0),
        "phi1": per_joint(1.0, 20.0),
        "phi2": per_joint(0.5, 5.0),
        "r": per_joint(0.3, 2.0) if rng.random() < 0.7 else 1.0,
        "q_gain": per_joint(1.0, 300.0),
        "num_centers": int(rng.choice([1, 2, 5, 12, 48])),
        "width": float(rng.uniform(0.3, 3.0)),
        "c_span": float(rng.uniform(0.2, 3.0)),
        "switching": SWITCHING_MODES[rng.integers(3)],
        "inertia": per_joint(0.05, 5.0),
        "boundary": float(rng.uniform(0.05, 2.0)),
        "leakage": LEAKAGE_MODES[rng.integers(3)],
        "sigma_w": float(rng.uniform(0.0, 3.0)),
    }
    if kind in ("nnsmac", "afsnc"):
        changes["xi0"] = float(rng.uniform(0.0, 15.0))
        changes["xi_max"] = changes["xi0"] + float(rng.uniform(0.0, 20.0))
        changes["gamma_xi"] = float(rng.choice([0.0, rng.uniform(0.0, 50.0), 1e4]))
        changes["sigma_xi"] = float(rng.choice([0.0, rng.uniform(0.0, 400.0)]))
    if rng.random() < 0.5:
        changes["torque_limit"] = rng.uniform(2.0, 40.0, n)
        changes["anti_windup"] = bool(rng.random() < 0.7)
    if rng.random() < 0.4:
        changes["dead_zone"] = rng.uniform(0.0, 1.5, n)
    if rng.random() < 0.5:
        changes["w_max"] = rng.uniform(0.01, 0.5, n)
    p = resolve_params(dataclasses.replace(p, **changes), n)
    flags = dict(fast=kind == "afsnc", network=kind != "smc", adaptive=kind in KINDS[2:])
    return kind, n, p, flags


@pytest.mark.parametrize("seed", range(60))
def test_fast_step_equals_control_update_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    kind, n, p, flags = random_controller(rng)
    vec = pack_params(p, n)
    b = p.num_centers
    state = np.zeros(4 * n + 2 + b * n)
    state[4 * n + 1 : -1] = rng.normal(0.0, 0.2, b * n)  # a warm start
    state[-1] = p.xi0 if flags["adaptive"] else 0.0
    states = {"reference": state, "fast": state.copy()}
    frozen = projected = 0
    for k in range(25):
        scale = 4.0 if k % 3 else 0.5
        x_input = rng.uniform(-scale, scale, 5 * n)
        if k % 4 == 0:  # e = 0 (sig(0) = 0, sgn(0) = 0) on some joints, or all
            joints = slice(0, n if k % 8 == 0 else n // 2 + 1)
            x_input[2 * n : 3 * n][joints] = x_input[:n][joints]
            x_input[3 * n : 4 * n][joints] = x_input[n : 2 * n][joints]
        sample = reference_step(0.005, vec, x_input, states["reference"], **flags)
        fast_step.step(0.005, vec, x_input, states["fast"], **flags)
        np.testing.assert_array_equal(states["fast"], states["reference"], err_msg=f"{k}")
        frozen += int(np.any(sample.frozen))
        w_max = p.w_max if p.w_max is not None else np.inf
        projected += int(np.any(np.isclose(sample.w_norm, w_max, rtol=1e-12)))
    assert np.all(np.isfinite(states["fast"]))


def test_the_random_controllers_reach_every_mode():
    """The 60 seeds above cover each kind, switching, leakage, limit, anti-windup, dead
    zone, projection, size and the 1- and 48-centre networks."""
    seen = set()
    for seed in range(60):
        kind, n, p, _ = random_controller(np.random.default_rng(seed))
        seen |= {kind, p.switching, f"leak-{p.leakage}", f"n{n}", f"b{p.num_centers}"}
        seen |= {"limit"} if p.torque_limit is not None else set()
        seen |= {"anti-windup"} if p.anti_windup else set()
        seen |= {"dead-zone"} if np.any(np.asarray(p.dead_zone) > 0) else set()
        seen |= {"projection"} if p.w_max is not None else set()
    expected = {*KINDS, *SWITCHING_MODES, "leak-none", "leak-sigma", "leak-e"}
    expected |= {"limit", "anti-windup", "dead-zone", "projection", "n1", "n7", "b1", "b48"}
    assert expected <= seen, expected - seen


def test_fast_step_treats_non_finite_values_as_the_reference():
    vec = pack_params(resolve_params(default_params("afsnc"), 2), 2)
    flags = dict(fast=True, network=True, adaptive=True)
    for bad in (np.nan, np.inf, -np.inf):
        x_input = np.linspace(-1.0, 1.0, 10)
        x_input[3] = bad
        a = np.zeros(4 * 2 + 2 + 12 * 2)
        a[-1] = 10.0
        c = a.copy()
        with np.errstate(all="ignore"):
            reference_step(0.005, vec, x_input, a, **flags)
            fast_step.step(0.005, vec, x_input, c, **flags)
        np.testing.assert_array_equal(c, a)


def test_fast_step_refuses_unknown_mode_codes():
    vec = pack_params(resolve_params(default_params("afsnc"), 2), 2)
    state = np.zeros(4 * 2 + 2 + 12 * 2)
    for field in ("switching", "leakage"):
        bad = vec.copy()
        bad[fast_step.NUM_PER_JOINT * 2 + fast_step.SCALAR_FIELDS.index(field)] = 7.0
        with pytest.raises(ValueError, match=field):
            fast_step.step(0.005, bad, np.zeros(10), state, fast=True, network=True, adaptive=True)


def _scenario(variant):
    sc = load_scenario("paper")
    sc.duration = 2.0
    if variant == "robust":
        with_robust_adaptation(sc)
    return sc


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("variant", ["paper", "robust"])
def test_closed_loop_logs_equal_the_reference_step(kind, variant, monkeypatch):
    """The numpy-step loop with the fused step, and with the reference in its place
    (the same dispatch, control_update on the same arguments), log the same numbers."""
    sc = _scenario(variant)
    fused = run_loop(build_closed_loop(sc, kind, "numpy"), true_f=False)
    monkeypatch.setattr(controllers, "_fast_step", reference_step)
    reference = run_loop(build_closed_loop(sc, kind, "numpy"), true_f=False)
    assert len(fused.t) == len(reference.t) == round(sc.duration / sc.control_period) + 1
    for name in LOGS:
        np.testing.assert_array_equal(getattr(fused, name), getattr(reference, name), name)
    timing = ("wall_time_s", "realtime_factor")
    assert fused.metrics.keys() == reference.metrics.keys()
    for key, value in fused.metrics.items():
        if key not in timing:
            np.testing.assert_equal(value, reference.metrics[key], err_msg=key)
