"""The one YAML loader (afsnc_drake/config/loader.py) for every file kind: scenario, sweep,
tune, suite and gains files are refused the same way, each error naming its field path."""

import json

import pytest

from afsnc_drake.config.loader import MAX_DOCUMENT_BYTES
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.evaluate_suite import load_gains, load_suite
from afsnc_drake.studies.sweep.study import load_sweep
from afsnc_drake.studies.tune_config import load_tune

LOADERS = {
    "scenario": load_scenario,
    "sweep": load_sweep,
    "tune": load_tune,
    "suite": load_suite,
    "gains": load_gains,
}


def _named(what, field):
    """The field an error names: a gains file is given as ``--gains``, so its errors name
    the option (and the field inside the file after it)."""
    if what != "gains":
        return field
    return "--gains" if field == "gains" else f"--gains {field}"


def _refused(tmp_path, what, text):
    path = tmp_path / f"{what}.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    with pytest.raises(ConfigError) as info:
        LOADERS[what](path)
    assert "\n" not in str(info.value)
    return info.value


@pytest.mark.parametrize("what", list(LOADERS))
def test_a_nul_byte_is_one_line_naming_the_file(tmp_path, what):
    err = _refused(tmp_path, what, b"duration: 1.0\x00\n")
    assert err.field == _named(what, what) and "U+0000" in err.message and "line 1" in err.message


@pytest.mark.parametrize("what", list(LOADERS))
def test_text_that_is_not_utf8_is_refused(tmp_path, what):
    err = _refused(tmp_path, what, b"name: \xff\xfe\n")
    assert err.field == _named(what, what) and "UTF-8" in err.message


@pytest.mark.parametrize("what", list(LOADERS))
def test_an_empty_file_is_refused(tmp_path, what):
    err = _refused(tmp_path, what, "# nothing but a comment\n")
    assert err.field == _named(what, what) and "is empty" in err.message


@pytest.mark.parametrize(
    ("what", "key"), [("tune", "training"), ("suite", "scenarios"), ("gains", "controllers")]
)
def test_a_file_without_what_its_kind_needs_is_refused(tmp_path, what, key):
    err = _refused(tmp_path, what, "{}\n")
    assert err.field == _named(what, key) and f"is required in a {what} file" in err.message


@pytest.mark.parametrize(
    ("what", "text", "field"),
    [
        ("tune", "training:\n  duration: 4.0\n  duration: 5.0\n", "training.duration"),
        ("tune", "budget: 3\nbudget: 4\ntraining: {}\n", "budget"),
        ("suite", "scenarios: [paper]\nfirst_seed: 1\nfirst_seed: 2\n", "first_seed"),
        ("gains", "controllers:\n  afsnc: {k1: 1.0, k1: 2.0}\n", "controllers.afsnc.k1"),
        ("sweep", "grid: {controller.k1: [1]}\nseeds: [0]\nseeds: [1]\n", "seeds"),
    ],
)
def test_a_duplicate_key_is_refused_at_any_depth(tmp_path, what, text, field):
    err = _refused(tmp_path, what, text)
    assert err.field == _named(what, field) and "appears twice" in err.message


@pytest.mark.parametrize(
    ("what", "text", "field"),
    [
        ("tune", "training: {duration: heavy}\n", "training.duration"),
        ("tune", "training: {}\nobjective: {torque_weight: heavy}\n", "objective.torque_weight"),
        ("tune", "training: {}\nbudget: many\n", "budget"),
        ("tune", "training: {seeds: [0, x]}\n", "training.seeds"),
        ("suite", "scenarios: [paper]\nfirst_seed: 1.5\n", "first_seed"),
        ("suite", "scenarios: paper\n", "scenarios"),
        ("sweep", "num_seeds: two\n", "num_seeds"),
    ],
)
def test_a_value_of_the_wrong_type_names_its_field(tmp_path, what, text, field):
    err = _refused(tmp_path, what, text)
    assert err.field == field and "must be" in err.message


@pytest.mark.parametrize(
    ("what", "text", "field"),
    [
        ("tune", "training: {scenarios: [paper], speed: 2}\n", "training.speed"),
        ("tune", "training: {}\nbudgets: 3\n", "budgets"),
        ("suite", "scenarios: [paper]\nseeds: [1]\n", "seeds"),
    ],
)
def test_an_unknown_key_names_its_field(tmp_path, what, text, field):
    err = _refused(tmp_path, what, text)
    assert err.field == field and "unknown key" in err.message


@pytest.mark.parametrize("what", ["tune", "suite"])
def test_a_file_too_large_is_refused_before_it_is_parsed(tmp_path, what):
    err = _refused(tmp_path, what, "# " + "x" * MAX_DOCUMENT_BYTES + "\n")
    assert err.field == what and "bytes" in err.message


def test_a_malformed_best_json_is_one_line(tmp_path):
    (tmp_path / "gains.yaml").write_text("controllers:\n  afsnc: {k1: 30.0}\n")
    for text in ("{not json", "[1, 2]", '{"gains_scenario": 3}'):
        (tmp_path / "gains.json").write_text(text)
        with pytest.raises(ConfigError) as info:
            load_gains(tmp_path / "gains.yaml")
        assert info.value.field == "--gains" and "gains.json" in info.value.message
    (tmp_path / "gains.json").write_text(
        json.dumps({"gains_scenario": "paper", "training": {"scenarios": [], "seeds": []}})
    )
    assert load_gains(tmp_path / "gains.yaml")[0] == {"afsnc": {"k1": 2.0}}


# --- the constraints beside the fields ---------------------------------------------------
def test_the_constraints_survive_yaml_load_and_dump(tmp_path):
    import dataclasses

    from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

    from afsnc_drake.config.constraints import constraint_of
    from afsnc_drake.config.params import ControllerParams, ResolvedParams

    loaded = yaml_load_typed(schema=ControllerParams, data="k1: [1.0, 2.0]\n")
    assert "k1: [1.0, 2.0]" in yaml_dump_typed(loaded)
    for f in dataclasses.fields(loaded):
        assert constraint_of(f) is not None, f.name
    assert [constraint_of(f) for f in dataclasses.fields(ResolvedParams)] == [
        constraint_of(f) for f in dataclasses.fields(ControllerParams)
    ]


def test_the_walker_names_the_full_path_of_a_nested_field():
    from afsnc_drake.config.constraints import check_fields
    from afsnc_drake.config.params import ControllerParams, resolve_params

    with pytest.raises(ConfigError) as info:
        resolve_params(ControllerParams(k2=[1.0, -1.0]), 2, "controllers.smc")
    assert str(info.value) == "controllers.smc.k2: must be > 0 (one per joint), got [1, -1]"
    with pytest.raises(ValueError, match="number of joints"):
        check_fields(ControllerParams(), "p")


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("budget: 1000000000\n", "budget"),
        ("batch: 1000000000\n", "batch"),
        ("seed: 1099511627776\n", "seed"),
        ("objective: {failure_cost: 0.0}\n", "objective.failure_cost"),
    ],
)
def test_a_tune_of_absurd_size_is_refused_naming_the_field(tmp_path, text, field):
    err = _refused(tmp_path, "tune", "training: {scenarios: [paper]}\n" + text)
    assert err.field == field and "must be" in err.message


def test_a_short_training_run_says_why_it_is_refused(tmp_path):
    err = _refused(tmp_path, "tune", "training: {duration: 1.0}\n")
    assert str(err) == (
        "training.duration: must be >= 3, got 1 (chattering is measured over t >= 2 s)"
    )


def test_a_suite_seed_beyond_the_seed_range_is_refused(tmp_path):
    err = _refused(tmp_path, "suite", "scenarios: [paper]\nfirst_seed: 1099511627776\n")
    assert err.field == "first_seed"
