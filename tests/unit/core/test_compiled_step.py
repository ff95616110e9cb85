"""The compiled control step (afsnc_drake.core.kernel, C) against the numpy step.

The numpy step, :func:`afsnc_drake.core.update.control_update`, is the plain functions of
surfaces.py, rbf.py and laws.py composed (test_update.py holds it to hand computations and
test_controller_replay.py to closed-loop logs). Here the C function is called with the
same parameter vector and inputs as the numpy step and must agree with it in every mode
of the math (both surfaces, the three switching functions, the network or not, xi fixed,
adapting and clipped, per-joint gains, 1 to 7 joints, 1 to 48 centres, and the robust
modifications of THEORY.md section 10: the torque limit, anti-windup, both leakages, the
dead zone and the projection), over sequences of samples, on the divergence checks' slow
paths, and in the closed loop.
"""

import dataclasses
import hashlib
import os
import warnings

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from afsnc_drake.config.params import (
    PARAM_VECTOR_FIELDS,
    default_params,
    pack_params,
    resolve_params,
    unpack_params,
)
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.core import kernel
from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT
from afsnc_drake.core.update import control_update
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.systems.controller_state import parse_divergence
from afsnc_drake.systems.controllers import make_controller

T = 0.005
OUTPUTS = ("generalized_force", "sliding_surface", "nn_estimate", "adaptive_gain", "rbf_weights")
FLAGS = {
    "smc": 0,
    "nnsmc": kernel.FLAG_NETWORK,
    "nnsmac": kernel.FLAG_NETWORK | kernel.FLAG_ADAPTIVE,
    "afsnc": kernel.FLAG_FAST | kernel.FLAG_NETWORK | kernel.FLAG_ADAPTIVE,
}
needs_compiled = pytest.mark.skipif(not kernel.available(), reason="no compiled step")


def test_the_compiled_step_is_built_from_this_source():
    """The README's install builds the extension; running without it is accepted only
    when the numpy step was asked for explicitly (AFSNC_DRAKE_STEP=numpy)."""
    if os.environ.get(kernel.ENV_VAR) == "numpy":
        pytest.skip("AFSNC_DRAKE_STEP=numpy: the numpy step was asked for")
    assert kernel.unavailable_reason() is None, kernel.unavailable_reason()
    with open(kernel.SOURCE, "rb") as f:
        assert kernel._ext.SOURCE_HASH == hashlib.sha256(f.read()).hexdigest()[:16]
    assert make_controller("afsnc", 2, step="compiled").step == "compiled"


@needs_compiled
def test_the_c_parameter_layout_is_the_python_one():
    assert kernel._ext.PARAM_FIELDS == tuple(name for name, _ in PARAM_VECTOR_FIELDS)
    per_joint = [name for name, pj in PARAM_VECTOR_FIELDS if pj]
    assert per_joint == list(kernel._ext.PARAM_FIELDS[: kernel._ext.NUM_PER_JOINT])


def _c_enum(source, last):
    """The names of the C enum of step.c that ends with ``last``, in order."""
    import re

    for body in re.findall(r"enum\s*\{([^}]*)\}", source):
        names = [n.strip() for n in body.split(",") if n.strip()]
        if names and names[-1] == last:
            return names
    raise AssertionError(f"no enum ending with {last} in step.c")


def test_the_c_sources_offsets_are_the_python_layout():
    # Needs no build: the P_* enums and param_fields[] of csrc/step.c, read from its text,
    # are the layout made from ControllerParams's field declarations.
    import re

    source = kernel.SOURCE.read_text()
    per_joint = _c_enum(source, "NUM_PER_JOINT")[:-1]
    scalar = _c_enum(source, "NUM_SCALAR")[:-1]
    python = [(f"P_{name.upper()}", pj) for name, pj in PARAM_VECTOR_FIELDS]
    assert [(n, True) for n in per_joint] + [(n, False) for n in scalar] == python
    (names,) = re.findall(r"param_fields\[\]\s*=\s*\{([^}]*)\}", source)
    assert re.findall(r'"(\w+)"', names) == [name for name, _ in PARAM_VECTOR_FIELDS]


def test_a_field_moved_in_the_declarations_would_move_in_the_layout():
    from afsnc_drake.config.params import ControllerParams, param_slices

    vector = [
        f.name for f in dataclasses.fields(ControllerParams) if f.metadata["constraint"].vector
    ]
    assert sorted(vector) == sorted(name for name, _ in PARAM_VECTOR_FIELDS)
    slices, size = param_slices(3)
    assert size == 3 * sum(pj for _, pj in PARAM_VECTOR_FIELDS) + sum(
        not pj for _, pj in PARAM_VECTOR_FIELDS
    )
    assert slices["k1"] == slice(0, 3) and slices["width"] == 39 and slices["sigma_w"] == 49


@needs_compiled
def test_the_python_codes_and_flags_are_the_c_ones():
    for name in (
        "DONE",
        "CHECK_STATE",
        "CHECK_TORQUE",
        "FLAG_FAST",
        "FLAG_NETWORK",
        "FLAG_ADAPTIVE",
        "FLAG_NO_STATE_CHECK",
    ):
        assert getattr(kernel, name) == getattr(kernel._ext, name), name


def test_a_stale_build_without_the_new_names_is_not_used(monkeypatch):
    monkeypatch.delenv(kernel.ENV_VAR, raising=False)

    class Old:  # an extension built from an older source: other hash, other names
        SOURCE_HASH = "0123456789abcdef"

    monkeypatch.setattr(kernel, "_ext", Old)
    kernel.unavailable_reason.cache_clear()
    kernel._warn_stale_once.cache_clear()
    try:
        with pytest.warns(UserWarning, match="reinstall"):
            assert make_controller("afsnc", 2).step == "numpy"
    finally:
        monkeypatch.undo()
        kernel.unavailable_reason.cache_clear()
        kernel._warn_stale_once.cache_clear()


@needs_compiled
def test_the_c_safe_bounds_are_the_monitor_limits():
    assert kernel._ext.STATE_SAFE_SQ == min(ANGLE_LIMIT, VELOCITY_LIMIT) ** 2
    assert kernel._ext.TORQUE_SAFE_SQ == TORQUE_LIMIT**2


def _params(kind, **changes):
    p = default_params(kind)
    return dataclasses.replace(
        p, **{k: (np.asarray(v, float) if isinstance(v, list) else v) for k, v in changes.items()}
    )


def _inputs(n, steps, seed, scale=1.0, zero_error_every=5):
    """Input sequences (x, xd, ad) of ``steps`` samples; every few samples some errors
    are exactly 0 (sig(0) = 0, sgn(0) = 0)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-scale, scale, (steps, 2 * n))
    xd = rng.uniform(-scale, scale, (steps, 2 * n))
    ad = rng.uniform(-scale, scale, (steps, n))
    for k in range(0, steps, zero_error_every):
        xd[k, : n // 2 + 1] = x[k, : n // 2 + 1]
        xd[k, n : n + n // 2 + 1] = x[k, n : n + n // 2 + 1]
    return x, xd, ad


CASES = {
    "smc": ("smc", 2, {}),
    "nnsmc": ("nnsmc", 2, {}),
    "nnsmac": ("nnsmac", 2, {}),
    "afsnc": ("afsnc", 2, {}),
    "afsnc-saturation": ("afsnc", 2, {"switching": "saturation", "boundary": 0.3}),
    "nnsmac-saturation": ("nnsmac", 2, {"switching": "saturation", "boundary": 2.0}),
    # THEORY.md section 14: the implicit switching, on and off its linear zone.
    "smc-implicit": ("smc", 2, {"switching": "implicit", "inertia": [5.0, 1.0]}),
    "nnsmc-implicit": ("nnsmc", 3, {"switching": "implicit", "inertia": 0.3}),
    "nnsmac-implicit-adaptive-xi": (
        "nnsmac",
        2,
        {"switching": "implicit", "inertia": [0.2, 2.0], "gamma_xi": 5.0},
    ),
    "afsnc-implicit": ("afsnc", 2, {"switching": "implicit", "inertia": [5.0, 1.0]}),
    "afsnc-adaptive-xi": ("afsnc", 2, {"gamma_xi": 0.5, "sigma_xi": 2.0}),
    "afsnc-xi-clipped-at-max": ("afsnc", 2, {"gamma_xi": 1e4, "xi_max": 12.0}),
    "nnsmac-xi-clipped-at-0": ("nnsmac", 2, {"gamma_xi": 0.0, "sigma_xi": 400.0, "xi0": 0.0}),
    "afsnc-per-joint": (
        "afsnc",
        3,
        {
            "k1": [15.0, 9.0, 4.0],
            "k2": [1.0, 2.0, 0.5],
            "phi1": [20.0, 10.0, 5.0],
            "phi2": [3.0, 1.0, 2.0],
            "r": [0.6, 5 / 3, 1.0],
            "q_gain": [20.0, 5.0, 1.0],
        },
    ),
    "nnsmc-per-joint-lam": ("nnsmc", 3, {"lam": [20.0, 5.0, 1.0]}),
    "afsnc-1-joint": ("afsnc", 1, {}),
    "afsnc-7-joints": ("afsnc", 7, {}),
    "afsnc-1-centre": ("afsnc", 2, {"num_centers": 1}),
    "afsnc-48-centres": ("afsnc", 2, {"num_centers": 48, "width": 0.7}),
    # THEORY.md section 10.
    "smc-torque-limit": ("smc", 2, {"torque_limit": [20.0, 30.0]}),
    "nnsmc-anti-windup": ("nnsmc", 2, {"torque_limit": [4.0, 6.0], "anti_windup": True}),
    "afsnc-anti-windup-adaptive-xi": (
        "afsnc",
        2,
        {"torque_limit": [8.0, 30.0], "anti_windup": True, "gamma_xi": 5.0},
    ),
    "nnsmc-sigma-leakage": ("nnsmc", 2, {"leakage": "sigma", "sigma_w": 3.0}),
    "afsnc-e-leakage": ("afsnc", 3, {"leakage": "e", "sigma_w": 0.02, "k1": [5.0, 6.0, 7.0]}),
    "nnsmac-dead-zone": ("nnsmac", 2, {"dead_zone": [0.5, 2.0]}),
    "afsnc-projection": ("afsnc", 2, {"w_max": [0.05, 0.2], "q_gain": 200.0}),
    "afsnc-everything": (
        "afsnc",
        3,
        {
            "torque_limit": [10.0, 12.0, 14.0],
            "anti_windup": True,
            "leakage": "e",
            "sigma_w": 0.5,
            "dead_zone": [0.1, 0.2, 0.3],
            "w_max": [0.1, 0.1, 0.3],
            "q_gain": 100.0,
            "gamma_xi": 2.0,
        },
    ),
}


def _step_numpy(kind, p, n, x, xd, ad, state):
    """control_update on the state vector the C step updates (the reference)."""
    b = (state.size - 4 * n - 2) // n
    sample = control_update(
        unpack_params(p, n),
        x,
        xd,
        ad if ad is not None else np.zeros(n),
        state[4 * n + 1 : -1].reshape(b, n),
        state[-1],
        T,
        fast=kind == "afsnc",
        network=kind != "smc",
        adaptive=kind in ("nnsmac", "afsnc"),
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


def _state(n, b, xi0):
    return np.concatenate([np.zeros(4 * n + 1 + b * n), [xi0]])


@needs_compiled
@pytest.mark.parametrize("case", list(CASES))
def test_compiled_step_equals_numpy_step(case):
    kind, n, changes = CASES[case]
    p = resolve_params(_params(kind, **changes), n)
    vec = pack_params(p, n)
    b = p.num_centers
    x, xd, ad = _inputs(n, 40, seed=len(case), scale=2.0)
    xi0 = p.xi0 if kind in ("nnsmac", "afsnc") else 0.0
    states = {s: _state(n, b, xi0) for s in ("numpy", "c")}
    frozen_seen, taus = 0, []
    for k in range(len(x)):
        sample = _step_numpy(kind, vec, n, x[k], xd[k], ad[k], states["numpy"])
        code = kernel.step(FLAGS[kind], T, vec, x[k], xd[k], ad[k], states["c"])
        assert code == kernel.DONE
        a, c = states["numpy"], states["c"]
        np.testing.assert_allclose(c, a, rtol=1e-12, atol=1e-12 * max(1, np.abs(a).max()))
        frozen_seen += int(np.any(sample.frozen))
        taus.append(a[:n].copy())
    taus = np.array(taus)
    # The sequence really exercised the mode (not a constant trajectory).
    assert np.ptp(taus, axis=0).min() > 0
    w_norm = states["numpy"][3 * n + 1 : 4 * n + 1]
    if changes.get("torque_limit") is not None:
        assert np.all(np.abs(taus) <= np.asarray(changes["torque_limit"]))
        assert np.any(np.isin(np.abs(taus), changes["torque_limit"]))  # it did clip
    if changes.get("anti_windup"):
        assert frozen_seen > 0
    if changes.get("w_max") is not None:
        assert np.all(w_norm <= np.asarray(changes["w_max"]) * (1 + 1e-12))


@needs_compiled
def test_compiled_step_takes_no_acceleration_as_zero():
    p = pack_params(resolve_params(default_params("afsnc"), 2), 2)
    x, xd, _ = _inputs(2, 1, seed=1)
    a, c = _state(2, 12, 10.0), _state(2, 12, 10.0)
    kernel.step(FLAGS["afsnc"], T, p, x[0], xd[0], None, a)
    kernel.step(FLAGS["afsnc"], T, p, x[0], xd[0], np.zeros(2), c)
    np.testing.assert_array_equal(a, c)


@needs_compiled
@pytest.mark.parametrize(
    "which, bad, message",
    [
        ("params", np.zeros(5), "params must hold 37 values"),
        ("x_state", np.zeros(3), "estimated_state must hold 4 values"),
        ("x_desired", np.zeros(5), "desired_state must hold 4"),
        ("x_accel", np.zeros(3), "desired_acceleration must hold 2"),
        ("state", np.zeros(10), "state must hold"),
        ("state", np.zeros(34, dtype=np.int64), "state must hold float64"),
    ],
)
def test_the_c_step_names_the_bad_array(which, bad, message):
    args = dict(
        params=pack_params(resolve_params(default_params("afsnc"), 2), 2),
        x_state=np.zeros(4),
        x_desired=np.zeros(4),
        x_accel=np.zeros(2),
        state=_state(2, 12, 10.0),
    )
    args[which] = bad
    with pytest.raises(ValueError, match=message):
        kernel.step(FLAGS["afsnc"], T, *args.values())


@needs_compiled
def test_the_c_step_refuses_read_only_state():
    state = _state(2, 12, 10.0)
    state.flags.writeable = False
    p = pack_params(resolve_params(default_params("afsnc"), 2), 2)
    with pytest.raises(ValueError, match="state must be a writable"):
        kernel.step(FLAGS["afsnc"], T, p, np.zeros(4), np.zeros(4), None, state)


def drive(ctrl, x, xd, ad):
    """Feeds sample k's inputs to the update at t = kT; returns every output after each
    sample (rows) and the divergence that stopped the run, if any."""
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ports = [
        ctrl.GetInputPort(name)
        for name in ("estimated_state", "desired_state", "desired_acceleration")
    ]
    rows = {name: [] for name in OUTPUTS}
    sim.Initialize()
    divergence = None
    for k in range(len(x)):
        for port, value in zip(ports, (x[k], xd[k], ad[k])):
            port.FixValue(ctx, value)
        status = sim.AdvanceTo((k + 0.5) * T)
        if status.reason() == status.reason().kReachedTerminationCondition:
            divergence = parse_divergence(status.return_time(), status.message())
            break
        for name in OUTPUTS:
            rows[name].append(ctrl.GetOutputPort(name).Eval(ctx).copy())
    return {k: np.array(v) for k, v in rows.items()}, divergence


def assert_same(a, b, rtol=1e-12):
    for name in OUTPUTS:
        assert a[name].shape == b[name].shape, name
        scale = max(1.0, float(np.abs(a[name]).max()))
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=rtol * scale, err_msg=name)


@needs_compiled
@pytest.mark.parametrize(
    "case", ["afsnc", "nnsmac-saturation", "afsnc-everything", "smc", "afsnc-implicit"]
)
def test_controllers_with_either_step_agree(case):
    kind, n, changes = CASES[case]
    x, xd, ad = _inputs(n, 30, seed=len(case))
    rows = {}
    for step in ("numpy", "compiled"):
        ctrl = make_controller(kind, n, _params(kind, **changes), T, step)
        assert ctrl.step == step
        rows[step], divergence = drive(ctrl, x, xd, ad)
        assert divergence is None
    assert_same(rows["numpy"], rows["compiled"])


@pytest.mark.parametrize("step", ["numpy", "compiled"])
def test_state_beyond_the_safe_sum_but_within_the_limits_goes_on(step):
    if step == "compiled" and not kernel.available():
        pytest.skip("no compiled step")
    # |q_i| = 900 rad < 1e3 on each joint, but ||x||^2 > 1e6: the slow path checks the
    # elements and goes on, with the same values as the numpy step gives.
    x, xd, ad = _inputs(2, 6, seed=3)
    x[2:4, :2] = [900.0, -900.0]
    ref, _ = drive(make_controller("afsnc", 2, None, T, "numpy"), x, xd, ad)
    got, divergence = drive(make_controller("afsnc", 2, None, T, step), x, xd, ad)
    assert divergence is None
    assert len(got["generalized_force"]) == 6
    assert_same(ref, got)
    # The sample was taken: s there is of the size of phi1 * e ~ 20 * 900.
    assert np.abs(got["sliding_surface"][2]).max() > 1e4


@pytest.mark.parametrize(
    "q, v, joint, word",
    [
        ([0.0, 2e3], [0.0, 0.0], 1, "|q|"),
        ([0.0, 0.0], [-1.5e3, 0.0], 0, "|v|"),
    ],
)
def test_both_steps_stop_at_the_same_sample_and_joint(q, v, joint, word):
    x, xd, ad = _inputs(2, 8, seed=5)
    x[4] = np.concatenate([q, v])
    found = {}
    steps = ("numpy", "compiled") if kernel.available() else ("numpy",)
    for step in steps:
        rows, divergence = drive(make_controller("nnsmac", 2, None, T, step), x, xd, ad)
        assert divergence is not None, step
        found[step] = (divergence.time, divergence.joint, divergence.message, rows)
    assert found["numpy"][:3] == found[steps[-1]][:3]
    time, j, message, rows = found[steps[-1]]
    assert time == pytest.approx(4 * T) and j == joint and word in message
    assert_same(found["numpy"][3], rows)


@pytest.mark.parametrize("step", ["numpy", "compiled"])
def test_both_steps_stop_at_an_absurd_torque(step):
    if step == "compiled" and not kernel.available():
        pytest.skip("no compiled step")
    # s = 20 * 5e4 on joint 2 gives |tau| > 1e6 N m while q and v are within the limits.
    x, xd, ad = _inputs(2, 5, seed=6)
    xd[3] = [0.0, 5e4, 0.0, 0.0]
    x[3] = 0.0
    _, divergence = drive(make_controller("nnsmac", 2, None, T, step), x, xd, ad)
    assert divergence.time == pytest.approx(3 * T)
    assert divergence.joint == 1 and "|tau|" in divergence.message


@pytest.mark.parametrize("step", ["numpy", "compiled"])
@pytest.mark.parametrize(
    "port, row, value",
    [
        ("desired_acceleration", 1, np.nan),
        ("estimated_state", 0, np.inf),
        ("desired_state", 2, -np.inf),
    ],
)
def test_a_non_finite_input_is_refused_naming_the_port(step, port, row, value):
    if step == "compiled" and not kernel.available():
        pytest.skip("no compiled step")
    # (run_loop turns a non-finite estimated_state into SimulationDiverged.)
    inputs = dict(
        zip(("estimated_state", "desired_state", "desired_acceleration"), _inputs(2, 3, seed=7))
    )
    inputs[port][row, 1] = value
    with pytest.raises(
        ConfigError, match=f"{port}: input is not finite at t = {row * T:g} s \\(element 1"
    ):
        drive(make_controller("afsnc", 2, None, T, step), *inputs.values())


@needs_compiled
@pytest.mark.parametrize("kind", ["smc", "nnsmc", "nnsmac", "afsnc"])
def test_closed_loop_runs_agree(kind):
    # Over the closed loop, rounding differences of ~1e-16 per sample (numpy's and the C
    # library's exp and pow, the order of sums) are carried by the dynamics; the logs
    # stay within 1e-9 rad of each other and the metrics agree to many digits.
    sc = load_scenario("paper")
    sc.duration = 3.0
    runs = {step: run_loop(build_closed_loop(sc, kind, step)) for step in ("numpy", "compiled")}
    a, b = runs["numpy"], runs["compiled"]
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-6 * np.abs(a.tau).max())
    np.testing.assert_allclose(b.metrics["rms"], a.metrics["rms"], rtol=1e-6)


@needs_compiled
def test_per_context_gains_reach_the_compiled_step():
    ctrl_c = make_controller("afsnc", 2, None, T, "compiled")
    ctrl_n = make_controller("afsnc", 2, None, T, "numpy")
    new = _params("afsnc", k1=[30.0, 5.0], switching="saturation", gamma_xi=20.0)
    x, xd, ad = _inputs(2, 20, seed=9)
    rows = {}
    for name, ctrl in (("c", ctrl_c), ("n", ctrl_n)):
        sim = Simulator(ctrl)
        ctx = sim.get_mutable_context()
        ctrl.set_params(new, ctx)
        outs = []
        for k in range(len(x)):
            for port, value in zip(
                ("estimated_state", "desired_state", "desired_acceleration"), (x[k], xd[k], ad[k])
            ):
                ctrl.GetInputPort(port).FixValue(ctx, value)
            sim.AdvanceTo((k + 0.5) * T)
            outs.append(ctrl.GetOutputPort("generalized_force").Eval(ctx).copy())
        rows[name] = np.array(outs)
    np.testing.assert_allclose(rows["c"], rows["n"], rtol=1e-12)
    fresh, _ = drive(make_controller("afsnc", 2, new, T, "compiled"), x, xd, ad)
    np.testing.assert_allclose(fresh["generalized_force"], rows["c"], rtol=0, atol=0)


def test_unknown_step_is_refused():
    with pytest.raises(ConfigError, match="step: must be one of auto, compiled, numpy"):
        make_controller("afsnc", 2, step="fortran")


def test_environment_variable_chooses_for_auto(monkeypatch):
    monkeypatch.setenv(kernel.ENV_VAR, "numpy")
    assert make_controller("afsnc", 2).step == "numpy"
    if kernel.available():
        assert make_controller("afsnc", 2, step="compiled").step == "compiled"
    monkeypatch.setenv(kernel.ENV_VAR, "cuda")
    with pytest.raises(ConfigError, match="AFSNC_DRAKE_STEP: must be compiled or numpy"):
        make_controller("afsnc", 2)


def test_compiled_refused_with_the_reason_when_missing(monkeypatch):
    monkeypatch.delenv(kernel.ENV_VAR, raising=False)
    monkeypatch.setattr(
        kernel, "unavailable_reason", lambda: "the extension afsnc_drake._step is not installed"
    )
    monkeypatch.setattr(kernel, "_ext", None)
    with pytest.raises(
        ConfigError,
        match="step: the compiled step is not available: the extension afsnc_drake._step is not",
    ):
        make_controller("afsnc", 2, step="compiled")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a missing build falls back silently
        assert make_controller("afsnc", 2).step == "numpy"


def test_a_stale_build_is_not_used(monkeypatch):
    monkeypatch.delenv(kernel.ENV_VAR, raising=False)  # "auto" must mean the default

    class Stale:
        SOURCE_HASH = "0000000000000000"

    monkeypatch.setattr(kernel, "_ext", Stale)
    kernel.unavailable_reason.cache_clear()
    kernel._warn_stale_once.cache_clear()
    try:
        assert "built from another version" in kernel.unavailable_reason()
        with pytest.warns(UserWarning, match="reinstall"):
            assert kernel.resolve_step("auto") == "numpy"
        with pytest.raises(ConfigError, match="another version"):
            kernel.resolve_step("compiled")
    finally:
        monkeypatch.undo()
        kernel.unavailable_reason.cache_clear()
        kernel._warn_stale_once.cache_clear()
    assert kernel.available() == (kernel._ext is not None)
