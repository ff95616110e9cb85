"""The registry's kinds beyond the paper's four (ctc, pd; THEORY.md section 15) in the
studies: tune accepts their gains with the rule of section 13, and every study's default
is still the paper's four kinds (so that the existing studies are unchanged)."""

import pytest

from afsnc_drake.core.kinds import paper_kinds
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies.evaluate_suite import SuiteConfig
from afsnc_drake.studies.sweep.config import SweepConfig
from afsnc_drake.studies.tune_config import DEFAULT_SPACE, kinds_of, load_tune

TUNE = """\
budget: 4
batch: 2
startup_trials: 2
space:
  ctc: [kp, kd]
  pd: [kp]
training:
  scenarios: [paper]
  duration: 3.0
"""


def test_tune_takes_the_model_based_gains(tmp_path):
    path = tmp_path / "tune.yaml"
    path.write_text(TUNE)
    cfg = load_tune(path)
    assert kinds_of(cfg) == ["ctc", "pd"] and cfg.space["ctc"] == ["kp", "kd"]


def test_tune_refuses_a_gain_the_rule_does_not_scale(tmp_path):
    path = tmp_path / "tune.yaml"
    path.write_text(TUNE.replace("pd: [kp]", "pd: [nominal_mass_scale]"))
    with pytest.raises(ConfigError) as info:
        load_tune(path)
    assert info.value.field == "space.pd"


def test_the_studies_default_to_the_papers_four_kinds():
    assert paper_kinds() == ("smc", "nnsmc", "nnsmac", "afsnc")
    assert tuple(DEFAULT_SPACE) == paper_kinds()
    assert tuple(SweepConfig().controllers) == paper_kinds()
    assert tuple(SuiteConfig().controllers) == paper_kinds()
