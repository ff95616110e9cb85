"""Arms beyond two links (issue 7): the generated point-mass arms, the joint-count checks
of a scenario, the sampled-loop gain limit, and the iiwa14 model and scenario."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from helpers.one_link import one_link_scenario, write_one_link

import afsnc_drake as ad
from afsnc_drake.cli.app import main
from afsnc_drake.config.scenario import (
    InitialState,
    NoDisturbance,
    PlantConfig,
    ReferenceConfig,
    Scenario,
    check_joint_counts,
    load_scenario,
)
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.gains import effective_inertia, sampled_loop_margin
from afsnc_drake.model.models_gen import main as gen_main
from afsnc_drake.model.models_gen import point_mass_arm_urdf
from afsnc_drake.model.plant import make_plant, moving_bodies

ROOT = Path(__file__).resolve().parents[2]
G = 9.8


# --- the 3-link arm against point-mass Jacobians derived by hand ----------------------------
def point_mass_dynamics(q, v, m, lengths, g=G):
    """M(q), C(q, v) v and g(q) of a planar chain of point masses, from the Jacobians.

    Mass i sits at p_i = sum_{j<=i} l_j (cos th_j, sin th_j) in the (x, z) plane, with
    th_j = q_1 + ... + q_j. Column k <= i of its Jacobian is
    sum_{j=k..i} l_j (-sin th_j, cos th_j); M = sum m_i J_i^T J_i; the gravity torque is
    g_k = sum_i m_i g dz_i/dq_k; and C v = sum m_i J_i^T (dJ_i/dt v) with
    dJ_i/dt v = -sum_{j<=i} l_j w_j^2 (cos th_j, sin th_j), w_j = v_1 + ... + v_j.
    """
    n = len(q)
    th, w = np.cumsum(q), np.cumsum(v)
    M, grav, bias = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    for i in range(n):
        J = np.zeros((2, n))
        for k in range(i + 1):
            for j in range(k, i + 1):
                J[:, k] += lengths[j] * np.array([-np.sin(th[j]), np.cos(th[j])])
        jdot_v = -sum(
            lengths[j] * w[j] ** 2 * np.array([np.cos(th[j]), np.sin(th[j])]) for j in range(i + 1)
        )
        M += m[i] * J.T @ J
        grav += m[i] * g * J[1]
        bias += m[i] * J.T @ jdot_v
    return M, bias, grav


@pytest.fixture(scope="module")
def three_link():
    plant = make_plant(PlantConfig(model="models/three_link_arm.urdf"))
    return plant, plant.CreateDefaultContext()


def _states(count=10, n=3, seed=3):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)) for _ in range(count)]


@pytest.mark.parametrize("q, v", _states())
def test_three_link_mass_matrix_matches_jacobians(three_link, q, v):
    plant, context = three_link
    plant.SetPositions(context, q)
    M, _, _ = point_mass_dynamics(q, v, [1, 1, 1], [1, 1, 1])
    np.testing.assert_allclose(plant.CalcMassMatrix(context), M, atol=1e-12)


@pytest.mark.parametrize("q, v", _states())
def test_three_link_gravity_matches_jacobians(three_link, q, v):
    plant, context = three_link
    plant.SetPositions(context, q)
    _, _, grav = point_mass_dynamics(q, v, [1, 1, 1], [1, 1, 1])
    # Drake writes gravity on the right-hand side.
    np.testing.assert_allclose(-plant.CalcGravityGeneralizedForces(context), grav, atol=1e-12)


@pytest.mark.parametrize("q, v", _states())
def test_three_link_bias_matches_jacobians(three_link, q, v):
    plant, context = three_link
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    _, bias, _ = point_mass_dynamics(q, v, [1, 1, 1], [1, 1, 1])
    np.testing.assert_allclose(plant.CalcBiasTerm(context), bias, atol=1e-12)


@pytest.mark.parametrize("q, v", _states(count=4, n=5, seed=5))
def test_five_link_mass_matrix_and_gravity(q, v):
    plant = make_plant(PlantConfig(model="models/five_link_arm.urdf"))
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    M, _, grav = point_mass_dynamics(q, v, [0.5] * 5, [0.5] * 5)
    np.testing.assert_allclose(plant.CalcMassMatrix(context), M, atol=1e-12)
    np.testing.assert_allclose(-plant.CalcGravityGeneralizedForces(context), grav, atol=1e-12)


# --- the generator ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name, args",
    [
        ("three_link_arm", ["3", "--name", "three_link_arm"]),
        ("five_link_arm", ["5", "--mass", "0.5", "--length", "0.5", "--name", "five_link_arm"]),
    ],
)
def test_shipped_urdfs_are_the_generators_output(tmp_path, name, args):
    out = tmp_path / f"{name}.urdf"
    assert gen_main(args + ["--out", str(out)]) == 0
    shipped = ROOT / "afsnc_drake" / "models" / f"{name}.urdf"
    assert out.read_text() == shipped.read_text()


@pytest.mark.parametrize("n", [1, 4, 7])
def test_generated_arm_is_fully_actuated_with_n_joints(tmp_path, n):
    path = tmp_path / "arm.urdf"
    path.write_text(point_mass_arm_urdf(n, masses=0.7, lengths=0.4))
    plant = make_plant(PlantConfig(model=str(path)))
    assert (plant.num_positions(), plant.num_velocities(), plant.num_actuators()) == (n, n, n)
    assert plant.CalcTotalMass(plant.CreateDefaultContext()) == pytest.approx(0.7 * n)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(num_links=0), "num_links"),
        (dict(num_links=3, masses=[1, 1]), "masses"),
        (dict(num_links=2, lengths=-1.0), "lengths"),
    ],
)
def test_generator_rejects_bad_input_naming_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        point_mass_arm_urdf(**kwargs)
    assert info.value.field == field


# --- scenarios for n joints: broadcasting and length errors --------------------------------
def _three_link_scenario(**changes):
    base = Scenario(
        name="t3",
        duration=0.5,
        plant=PlantConfig(model=str(ROOT / "models" / "three_link_arm.urdf")),
        initial_state=InitialState(q=np.array([0.05, -0.05, 0.02])),
        reference=ReferenceConfig(phase=np.array(0.0)),
        disturbance=NoDisturbance(),
    )
    return dataclasses.replace(base, **changes)


def test_scalars_broadcast_to_three_joints():
    result = ad.simulate(_three_link_scenario(), "afsnc")
    assert result.q.shape == (101, 3)
    # reference: qd = 0.1 sin(0.5 t) on every joint (scalar amplitude, frequency, phase 0)
    np.testing.assert_allclose(
        result.qd, 0.1 * np.sin(0.5 * result.t)[:, None] * np.ones(3), atol=1e-12
    )


@pytest.mark.parametrize(
    "changes, field",
    [
        (dict(initial_state=InitialState(q=np.array([0.1, 0.2]))), "initial_state.q"),
        (
            dict(
                reference=ReferenceConfig(
                    amplitude=np.array([0.1, 0.1, 0.1, 0.1]), phase=np.array(0.0)
                )
            ),
            "reference.amplitude",
        ),
        (
            dict(
                plant=PlantConfig(
                    model=str(ROOT / "models" / "three_link_arm.urdf"),
                    viscous_friction=np.array([0.1, 0.1]),
                )
            ),
            "plant.viscous_friction",
        ),
    ],
)
def test_wrong_length_names_the_field(changes, field):
    with pytest.raises(ConfigError) as info:
        ad.build_closed_loop(_three_link_scenario(**changes), "afsnc")
    assert info.value.field == field
    assert "3 numbers" in info.value.message


def test_a_two_joint_default_left_in_place_is_called_a_default():
    scenario = _three_link_scenario(reference=ReferenceConfig())  # phase (pi/2, 0)
    with pytest.raises(ConfigError) as info:
        check_joint_counts(scenario, 3)
    assert info.value.field == "reference.phase"
    assert "default for the 2-joint paper arm" in info.value.message


def test_controller_gain_of_wrong_length_names_the_field():
    params = ad.default_params("smc")
    params.k1 = np.array([15.0, 15.0])
    scenario = _three_link_scenario(
        controllers=dataclasses.replace(Scenario().controllers, smc=params)
    )
    with pytest.raises(ConfigError) as info:
        ad.build_closed_loop(scenario, "smc")
    assert info.value.field == "controllers.smc.k1"


def test_cli_reports_a_wrong_length_in_one_line(tmp_path, capsys):
    yaml = tmp_path / "bad.yaml"
    yaml.write_text(
        "plant: {model: models/three_link_arm.urdf}\n"
        "initial_state: {q: [0.0, 0.0, 0.0]}\nreference: {phase: 0.0}\n"
        "disturbance: !NoDisturbance {}\n"
        "controllers: {afsnc: {k2: [1.0, 1.0]}}\n"
    )
    assert main(["run", str(yaml), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "controllers.afsnc.k2" in err
    assert not (tmp_path / "out").exists()


def test_cli_runs_the_three_link_scenario(tmp_path):
    text = (ROOT / "scenarios" / "three_link.yaml").read_text()
    yaml = tmp_path / "three_link_short.yaml"
    yaml.write_text(text.replace("duration: 20.0", "duration: 1.0"))
    assert main(["run", str(yaml), "--controller", "smc", "--out", str(tmp_path)]) == 0
    log = np.load(tmp_path / "log.npz")
    assert log["q"].shape == (201, 3) and np.all(np.isfinite(log["tau"]))


# --- the sampled-loop limit K T / I < 2 ----------------------------------------------------
def _one_link_regulation(tmp_path, a):
    """The 1-link point mass of tests/helpers/one_link.py for 1 s, without delay."""
    return ad.simulate(one_link_scenario(write_one_link(tmp_path), a, duration=1.0), "smc")


@pytest.mark.parametrize("a, stable", [(1.8, True), (2.2, False)])
def test_sampled_loop_is_stable_iff_k_t_over_i_below_two(tmp_path, a, stable):
    # Jury's test on the ZOH double integrator under tau = K (edot + Lambda e):
    # 1 + trace + det = 4 - 2a > 0, i.e. a = K T / I < 2 (Lambda T = 0.1 keeps det < 1).
    if stable:
        result = _one_link_regulation(tmp_path, a)
        assert np.abs(result.q[-20:, 0]).max() < 1e-3
    else:
        # The growing oscillation passes |v| = 1e3 rad/s and the divergence monitor
        # stops the run (afsnc_drake.systems.monitor).
        with pytest.raises(ad.SimulationDiverged):
            _one_link_regulation(tmp_path, a)


def test_sampled_loop_margin_of_one_joint_is_k_t_over_i():
    assert sampled_loop_margin([[0.08]], 10.0, 0.005) == pytest.approx(10.0 * 0.005 / 0.08)


def test_effective_inertia_is_one_over_the_inverse_diagonal():
    M = np.array([[2.0, 1.0], [1.0, 1.0]])  # inverse [[1, -1], [-1, 2]]
    np.testing.assert_allclose(effective_inertia(M), [1.0, 0.5])


# --- the iiwa14 --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def iiwa():
    return make_plant(PlantConfig(model="models/iiwa14.urdf", gravity=9.81))


def test_iiwa_has_seven_actuated_joints_with_the_data_sheet_torques(iiwa):
    assert iiwa.num_velocities() == 7
    limits = [iiwa.get_joint_actuator(i).effort_limit() for i in iiwa.GetJointActuatorIndices()]
    assert limits == [320, 320, 176, 176, 110, 40, 40]


def test_iiwa_reach_is_the_data_sheet_sum(iiwa):
    # Zero configuration stands straight up: flange at 0.36 + 0.42 + 0.40 + 0.126 m.
    context = iiwa.CreateDefaultContext()
    link7 = iiwa.GetBodyByName("link7").body_frame()  # the flange is 0.045 m along
    z = iiwa.CalcPointsPositions(context, link7, [[0], [0], [0.045]], iiwa.world_frame())[2, 0]
    assert z == pytest.approx(1.306, abs=1e-12)


def test_iiwa_moving_bodies_have_the_identified_link_masses(iiwa):
    masses = [3.94781, 4.50275, 2.45520, 2.61155, 3.410, 3.38795, 0.35432]
    context = iiwa.CreateDefaultContext()
    bodies = moving_bodies(iiwa)
    assert [b.name() for b in bodies] == [f"link{i}" for i in range(1, 8)]
    np.testing.assert_allclose([b.get_mass(context) for b in bodies], masses)


def test_iiwa_scenario_tracks_under_afsnc():
    scenario = load_scenario(str(ROOT / "scenarios" / "iiwa14.yaml"))
    scenario.duration = 4.0
    result = ad.simulate(scenario, "afsnc")
    # An arm that stayed at rest would have RMS error 0.25 / sqrt(2) = 0.177 rad on every
    # joint; after the 2 s in which the network learns gravity (the rms_late window),
    # AFSNC must do at least 20 times better.
    rms = np.asarray(result.metrics["rms_late"])
    assert np.all(rms < 0.177 / 20)
    assert np.all(np.asarray(result.metrics["peak_tau"]) < [320, 320, 176, 176, 110, 40, 40])


# --- models the loop must accept or reject -------------------------------------------------
def _reorder_transmissions(urdf, order):
    head, _, rest = urdf.partition("  <transmission")
    blocks = ["  <transmission" + b for b in rest.split("  <transmission")]
    blocks[-1] = blocks[-1].replace("</robot>\n", "")
    return head + "".join(blocks[i] for i in order) + "</robot>\n"


def test_actuators_declared_out_of_joint_order_give_the_same_run(tmp_path):
    urdf = point_mass_arm_urdf(3)
    (tmp_path / "in_order.urdf").write_text(urdf)
    (tmp_path / "reversed.urdf").write_text(_reorder_transmissions(urdf, [2, 1, 0]))
    plant = make_plant(PlantConfig(model=str(tmp_path / "reversed.urdf")))
    # actuator k drives joint 3 - k: the actuation matrix is the reversal permutation
    np.testing.assert_array_equal(plant.MakeActuationMatrix(), np.eye(3)[::-1])
    runs = [
        ad.simulate(_three_link_scenario(plant=PlantConfig(model=str(tmp_path / name))), "afsnc")
        for name in ("in_order.urdf", "reversed.urdf")
    ]
    np.testing.assert_allclose(runs[1].q, runs[0].q, atol=1e-12)
    np.testing.assert_allclose(runs[1].tau, runs[0].tau, atol=1e-9)


def test_an_under_actuated_model_is_rejected_naming_plant_model(tmp_path):
    urdf = _reorder_transmissions(point_mass_arm_urdf(3), [0, 1])  # joint 3 unactuated
    (tmp_path / "under.urdf").write_text(urdf)
    with pytest.raises(ConfigError) as info:
        ad.build_closed_loop(
            _three_link_scenario(plant=PlantConfig(model=str(tmp_path / "under.urdf"))), "afsnc"
        )
    assert info.value.field == "plant.model"
    assert "2 actuators" in info.value.message


def test_meshcat_draws_every_iiwa_link():
    from afsnc_drake.views.meshcat import simulate_in_meshcat, start_meshcat

    scenario = load_scenario(str(ROOT / "scenarios" / "iiwa14.yaml"))
    scenario.duration = 0.1
    meshcat = start_meshcat()
    simulate_in_meshcat(scenario, ["afsnc"], meshcat, rate=0.0, live=False)
    for link in ["link0"] + [f"link{i}" for i in range(1, 8)]:
        assert meshcat.HasPath(f"/drake/afsnc/actual/iiwa14/{link}"), link
