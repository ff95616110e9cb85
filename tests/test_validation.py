"""Bad input (THEORY.md section 6): every class gives one ConfigError naming the field path,
the command line prints it in one line with exit status 2 and writes nothing."""

import numpy as np
import pytest
from bad_inputs import BAD_INPUTS, try_bad_input

from afsnc_drake import ConfigError, simulate
from afsnc_drake.scenario import Scenario, Uniform, load_scenario
from afsnc_drake.validation import validate_scenario


@pytest.mark.parametrize("case", BAD_INPUTS, ids=[c.what for c in BAD_INPUTS])
def test_cli_names_the_field_in_one_line_and_exits_2(tmp_path, case):
    status, err, _ = try_bad_input(case, tmp_path)
    assert status == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"afsnc-drake: error: {case.field}: ")


@pytest.mark.parametrize("case", BAD_INPUTS[::7], ids=[c.what for c in BAD_INPUTS[::7]])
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
]


@pytest.mark.parametrize("changes, field", PYTHON_CASES, ids=[f for _, f in PYTHON_CASES])
def test_validate_scenario_names_the_field(changes, field):
    with pytest.raises(ConfigError) as info:
        validate_scenario(_with(**changes))
    assert info.value.field == field


def test_validate_scenario_accepts_the_presets_and_counts_joints():
    assert validate_scenario(load_scenario("paper")) == 2
    assert validate_scenario(load_scenario("paper-printed")) == 2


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


def test_comment_only_yaml_is_the_default_scenario(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("# nothing here\n")
    scenario = load_scenario(path)
    assert scenario.duration == 20.0 and scenario.name == "empty"


@pytest.mark.parametrize(
    "argv, word",
    [
        (["run", "--controller", "pid"], "--controller"),
        (["run", "--rate", "fast"], "--rate"),
        ([], "command"),
        (["compare", "--bogus"], "--bogus"),
    ],
)
def test_cli_usage_errors_are_one_line_with_exit_2(capsys, argv, word):
    from afsnc_drake.cli import main

    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert err.count("\n") == 1 and word in err and err.startswith("afsnc-drake")
