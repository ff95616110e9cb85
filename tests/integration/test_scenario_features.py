"""The scenario features of THEORY.md section 13: the minimum-jerk reference, the step
disturbance and the payload change mid-run (YAML, sources, the closed loop, validation).
Expected values are computed here from the formulas, not by the library."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from afsnc_drake.config.scenario import (
    MinimumJerk,
    NoDisturbance,
    PayloadChange,
    ReferenceConfig,
    Scenario,
    Sinusoidal,
    Step,
    load_scenario,
)
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.model.resolve import validate_scenario
from afsnc_drake.systems.sources import make_disturbance, make_reference


def _write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _min_jerk_by_hand(t, start, goal, t0, duration):
    """qd, vd, ad of the minimum-jerk move from the quintic's closed form."""
    u = np.clip((t - t0) / duration, 0.0, 1.0)
    inside = (t > t0) & (t < t0 + duration)
    d = np.asarray(goal) - np.asarray(start)
    qd = start + d * (10 * u**3 - 15 * u**4 + 6 * u**5)
    vd = np.where(inside, d * (30 * u**2 - 60 * u**3 + 30 * u**4) / duration, 0.0)
    ad = np.where(inside, d * (60 * u - 180 * u**2 + 120 * u**3) / duration**2, 0.0)
    return qd, vd, ad


def _eval(diagram, port, t):
    context = diagram.CreateDefaultContext()
    context.SetTime(t)
    return diagram.GetOutputPort(port).Eval(context)


def test_yaml_tags_load_and_untagged_reference_is_the_sinusoid(tmp_path):
    sc = load_scenario(
        _write(
            tmp_path,
            "reference: !MinimumJerk {start: [0.0, 0.1], goal: [0.5, -0.3], "
            "start_time: 0.5, move_time: 1.5}\n"
            "disturbance: !Step {before: [0.5, 0.5], after: [2.0, 1.0], time: 3.0}\n"
            "plant: {payload_change: {time: 4.0, masses: [1.0, 2.0]}}\n",
        )
    )
    assert isinstance(sc.reference, MinimumJerk)
    assert sc.reference.goal.tolist() == [0.5, -0.3] and sc.reference.move_time == 1.5
    assert isinstance(sc.disturbance, Step) and sc.disturbance.time == 3.0
    assert sc.plant.payload_change.masses.tolist() == [1.0, 2.0]
    assert isinstance(load_scenario("paper").reference, ReferenceConfig)
    plain = load_scenario(_write(tmp_path, "reference: {amplitude: 0.2}\n", "plain.yaml"))
    assert isinstance(plain.reference, ReferenceConfig) and float(plain.reference.amplitude) == 0.2


def test_minimum_jerk_source_matches_the_quintic():
    cfg = MinimumJerk(
        start=np.array([0.0, 0.2]), goal=np.array([0.5, -0.3]), start_time=0.5, move_time=1.5
    )
    ref = make_reference(cfg, 2)
    for t in (0.0, 0.3, 0.5, 0.9, 1.25, 1.7, 2.0, 3.0):
        qd, vd, ad = _min_jerk_by_hand(t, cfg.start, cfg.goal, 0.5, 1.5)
        np.testing.assert_allclose(
            _eval(ref, "desired_state", t), np.concatenate([qd, vd]), atol=1e-12
        )
        np.testing.assert_allclose(_eval(ref, "desired_acceleration", t), ad, atol=1e-11)


def test_step_disturbance_source_steps_at_its_time():
    cfg = Step(before=np.array([0.5, 0.4]), after=np.array([2.0, -1.0]), time=3.0)
    dist, sources = make_disturbance(cfg, 2)
    assert sources == []
    for t, expected in (
        (0.0, [0.5, 0.4]),
        (2.999, [0.5, 0.4]),
        (3.0, [2.0, -1.0]),
        (40.0, [2.0, -1.0]),
    ):
        np.testing.assert_array_equal(_eval(dist, "disturbance", t), expected)
    at_zero, _ = make_disturbance(Step(before=np.array(1.0), after=np.array(7.0), time=0.0), 2)
    np.testing.assert_array_equal(_eval(at_zero, "disturbance", 0.0), [7.0, 7.0])


def _run(scenario, kind="afsnc", true_f=False):
    loop = build_closed_loop(scenario, kind)
    return run_loop(loop, Simulator(loop.diagram), true_f=true_f)


def test_closed_loop_logs_the_minimum_jerk_reference():
    sc = dataclasses.replace(
        Scenario(),
        duration=2.5,
        reference=MinimumJerk(
            start=np.array([0.0, 0.0]), goal=np.array([0.4, -0.2]), start_time=0.5, move_time=1.0
        ),
        initial_state=dataclasses.replace(Scenario().initial_state, q=np.zeros(2)),
    )
    r = _run(sc)
    qd, vd, _ = _min_jerk_by_hand(r.t[:, None], sc.reference.start, sc.reference.goal, 0.5, 1.0)
    np.testing.assert_allclose(r.qd, qd, atol=1e-12)
    np.testing.assert_allclose(r.vd, vd, atol=1e-12)


def test_a_step_that_does_not_step_equals_a_constant_disturbance():
    const = Sinusoidal(
        offset=np.array([0.7, 0.3]),
        amplitude=np.array(0.0),
        frequency=np.array(1.0),
        phase=np.array(0.0),
    )
    flat = Step(before=np.array([0.7, 0.3]), after=np.array([0.7, 0.3]), time=0.5)
    a = _run(dataclasses.replace(Scenario(), duration=1.0, disturbance=const))
    b = _run(dataclasses.replace(Scenario(), duration=1.0, disturbance=flat))
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_a_step_changes_the_run_only_from_its_time_on():
    base = dataclasses.replace(Scenario(), duration=1.0, disturbance=NoDisturbance())
    step = dataclasses.replace(
        base, disturbance=Step(before=np.array(0.0), after=np.array([5.0, 5.0]), time=0.5)
    )
    a, b = _run(base), _run(step)
    # Strictly before: the integrator step that ends at t = 0.5 already sees the step in
    # its last stage (a difference of ~1e-13 rad in the sample at 0.5).
    before = a.t < 0.5
    np.testing.assert_array_equal(a.q[before], b.q[before])
    assert np.max(np.abs(a.q[~before] - b.q[~before])) > 1e-6


def test_payload_change_to_the_same_masses_changes_nothing():
    sc = dataclasses.replace(Scenario(), duration=1.0)
    same = dataclasses.replace(
        sc,
        plant=dataclasses.replace(
            sc.plant, payload_change=PayloadChange(time=0.5, masses=np.array([1.0, 1.0]))
        ),
    )
    a, b = _run(sc), _run(same)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_payload_change_at_zero_equals_the_masses_from_the_start():
    sc = dataclasses.replace(Scenario(), duration=1.0)
    heavy = dataclasses.replace(
        sc, plant=dataclasses.replace(sc.plant, masses=np.array([1.0, 2.0]))
    )
    at_zero = dataclasses.replace(
        sc,
        plant=dataclasses.replace(
            sc.plant, payload_change=PayloadChange(time=0.0, masses=np.array([1.0, 2.0]))
        ),
    )
    a, b = _run(heavy), _run(at_zero)
    np.testing.assert_array_equal(a.q, b.q)


def test_payload_change_mid_run_acts_from_its_time_and_f_uses_the_new_masses():
    from afsnc_drake.model.true_dynamics import make_model, surface_coefficients, true_f_samples

    sc = dataclasses.replace(Scenario(), duration=1.0)
    change = PayloadChange(time=0.5, masses=np.array([1.0, 2.5]))
    mid = dataclasses.replace(sc, plant=dataclasses.replace(sc.plant, payload_change=change))
    a = _run(sc, true_f=True)
    loop = build_closed_loop(mid, "afsnc")
    b = run_loop(loop, Simulator(loop.diagram), true_f=True)
    before = a.t <= 0.5
    np.testing.assert_array_equal(a.q[before], b.q[before])
    assert np.max(np.abs(a.q[~before] - b.q[~before])) > 1e-5
    # f after the change: from a model that has the new masses from the start.
    heavy = dataclasses.replace(sc.plant, masses=change.masses)
    plant, context, fv, fc = make_model(heavy)
    coef = surface_coefficients("afsnc", loop.controller.params)
    late = ~before
    t = b.t[late][:, None]
    ad_late = -0.1 * 0.25 * np.hstack([np.cos(0.5 * t), np.sin(0.5 * t)])  # of the paper's qd
    f_heavy = true_f_samples(
        plant, context, b.q[late], b.v[late], b.qd[late], b.vd[late], ad_late, *coef, fv, fc
    )
    np.testing.assert_allclose(b.f[late], f_heavy, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.f[before][:3], a.f[before][:3], rtol=1e-12)


def test_rerunning_a_payload_run_on_the_same_diagram_is_identical():
    sc = dataclasses.replace(Scenario(), duration=0.8)
    sc.plant.payload_change = PayloadChange(time=0.4, masses=np.array([1.0, 3.0]))
    loop = build_closed_loop(sc, "nnsmc")
    sim = Simulator(loop.diagram)
    a = run_loop(loop, sim, true_f=False)
    b = run_loop(loop, sim, true_f=False)  # the masses are reset by the new run
    np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.parametrize(
    "text, field",
    [
        ("reference: !MinimumJerk {move_time: 0.0}", "reference.move_time"),
        ("reference: !MinimumJerk {start_time: -1.0}", "reference.start_time"),
        ("reference: !MinimumJerk {goal: [0.1, 0.2, 0.3]}", "reference.goal"),
        ("reference: !MinimumJerk {start: [0.1, 2000.0]}", "reference.start"),
        ("reference: !MinimumJerk {speed: 1.0}", "reference.speed"),
        ("disturbance: !Step {time: -0.5}", "disturbance.time"),
        ("disturbance: !Step {after: [1.0, .nan]}", "disturbance.after"),
        ("plant: {payload_change: {time: 1.0, masses: [1.0]}}", "plant.payload_change.masses"),
        (
            "plant: {payload_change: {time: 1.0, masses: [1.0, -2.0]}}",
            "plant.payload_change.masses",
        ),
        ("plant: {payload_change: {time: -1.0, masses: [1.0, 2.0]}}", "plant.payload_change.time"),
    ],
)
def test_bad_section_13_fields_name_the_field(tmp_path, text, field):
    with pytest.raises(ConfigError) as info:
        validate_scenario(load_scenario(_write(tmp_path, text + "\n")))
    assert info.value.field == field, str(info.value)
