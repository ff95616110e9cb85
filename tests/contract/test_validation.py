"""Bad input (THEORY.md section 6): every class gives one ConfigError naming the field path,
the command line prints it in one line with exit status 2 and writes nothing; inputs that
run but not as written (a URDF effort limit Drake clamps at) get a one-line warning."""

import time

import numpy as np
import pytest
from helpers.bad_inputs import BAD_INPUTS, alias_bomb, try_bad_input

from afsnc_drake.config.resolved import ResolvedScenario
from afsnc_drake.config.scenario import Scenario, Uniform, load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.model.resolve import validate_scenario

REFUSED = [c for c in BAD_INPUTS if c.expect == 2]
WARNED = [c for c in BAD_INPUTS if c.expect == 0]


@pytest.mark.parametrize("case", REFUSED, ids=[c.what for c in REFUSED])
def test_cli_names_the_field_in_one_line_and_exits_2(tmp_path, case):
    status, err, _ = try_bad_input(case, tmp_path)
    assert status == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"afsnc-drake: error: {case.field}: ")


@pytest.mark.parametrize("case", WARNED, ids=[c.what for c in WARNED])
def test_cli_warns_in_one_line_naming_the_field_and_runs(tmp_path, case):
    status, err, out_exists = try_bad_input(case, tmp_path)
    warnings = [line for line in err.splitlines() if line.strip()]
    assert status == 0 and out_exists
    assert warnings and all(line.startswith("afsnc-drake: warning: ") for line in warnings)
    assert any(f" {case.field}: " in line for line in warnings)


@pytest.mark.parametrize("case", REFUSED[::7], ids=[c.what for c in REFUSED[::7]])
def test_cli_writes_no_output_for_bad_input(tmp_path, case):
    _, _, out_exists = try_bad_input(case, tmp_path)
    assert not out_exists


def _with(**changes):
    """The paper scenario with dotted-path fields replaced (``plant.gravity=...``)."""
    scenario = Scenario()
    for path, value in changes.items():
        *parents, name = path.split("__")
        obj = scenario
        for p in parents:
            obj = getattr(obj, p)
        setattr(obj, name, value)
    return scenario


# Mistakes only the Python API can make (YAML types are checked while loading).
PYTHON_CASES = [
    ({"duration": None}, "duration"),
    ({"duration": "20"}, "duration"),
    ({"control_period": True}, "control_period"),
    ({"name": 3}, "name"),
    ({"plant": "arm.urdf"}, "plant"),
    ({"plant__model": None}, "plant.model"),
    ({"plant__gravity": float("inf")}, "plant.gravity"),
    ({"plant__masses": [1.0, float("nan")]}, "plant.masses"),
    ({"initial_state__q": np.array([0.0, np.inf])}, "initial_state.q"),
    ({"reference__amplitude": "big"}, "reference.amplitude"),
    ({"disturbance": "sine"}, "disturbance"),
    ({"disturbance": Uniform(seed=1.5)}, "disturbance.seed"),
    ({"faults": None}, "faults"),
    ({"faults__seed": True}, "faults.seed"),
    ({"faults__effectiveness": np.array([1.0, -0.1])}, "faults.effectiveness"),
    ({"controllers__nnsmc": {"k1": 15}}, "controllers.nnsmc"),
    ({"controllers__afsnc__q_gain": np.array([20.0, 0.0])}, "controllers.afsnc.q_gain"),
    ({"controllers__nnsmac__num_centers": True}, "controllers.nnsmac.num_centers"),
    ({"controllers__smc__xi0": -1.0}, "controllers.smc.xi0"),
    ({"controllers__afsnc__gamma_xi": -1.0}, "controllers.afsnc.gamma_xi"),
    ({"controllers__afsnc__k1": [[1.0, 2.0]]}, "controllers.afsnc.k1"),
]


@pytest.mark.parametrize("changes, field", PYTHON_CASES, ids=[f for _, f in PYTHON_CASES])
def test_validate_scenario_names_the_field(changes, field):
    with pytest.raises(ConfigError) as info:
        validate_scenario(_with(**changes))
    assert info.value.field == field


def test_validate_scenario_returns_the_resolved_scenario():
    resolved = validate_scenario(load_scenario("paper"))
    assert isinstance(resolved, ResolvedScenario)
    assert resolved.num_joints == 2 and resolved.num_samples == 4000
    assert validate_scenario(load_scenario("paper-printed")).num_joints == 2
    # Per-joint values broadcast, read-only (the dataclass is frozen, its arrays too).
    np.testing.assert_array_equal(resolved.reference.amplitude, [0.1, 0.1])
    np.testing.assert_array_equal(resolved.controllers["smc"].k2, [35.0, 35.0])
    assert resolved.model.joint_names == ("joint1", "joint2")
    with pytest.raises(ValueError):
        resolved.initial_state.q[0] = 1.0
    with pytest.raises(AttributeError):
        resolved.duration = 1.0


def test_simulate_validates_before_building():
    # A bad gain of a controller other than the one run still stops simulate.
    scenario = _with(controllers__smc__k2=np.array(-1.0))
    with pytest.raises(ConfigError, match=r"controllers\.smc\.k2"):
        simulate(scenario, "afsnc")


@pytest.mark.parametrize(
    "text",
    ["faults: {sensor_noise_std: [1e-3, 1e-3, 1e-2, 1e-2]}", "initial_state: {v: [1.0e2, 0]}"],
)
def test_yaml_exponent_notation_is_a_number(tmp_path, text):
    # Untyped YAML 1.1 reads 1e-3 as a string; the schema check must not reject it.
    path = tmp_path / "s.yaml"
    path.write_text(text + "\n")
    validate_scenario(load_scenario(path))


def test_optional_list_fields_load_from_yaml(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        "plant: {masses: [1.0, 2.0]}\nfaults: {torque_limit: [40, 15], "
        "sensor_noise_std: [0.001, 0.001, 0.01, 0.01]}\n"
    )
    scenario = load_scenario(path)
    np.testing.assert_array_equal(scenario.plant.masses, [1.0, 2.0])
    np.testing.assert_array_equal(scenario.faults.torque_limit, [40.0, 15.0])
    np.testing.assert_array_equal(scenario.faults.sensor_noise_std, [1e-3, 1e-3, 1e-2, 1e-2])


def test_an_explicit_empty_mapping_is_the_default_scenario(tmp_path):
    path = tmp_path / "defaults.yaml"
    path.write_text("{}  # all defaults\n")
    scenario = load_scenario(path)
    assert scenario.duration == 20.0 and scenario.name == "defaults"


def test_a_duplicate_key_is_named_with_both_lines(tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text("plant:\n  gravity: 9.8\n  masses: [1, 1]\n  gravity: 5.0\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == "plant.gravity"
    assert "lines 2 and 4" in info.value.message


def test_anchors_and_merges_still_work(tmp_path):
    # Aliases are YAML's own reuse (the iiwa scenario gives its gains to all four kinds):
    # only duplicate explicit keys are refused, not keys a merge brings in.
    path = tmp_path / "anchors.yaml"
    path.write_text(
        "_gains: &gains {k1: 12.0, k2: 2.0}\n"
        "controllers:\n  smc: *gains\n  afsnc: {<<: *gains, k1: 8.0}\n"
    )
    scenario = load_scenario(path)
    assert float(scenario.controllers.smc.k1) == 12.0
    assert float(scenario.controllers.afsnc.k1) == 8.0
    assert float(scenario.controllers.afsnc.k2) == 2.0


def test_an_alias_bomb_is_refused_fast_with_a_short_message(tmp_path):
    # 9^9 numbers behind the alias: formatting it would need gigabytes.
    path = tmp_path / "bomb.yaml"
    path.write_text(alias_bomb() + "controllers:\n  afsnc: {k1: *l8}\n")
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert time.perf_counter() - t0 < 5.0
    assert info.value.field == "controllers.afsnc.k1"
    assert len(str(info.value)) < 200


def test_a_duration_that_is_not_a_whole_number_of_periods_names_both_choices():
    with pytest.raises(ConfigError) as info:
        validate_scenario(_with(duration=0.012))
    assert info.value.field == "duration"
    assert "2.4 periods" in info.value.message and "0.01 or 0.015" in info.value.message


@pytest.mark.parametrize(
    "text", ["'a b': 1\n", "controllers:\n  '{x y}': 1\n", "duration: 1\n'd  e': 2\n"]
)
def test_a_key_that_is_not_a_plain_name_is_quoted_and_its_section_named(tmp_path, text):
    # (found by the generated test: the field of the error held the key's spaces)
    path = tmp_path / "odd.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert " " not in info.value.field and "unknown key '" in info.value.message


@pytest.mark.parametrize(
    "friction, words",
    [
        ([0.0, 3000.0], r"3000 N m on joint 2 .* too stiff .* at most 1.01e\+03 N m"),
        ([1e300, 0.0], "beyond the divergence check's torque limit"),
    ],
)
def test_coulomb_friction_the_integrator_cannot_step_is_refused(friction, words):
    # From ~1.5e4 rad/s^2 per unit of inertia the error control fails at its minimum step
    # (paper arm, joint 2: effective inertia 0.202 kg m^2), which was reported as diverged.
    with pytest.raises(ConfigError, match=words) as info:
        validate_scenario(_with(plant__coulomb_friction=np.array(friction)))
    assert info.value.field == "plant.coulomb_friction"


def test_a_discrete_plant_takes_the_coulomb_friction_a_continuous_one_cannot():
    scenario = _with(plant__coulomb_friction=np.array([0.0, 3000.0]))
    scenario.plant.time_step = 0.001
    assert validate_scenario(scenario).plant.coulomb_friction.tolist() == [0.0, 3000.0]


def test_a_width_whose_square_underflows_is_refused():
    # (found by the generated test: 2 width^2 = 0 made the features divide by zero)
    with pytest.raises(ConfigError, match="must be > 1e-154") as info:
        validate_scenario(_with(controllers__smc__width=2.2250738585e-313))
    assert info.value.field == "controllers.smc.width"


def test_a_huge_width_is_accepted_without_overflow():
    # (found by the generated test: width ** 2 raised OverflowError; 1/(2 w^2) is then 0)
    resolved = validate_scenario(_with(controllers__nnsmc__width=1.14530623951932e275))
    assert resolved.controllers["nnsmc"].width == 1.14530623951932e275
