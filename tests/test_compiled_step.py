"""The compiled control step (afsnc_drake.kernel, C) against the numpy step.

The numpy step is itself held to the plain formulas of surfaces.py, rbf.py and laws.py
(test_controller_replay.py, test_matrix_forms.py, test_inplace_math.py); here two
controllers built alike, one with each step, are driven with the same input sequences
and must agree at every sample, in every mode of the math (both surfaces, both switching
functions, the network or not, xi fixed, adapting and clipped, per-joint gains, 1 to 7
joints, 1 to 48 centres), on the divergence checks' slow paths, and in the closed loop.
"""

import dataclasses
import hashlib
import os
import warnings

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from afsnc_drake import kernel
from afsnc_drake.controllers import make_controller
from afsnc_drake.diagram import build_closed_loop, run_loop
from afsnc_drake.errors import ConfigError
from afsnc_drake.params import default_params
from afsnc_drake.scenario import load_scenario

T = 0.005
OUTPUTS = ("generalized_force", "sliding_surface", "nn_estimate", "adaptive_gain", "rbf_weights")


def test_the_compiled_step_is_built_from_this_source():
    """The README's install builds the extension; running without it is accepted only
    when the numpy step was asked for explicitly (AFSNC_DRAKE_STEP=numpy)."""
    if os.environ.get(kernel.ENV_VAR) == "numpy":
        pytest.skip("AFSNC_DRAKE_STEP=numpy: the numpy step was asked for")
    assert kernel.unavailable_reason() is None, kernel.unavailable_reason()
    with open(kernel.SOURCE, "rb") as f:
        assert kernel._ext.SOURCE_HASH == hashlib.sha256(f.read()).hexdigest()[:16]
    assert make_controller("afsnc", 2).step == "compiled"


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


def drive(ctrl, x, xd, ad):
    """Feeds sample k's inputs to the update at t = kT; returns every output after each
    sample (rows) and the controller's divergence, if any."""
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ports = [
        ctrl.GetInputPort(name)
        for name in ("estimated_state", "desired_state", "desired_acceleration")
    ]
    rows = {name: [] for name in OUTPUTS}
    for k in range(len(x)):
        for port, value in zip(ports, (x[k], xd[k], ad[k])):
            port.FixValue(ctx, value)
        if k == 0:
            sim.Initialize()
        else:
            status = sim.AdvanceTo((k + 0.5) * T)
            if status.reason() == status.reason().kReachedTerminationCondition:
                break
        for name in OUTPUTS:
            rows[name].append(ctrl.GetOutputPort(name).Eval(ctx).copy())
    return {k: np.array(v) for k, v in rows.items()}, ctrl.divergence


def assert_same(a, b, rtol=1e-12):
    for name in OUTPUTS:
        assert a[name].shape == b[name].shape, name
        scale = max(1.0, float(np.abs(a[name]).max()))
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=rtol * scale, err_msg=name)


CASES = {
    "smc": ("smc", 2, {}),
    "nnsmc": ("nnsmc", 2, {}),
    "nnsmac": ("nnsmac", 2, {}),
    "afsnc": ("afsnc", 2, {}),
    "afsnc-saturation": ("afsnc", 2, {"switching": "saturation", "boundary": 0.3}),
    "nnsmac-saturation": ("nnsmac", 2, {"switching": "saturation", "boundary": 2.0}),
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
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_step_equals_numpy_step(case):
    kind, n, changes = CASES[case]
    x, xd, ad = _inputs(n, 40, seed=len(case))
    results = {}
    for step in ("numpy", "compiled"):
        ctrl = make_controller(kind, n, _params(kind, **changes), T, step)
        assert ctrl.step == step
        results[step], divergence = drive(ctrl, x, xd, ad)
        assert divergence is None
    assert_same(results["numpy"], results["compiled"])
    # The sequence really exercised the mode (not a constant trajectory).
    assert np.ptp(results["numpy"]["generalized_force"], axis=0).min() > 0
    xi = results["numpy"]["adaptive_gain"][:, 0]
    if "clipped-at-max" in case:
        assert xi.max() == 12.0
    if "clipped-at-0" in case:
        assert xi.min() == 0.0 and xi[0] == 0.0
    if "adaptive-xi" in case:
        # (sample 0 has all errors 0, so xi_1 = xi_0; from there on it moves)
        assert np.unique(xi[1:]).size == len(xi) - 1 and xi.max() < 100.0


@pytest.mark.parametrize("step", ["numpy", "compiled"])
def test_state_beyond_the_safe_sum_but_within_the_limits_goes_on(step):
    # |q_i| = 900 rad < 1e3 on each joint, but ||x||^2 > 1e6: the slow path checks the
    # elements and goes on, with the same values as a state on the fast path would give.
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
    for step in ("numpy", "compiled"):
        rows, divergence = drive(make_controller("nnsmac", 2, None, T, step), x, xd, ad)
        assert divergence is not None, step
        found[step] = (divergence.time, divergence.joint, divergence.message, rows)
    assert found["numpy"][:3] == found["compiled"][:3]
    time, j, message, rows = found["compiled"]
    assert time == pytest.approx(4 * T) and j == joint and word in message
    assert_same(found["numpy"][3], rows)


@pytest.mark.parametrize("step", ["numpy", "compiled"])
def test_both_steps_stop_at_an_absurd_torque(step):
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
    # (run_loop turns a non-finite estimated_state into SimulationDiverged.)
    inputs = dict(
        zip(("estimated_state", "desired_state", "desired_acceleration"), _inputs(2, 3, seed=7))
    )
    inputs[port][row, 1] = value
    with pytest.raises(
        ConfigError, match=f"{port}: input is not finite at t = {row * T:g} s \\(element 1"
    ):
        drive(make_controller("afsnc", 2, None, T, step), *inputs.values())


@pytest.mark.parametrize("kind", ["smc", "nnsmc", "nnsmac", "afsnc"])
def test_closed_loop_runs_agree(kind):
    # Over the closed loop, rounding differences of ~1e-16 per sample (numpy's and the C
    # library's exp and pow) are carried by the dynamics; the logs stay within 1e-6 of
    # each other and the metrics agree to many digits.
    sc = load_scenario("paper")
    sc.duration = 3.0
    runs = {step: run_loop(build_closed_loop(sc, kind, step)) for step in ("numpy", "compiled")}
    a, b = runs["numpy"], runs["compiled"]
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-6 * np.abs(a.tau).max())
    np.testing.assert_allclose(b.metrics["rms"], a.metrics["rms"], rtol=1e-6)


def test_set_params_rebuilds_the_compiled_step():
    ctrl_c = make_controller("afsnc", 2, None, T, "compiled")
    ctrl_n = make_controller("afsnc", 2, None, T, "numpy")
    new = _params("afsnc", k1=[30.0, 5.0], switching="saturation", gamma_xi=20.0)
    ctrl_c.set_params(new)
    ctrl_n.set_params(new)
    x, xd, ad = _inputs(2, 20, seed=9)
    assert_same(drive(ctrl_n, x, xd, ad)[0], drive(ctrl_c, x, xd, ad)[0])
    fresh = make_controller("afsnc", 2, new, T, "compiled")
    assert_same(drive(fresh, x, xd, ad)[0], drive(ctrl_c, x, xd, ad)[0], rtol=0)


def test_run_loop_releases_the_state_views():
    """The compiled step holds buffers into the simulator's state only during a run."""
    sc = load_scenario("paper")
    sc.duration = 0.05
    loop = build_closed_loop(sc, "afsnc", "compiled")
    run_loop(loop)
    with pytest.raises(RuntimeError, match="bind"):
        loop.controller._kernel.step(0.0, np.zeros(4), np.zeros(4), np.zeros(2))


def test_bind_names_the_bad_array():
    ctrl = make_controller("nnsmc", 2, None, T, "compiled")
    good = [np.zeros(2), np.zeros(2), np.zeros(24), np.zeros(2), np.zeros(1), np.zeros(2)]
    bad = list(good)
    bad[2] = np.zeros(23)
    with pytest.raises(ValueError, match="W must be .* 24 values"):
        ctrl._kernel.bind(*bad)
    frozen = list(good)
    frozen[5] = np.zeros(2)
    frozen[5].flags.writeable = False
    with pytest.raises(ValueError, match="tau must be a writable"):
        ctrl._kernel.bind(*frozen)
    ints = list(good)
    ints[0] = np.zeros(2, dtype=np.int64)
    with pytest.raises(ValueError, match="internal"):
        ctrl._kernel.bind(*ints)
    ctrl._kernel.bind(*good)
    with pytest.raises(ValueError, match="desired_state must hold 4"):
        ctrl._kernel.step(1.0, np.zeros(4), np.zeros(3), np.zeros(2))


def test_unknown_step_is_refused():
    with pytest.raises(ConfigError, match="step: must be one of auto, compiled, numpy"):
        make_controller("afsnc", 2, step="fortran")


def test_environment_variable_chooses_for_auto(monkeypatch):
    monkeypatch.setenv(kernel.ENV_VAR, "numpy")
    assert make_controller("afsnc", 2).step == "numpy"
    assert make_controller("afsnc", 2, step="compiled").step == "compiled"
    monkeypatch.setenv(kernel.ENV_VAR, "cuda")
    with pytest.raises(ConfigError, match="AFSNC_DRAKE_STEP: must be compiled or numpy"):
        make_controller("afsnc", 2)


def test_compiled_refused_with_the_reason_when_missing(monkeypatch):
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
