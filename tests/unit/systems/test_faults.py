"""Faults (saturation, loss of effectiveness, sensor noise, payload), the divergence
monitor, and reproducibility."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

import afsnc_drake as ad
from afsnc_drake.cli.app import main
from afsnc_drake.config.scenario import FaultsConfig, Scenario, Uniform, load_scenario
from afsnc_drake.core.limits import first_violation
from afsnc_drake.loop.assembly import build_closed_loop, set_initial_conditions
from afsnc_drake.loop.simulation import reset_context, run_loop

G, L1, L2 = 9.8, 1.0, 1.0


def _scenario(duration=0.5, masses=None, **faults):
    scenario = Scenario(duration=duration, faults=FaultsConfig(**faults))
    if masses is not None:
        scenario.plant.masses = np.asarray(masses, dtype=float)
    return scenario


def _started(scenario, kind="afsnc"):
    """A built loop with a Simulator initialized at the scenario's initial state."""
    loop = build_closed_loop(scenario, kind)
    simulator = Simulator(loop.diagram)
    set_initial_conditions(loop, simulator.get_mutable_context())
    simulator.Initialize()
    return loop, simulator


def _commanded_and_applied(loop, context):
    tau = loop.controller.GetOutputPort("generalized_force").Eval(
        loop.controller.GetMyContextFromRoot(context)
    )
    applied = loop.plant.get_actuation_input_port().Eval(loop.plant.GetMyContextFromRoot(context))
    return tau, applied


# --- torque saturation ----------------------------------------------------------------------
def test_saturation_clips_the_applied_torque_at_t0():
    limit = np.array([20.0, 8.0])
    loop, sim = _started(_scenario(torque_limit=limit))
    tau, applied = _commanded_and_applied(loop, sim.get_context())
    np.testing.assert_array_equal(applied, np.clip(tau, -limit, limit))


def test_the_controller_is_given_the_actuator_limit():
    limit = np.array([20.0, 8.0])
    loop = build_closed_loop(_scenario(torque_limit=limit), "afsnc")
    np.testing.assert_array_equal(loop.controller.params.torque_limit, limit)


def test_the_controller_clips_to_the_actuator_limit():
    # tau(0) of the paper's AFSNC is 25 s0 + sgn(s0) = (10.73, 64.94) N m (s0 by hand):
    # joint 2 is beyond its limit, so the controller's own output (what the logs hold)
    # is the clipped torque.
    limit = np.array([20.0, 8.0])
    result = run_loop(build_closed_loop(_scenario(torque_limit=limit), "afsnc"))
    s0 = np.array([0.0, 0.05]) + 20 * np.array([0.01, 0.09]) + 3 * np.array([0.01, 0.09]) ** 0.6
    np.testing.assert_allclose(result.tau[0], [25 * s0[0] + 1, 8.0], rtol=1e-12)
    assert np.all(np.abs(result.tau) <= limit)


def test_a_controller_limit_of_its_own_is_kept():
    scenario = _scenario(torque_limit=np.array([20.0, 8.0]))
    scenario.controllers.afsnc.torque_limit = np.array([100.0, 100.0])
    loop = build_closed_loop(scenario, "afsnc")
    np.testing.assert_array_equal(loop.controller.params.torque_limit, [100.0, 100.0])
    tau0 = run_loop(loop).tau[0]
    assert tau0[1] > 60.0  # its own (wider) limit, not the actuator's 8 N m


@pytest.mark.parametrize("delay", [1, 2, 3])
def test_actuation_delay_applies_the_torque_d_samples_late(delay):
    # Over (t_k, t_(k+1)) the plant receives the torque computed at t_(k-d), and zero
    # before the first one arrives.
    T = 0.005
    loop = build_closed_loop(_scenario(duration=0.05, actuation_delay=delay), "afsnc")
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    reset_context(loop, context)
    simulator.Initialize()
    commanded, applied = [], []
    for k in range(10):
        simulator.AdvanceTo((k + 0.5) * T)
        tau, u = _commanded_and_applied(loop, context)
        commanded.append(tau.copy())
        applied.append(u.copy())
    assert np.all(np.abs(commanded) > 0)
    for k in range(10):
        expected = commanded[k - delay] if k >= delay else np.zeros(2)
        np.testing.assert_array_equal(applied[k], expected)


def test_without_faults_the_commanded_torque_is_applied():
    loop, sim = _started(_scenario())
    tau, applied = _commanded_and_applied(loop, sim.get_context())
    np.testing.assert_array_equal(applied, tau)


# --- loss of effectiveness -------------------------------------------------------------------
@pytest.mark.parametrize(
    "t, factor",
    [(0.1, [1.0, 1.0]), (0.2475, [1.0, 1.0]), (0.2525, [0.5, 0.25]), (0.4, [0.5, 0.25])],
)
def test_effectiveness_applies_from_fault_time_on(t, factor):
    loop, sim = _started(_scenario(effectiveness=np.array([0.5, 0.25]), fault_time=0.25))
    sim.AdvanceTo(t)
    tau, applied = _commanded_and_applied(loop, sim.get_context())
    np.testing.assert_allclose(applied, np.array(factor) * tau, rtol=1e-15)


def test_effectiveness_with_saturation_scales_the_clipped_torque():
    limit, eff = np.array([20.0, 8.0]), np.array([0.5, 0.5])
    loop, sim = _started(_scenario(torque_limit=limit, effectiveness=eff, fault_time=0.0))
    tau, applied = _commanded_and_applied(loop, sim.get_context())
    np.testing.assert_allclose(applied, eff * np.clip(tau, -limit, limit), rtol=1e-15)


def test_lost_effectiveness_degrades_smc_tracking():
    # SMC's K2 = 35 N m covers gravity + disturbance (~30.4 N m); at half effectiveness
    # it does not, so the late error must grow.
    nominal = ad.simulate(_scenario(duration=4.0), "smc")
    faulty = ad.simulate(
        _scenario(duration=4.0, effectiveness=np.array([0.5, 0.5]), fault_time=1.0), "smc"
    )
    assert faulty.metrics["rms_late"][0] > 2 * nominal.metrics["rms_late"][0]


# --- sensor noise -----------------------------------------------------------------------
def _measurement_noise(std, seed=0, samples=400):
    scenario = _scenario(duration=samples * 0.005, sensor_noise_std=np.asarray(std), seed=seed)
    loop, sim = _started(scenario, "smc")
    context = sim.get_context()
    noise = []
    for k in range(samples):
        sim.AdvanceTo((k + 0.5) * 0.005)
        measured = loop.controller.GetInputPort("estimated_state").Eval(
            loop.controller.GetMyContextFromRoot(context)
        )
        true = loop.plant.get_state_output_port().Eval(loop.plant.GetMyContextFromRoot(context))
        noise.append(measured - true)
    return np.array(noise)


def test_sensor_noise_has_the_requested_std_per_coordinate():
    std = np.array([1e-3, 0.0, 1e-2, 2e-2])
    noise = _measurement_noise(std)
    assert np.all(noise[:, 1] == 0.0)
    # 400 samples: the std estimate is within ~4% (1 sigma); allow 20%.
    np.testing.assert_allclose(noise[:, [0, 2, 3]].std(axis=0), std[[0, 2, 3]], rtol=0.2)
    assert np.all(np.abs(noise[:, [0, 2, 3]].mean(axis=0)) < 0.2 * std[[0, 2, 3]])


def test_sensor_noise_is_redrawn_every_period():
    noise = _measurement_noise([1e-3, 1e-3, 1e-2, 1e-2], samples=50)
    assert len(np.unique(noise[:, 0])) == 50


def test_sensor_noise_seed_selects_the_sequence():
    a = _measurement_noise([1e-3] * 4, seed=1, samples=20)
    b = _measurement_noise([1e-3] * 4, seed=1, samples=20)
    c = _measurement_noise([1e-3] * 4, seed=2, samples=20)
    np.testing.assert_array_equal(a, b)
    assert not np.any(a == c)


# --- payload / mass mismatch ------------------------------------------------------------
@pytest.mark.parametrize("masses", [(1.0, 1.0), (1.0, 2.0), (2.5, 0.5)])
def test_masses_change_the_simulated_gravity_and_inertia(masses):
    m1, m2 = masses
    loop, sim = _started(_scenario(masses=masses))
    plant = loop.plant
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    q = np.array([0.3, -0.7])
    plant.SetPositions(ctx, q)
    # Appendix formulas (point masses at the link ends, angles from the horizontal).
    g = np.array(
        [
            (m1 + m2) * G * L1 * np.cos(q[0]) + m2 * G * L2 * np.cos(q[0] + q[1]),
            m2 * G * L2 * np.cos(q[0] + q[1]),
        ]
    )
    c2 = np.cos(q[1])
    D = np.array(
        [
            [
                (m1 + m2) * L1**2 + m2 * L2**2 + 2 * m2 * L1 * L2 * c2,
                m2 * L2**2 + m2 * L1 * L2 * c2,
            ],
            [m2 * L2**2 + m2 * L1 * L2 * c2, m2 * L2**2],
        ]
    )
    np.testing.assert_allclose(-plant.CalcGravityGeneralizedForces(ctx), g, atol=1e-12)
    np.testing.assert_allclose(plant.CalcMassMatrix(ctx), D, atol=1e-12)


def test_heavier_payload_needs_more_holding_torque():
    # The arm starts at rest, so the late mean torque tracks gravity: joint 2 holds m2 g l2
    # cos(q1 + q2) ~ m2 * 9.8, which doubles with m2.
    light = ad.simulate(_scenario(duration=4.0), "afsnc")
    heavy = ad.simulate(_scenario(duration=4.0, masses=(1.0, 2.0)), "afsnc")
    late = light.t >= 2.0
    ratio = np.abs(heavy.tau[late, 1]).mean() / np.abs(light.tau[late, 1]).mean()
    assert ratio == pytest.approx(2.0, rel=0.1)


# --- the divergence monitor ----------------------------------------------------------------
@pytest.mark.parametrize(
    "q, v, tau, joint, word",
    [
        ([0.0, np.nan], [0.0, 0.0], [0.0, 0.0], 1, "q is not finite"),
        ([0.0, 0.0], [0.0, 0.0], [np.inf, 0.0], 0, "tau is not finite"),
        ([0.0, 0.0], [0.0, -1001.0], [0.0, 0.0], 1, "|v|"),
        ([1e3 + 1, 0.0], [0.0, 0.0], [0.0, 0.0], 0, "|q|"),
        ([0.0, 0.0], [0.0, 0.0], [0.0, 2e6], 1, "|tau|"),
    ],
)
def test_first_violation_finds_the_joint(q, v, tau, joint, word):
    found = first_violation(q, v, tau)
    assert found[0] == joint and word in found[1]


def test_first_violation_accepts_the_limits_themselves():
    assert first_violation([1e3, -1e3], [1e3, 0.0], [1e6, -1e6]) is None


def _printed_at_5ms():
    scenario = load_scenario("paper-printed")
    scenario.control_period = 0.005
    scenario.duration = 3.0
    return scenario


def test_paper_printed_gains_at_5ms_diverge_within_a_second():
    with pytest.raises(ad.SimulationDiverged) as info:
        ad.simulate(_printed_at_5ms(), "afsnc")
    assert 0.0 < info.value.time < 1.0 and info.value.joint in (0, 1)


def test_cli_reports_divergence_in_one_line_without_output(tmp_path, capsys):
    path = tmp_path / "printed_5ms.yaml"
    path.write_text(
        "control_period: 0.005\nduration: 3.0\n"
        "controllers:\n  afsnc: {r: 1.6666666666666667, phi2: 3000.0}\n"
    )
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "simulation diverged at t = " in err and "joint" in err
    assert not out.exists()


# --- reproducibility -------------------------------------------------------------------------
def _noisy(disturbance_seed=0, noise_seed=0):
    return Scenario(
        duration=1.0,
        disturbance=Uniform(seed=disturbance_seed),
        faults=FaultsConfig(sensor_noise_std=np.array([1e-3, 1e-3, 1e-2, 1e-2]), seed=noise_seed),
    )


def test_same_seeds_give_bit_identical_logs():
    a = ad.simulate(_noisy(), "afsnc").arrays()
    b = ad.simulate(_noisy(), "afsnc").arrays()
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_reusing_a_simulator_gives_bit_identical_logs():
    loop = build_closed_loop(_noisy(), "nnsmac")
    simulator = Simulator(loop.diagram)
    first = run_loop(loop, simulator)
    second = run_loop(loop, simulator)
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.tau, second.tau)


@pytest.mark.parametrize("seeds", [(1, 0), (0, 1)], ids=["disturbance.seed", "faults.seed"])
def test_another_seed_changes_the_logs(seeds):
    base = ad.simulate(_noisy(), "afsnc")
    other = ad.simulate(_noisy(*seeds), "afsnc")
    assert not np.array_equal(base.q, other.q)
    assert not np.array_equal(base.tau, other.tau)


@pytest.mark.parametrize(
    "yaml", ["controllers:\n  afsnc: {k1: 1.0e300}", "controllers:\n  afsnc: {q_gain: 1.0e300}"]
)
def test_integrator_failure_from_absurd_values_is_a_divergence(tmp_path, capsys, yaml):
    # Finite but absurd gains blow the state up within one step: Drake's integrator
    # gives up ("step smaller than minimum allowed") before the per-step monitor runs.
    # (An absurd gravity is refused up front: the weight alone is beyond the torque limit.)
    path = tmp_path / "absurd.yaml"
    path.write_text("duration: 0.05\n" + yaml + "\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("afsnc-drake: error: simulation diverged")
    assert not (tmp_path / "out").exists()
