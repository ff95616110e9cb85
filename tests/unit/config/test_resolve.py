"""The resolve pass (THEORY.md section 6): a scenario is checked once into resolved values
that the builders consume, and a run parses its model once."""

import contextlib
import io

import numpy as np
import pytest

import afsnc_drake.model.plant as plant_module
from afsnc_drake.cli.app import main
from afsnc_drake.config.resolve import resolve_reference
from afsnc_drake.config.scenario import ReferenceConfig, load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.model.plant import make_plant
from afsnc_drake.model.resolve import resolve_scenario
from afsnc_drake.model.true_dynamics import surface_coefficients, true_f_samples
from afsnc_drake.systems.sources import make_reference


@pytest.fixture
def parses(monkeypatch):
    """The model files parsed (every Parser.AddModels of afsnc_drake.model.plant)."""
    calls = []

    class Counting(plant_module.Parser):
        def AddModels(self, *args, **kwargs):
            calls.append(args[0] if args else kwargs)
            return super().AddModels(*args, **kwargs)

    monkeypatch.setattr(plant_module, "Parser", Counting)
    return calls


@pytest.mark.parametrize("command, runs", [("run", 1), ("compare", 4)])
def test_each_run_parses_the_model_once(tmp_path, parses, command, runs):
    path = tmp_path / "s.yaml"
    path.write_text("duration: 0.05\n")
    argv = [command, str(path), "--out", str(tmp_path / "out")]
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(argv + (["--no-figures"] if command == "compare" else [])) == 0
    assert len(parses) == runs


def test_the_true_f_comes_from_the_loops_own_plant_and_matches_a_standalone_model():
    scenario = load_scenario("paper")
    scenario.duration = 0.2
    scenario.plant.masses = np.array([1.0, 2.0])
    loop = build_closed_loop(scenario, "afsnc")
    result = run_loop(loop)
    assert loop.f_model[0] is loop.plant  # no second model
    model = make_plant(scenario.plant)  # an independent model of the same arm
    context = model.CreateDefaultContext()
    for body, m in zip(plant_module.moving_bodies(model), [1.0, 2.0]):
        body.SetMass(context, m)
    t = result.t
    ref = scenario.reference  # qd_ddot of THEORY.md section 2, written out
    ad = (
        -np.asarray(ref.amplitude)
        * np.asarray(ref.frequency) ** 2
        * np.sin(np.outer(t, ref.frequency) + np.asarray(ref.phase))
    )
    a, b, r = surface_coefficients("afsnc", loop.controller.params)
    f = true_f_samples(model, context, result.q, result.v, result.qd, result.vd, ad, a, b, r)
    np.testing.assert_allclose(result.f, f, rtol=1e-12, atol=1e-9)


def test_the_builders_take_resolved_values_or_resolve_raw_ones_the_same_way():
    resolved = resolve_scenario(load_scenario("paper"))
    from_resolved = make_reference(resolved.reference, 2)
    from_raw = make_reference(ReferenceConfig(), 2)
    outputs = []
    for diagram in (from_resolved, from_raw):
        context = diagram.CreateDefaultContext()
        context.SetTime(0.7)
        outputs.append(diagram.GetOutputPort("desired_state").Eval(context))
    np.testing.assert_array_equal(outputs[0], outputs[1])
    with pytest.raises(ConfigError, match="reference.frequency"):
        make_reference(ReferenceConfig(frequency=np.array(-1.0)), 2)


def test_with_initial_state_checks_the_new_values():
    resolved = resolve_scenario(load_scenario("paper"))
    moved = resolved.with_initial_state(q=[0.2, -0.1])
    np.testing.assert_array_equal(moved.initial_state.q, [0.2, -0.1])
    np.testing.assert_array_equal(resolved.initial_state.q, [0.09, -0.09])  # a copy
    with pytest.raises(ConfigError, match="initial_state.q"):
        resolved.with_initial_state(q=[0.2, 1e4])


def test_a_reference_beyond_the_divergence_limits_is_refused_not_diverged():
    with pytest.raises(ConfigError) as info:
        resolve_reference(ReferenceConfig(offset=np.array(999.0), amplitude=np.array(2.0)), 2)
    assert info.value.field == "reference.amplitude"
