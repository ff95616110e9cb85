"""The study generator of docs/ROBUSTNESS.md (its helpers; the study itself is a doc)."""

import numpy as np
import pytest
from helpers.repo_scripts import load_script

study = load_script("docs/make_robustness.py")
FAULTS, Fault, fault_scenario = study.FAULTS, study.Fault, study.fault_scenario
replace_section, run_fault = study.replace_section, study.run_fault


def test_replace_section_rewrites_only_between_the_markers():
    text = "intro\n<!-- begin:t -->\nold\n<!-- end:t -->\noutro\n"
    assert (
        replace_section(text, "t", "new\n")
        == "intro\n<!-- begin:t -->\nnew\n<!-- end:t -->\noutro\n"
    )


def test_replace_section_refuses_a_doc_without_markers():
    with pytest.raises(ValueError, match="begin:t"):
        replace_section("no markers", "t", "x")


def test_fault_scenario_sets_the_fault_fields():
    by_name = {f.name: f for f in FAULTS}
    s = fault_scenario(by_name["effectiveness 50% at 5 s"])
    np.testing.assert_array_equal(s.faults.effectiveness, [0.5, 0.5])
    assert s.faults.fault_time == 5.0 and s.faults.torque_limit is None
    assert fault_scenario(by_name["payload 2 kg"]).plant.masses.tolist() == [1.0, 2.0]


def test_run_fault_reports_a_divergence_as_not_held(tmp_path):
    path = tmp_path / "printed_5ms.yaml"
    path.write_text(
        "control_period: 0.005\nduration: 2.0\n"
        "controllers:\n  afsnc: {r: 1.6666666666666667, phi2: 3000.0}\n"
    )
    r = run_fault(Fault("none", "nothing"), "afsnc", base=str(path))
    assert r["held"] is False and "simulation diverged" in r["diverged"]


def test_fuzz_of_every_field_gives_no_traceback_and_names_the_field():
    summary, unnamed, raised = study.fuzz_table(values=(".nan", "[]", "true", "x"))
    assert raised == [] and unnamed == []
    assert f"= {4 * len(study.FUZZ_FIELDS)} scenarios" in summary
