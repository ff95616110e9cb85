"""The kind registry (afsnc_drake.core.kinds): the paper's four kinds as the paper defines
them, malformed entries refused naming the field, and the tables that read it."""

import dataclasses

import numpy as np
import pytest

from afsnc_drake.config.params import CONTROLLER_KINDS, default_params
from afsnc_drake.core import kinds
from afsnc_drake.errors import ConfigError

# The paper's Table (RMS of the tracking error, joint 1 / joint 2), typed from the paper.
PAPER_TABLE = {
    "smc": (0.0185, 0.0082),
    "nnsmc": (0.0150, 0.0078),
    "nnsmac": (0.0128, 0.0066),
    "afsnc": (0.0087, 0.0045),
}


def test_the_paper_kinds_in_the_paper_order():
    assert kinds.kind_names()[:4] == ("smc", "nnsmc", "nnsmac", "afsnc")
    assert CONTROLLER_KINDS == kinds.kind_names()


@pytest.mark.parametrize("name", list(PAPER_TABLE))
def test_paper_rms_is_the_papers_table(name):
    assert kinds.get_kind(name).paper_rms == PAPER_TABLE[name]


def test_the_law_pieces_of_each_kind():
    # THEORY.md section 4: SMC has no network; NNSMC a network, no adaptive gain; NNSMAC
    # and AFSNC both; only AFSNC uses the fast surface; AFSNC is the proposed method.
    table = {
        name: (k.surface, k.uses_network, k.uses_adaptive_gain, k.proposed)
        for name in PAPER_TABLE
        for k in [kinds.get_kind(name)]
    }
    assert table == {
        "smc": ("linear", False, False, False),
        "nnsmc": ("linear", True, False, False),
        "nnsmac": ("linear", True, True, False),
        "afsnc": ("fast", True, True, True),
    }


def test_defaults_come_from_the_registry():
    # The paper preset: K2 = 35 for SMC, 1 for the others (THEORY.md section 4).
    assert float(default_params("smc").k2) == 35.0
    for name in ("nnsmc", "nnsmac", "afsnc"):
        assert float(default_params(name).k2) == 1.0
    assert np.array_equal(default_params("smc").k1, default_params("afsnc").k1)


def test_tunable_gains_are_fields_of_the_parameters():
    fields = {f.name for f in dataclasses.fields(default_params("afsnc"))}
    for name in kinds.kind_names():
        assert set(kinds.get_kind(name).tunable) <= fields, name


def _entry(**changes):
    base = dict(
        name="trial",
        class_name="TrialController",
        summary="A trial kind.",
        label="TRIAL",
        figure_label="TRIAL",
        plot_color="tab:gray",
        meshcat_rgba=(0.5, 0.5, 0.5, 1.0),
        line_width=1.0,
        line_alpha=1.0,
        surface="linear",
        uses_network=True,
        uses_adaptive_gain=False,
        tunable=("k1",),
    )
    base.update(changes)
    return kinds.ControllerKind(**base)


def test_an_unknown_surface_is_refused_naming_the_field():
    with pytest.raises(ConfigError) as info:
        _entry(surface="cubic")
    assert info.value.field == "kinds.trial.surface"
    assert "linear, fast" in info.value.message


def test_an_adaptive_gain_without_a_network_is_refused():
    with pytest.raises(ConfigError) as info:
        _entry(uses_network=False, uses_adaptive_gain=True)
    assert info.value.field == "kinds.trial.uses_adaptive_gain"


def test_a_name_is_registered_once():
    with pytest.raises(ConfigError) as info:
        kinds.register(_entry(name="afsnc"))
    assert info.value.field == "kinds.afsnc"
    assert kinds.get_kind("afsnc").label == "AFSNC"  # the entry is unchanged


def test_default_changes_cannot_be_edited():
    with pytest.raises(TypeError):
        kinds.get_kind("smc").default_changes["k2"] = 1.0  # type: ignore[index]


def test_unknown_name_is_a_key_error():
    with pytest.raises(KeyError):
        kinds.get_kind("pid")


def test_each_controller_class_is_its_registry_entry():
    from afsnc_drake.systems import controllers

    for name in kinds.kind_names():
        info = kinds.get_kind(name)
        cls = controllers.CONTROLLER_CLASSES[name]
        assert getattr(controllers, info.class_name) is cls
        assert (cls.KIND, cls.SURFACE, cls.USES_NETWORK, cls.USES_ADAPTIVE_GAIN) == (
            name,
            info.surface,
            info.uses_network,
            info.uses_adaptive_gain,
        )
        assert cls.__doc__.startswith(info.summary)


# A kind that reuses existing law pieces is its registry entry and nothing else: registered
# in a fresh process before the package is used, it is a controller, a scenario section,
# a row of compare's table and a command-line choice. Its law is AFSNC's (resp. NNSMC's),
# so its runs must equal that kind's bit for bit (the same law gives the same run).
NEW_KIND = """
import dataclasses, json, sys
import numpy as np
from afsnc_drake.core import kinds

base = kinds.get_kind(sys.argv[1])
kinds.register(dataclasses.replace(
    base, name="twin", class_name="TwinController", label="TWIN", figure_label="twin",
    paper_rms=None, proposed=False))

import afsnc_drake as ad
from afsnc_drake.config.scenario import Scenario
from afsnc_drake.studies.compare import format_table, run_comparison

scenario = dataclasses.replace(Scenario(), duration=0.3)
comparison = run_comparison(scenario, kinds=(base.name, "twin"))
a, b = comparison.results[base.name], comparison.results["twin"]
print(json.dumps({
    "same": all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("q", "tau", "s", "xi")),
    "moved": float(np.abs(b.tau).max()),
    "row": [line for line in format_table(comparison).splitlines() if "TWIN" in line][:1],
    "section": hasattr(Scenario().controllers, "twin"),
    "class": type(ad.make_controller("twin", 2)).__name__,
}))
"""


@pytest.mark.parametrize("base", ["afsnc", "nnsmc"])
def test_a_new_kind_is_one_registry_entry(base):
    import json
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", NEW_KIND, base],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["same"] and got["moved"] > 0
    assert got["row"] and got["row"][0].startswith("| TWIN | ")
    assert got["section"]
    assert got["class"].startswith("TwinController")


def test_the_default_kind_is_the_papers_proposed_method():
    # The paper proposes AFSNC; it is what simulate, run and drive use when none is named.
    assert kinds.DEFAULT_KIND == kinds.proposed_kind() == "afsnc"


def test_the_model_based_kinds_are_their_family():
    # THEORY.md section 15: ctc is computed torque, pd PD + gravity; neither has a network
    # or an adaptive gain, and neither is in the paper (no paper RMS: not in paper_kinds).
    for name, law in (("ctc", "computed_torque"), ("pd", "gravity_pd")):
        k = kinds.get_kind(name)
        assert (k.family, k.model_law, k.uses_network, k.uses_adaptive_gain) == (
            "model_based",
            law,
            False,
            False,
        )
        assert set(k.tunable) == {"kp", "kd"} and k.paper_rms is None
    assert kinds.paper_kinds() == ("smc", "nnsmc", "nnsmac", "afsnc")
    assert all(kinds.get_kind(n).family == "sliding_mode" for n in kinds.paper_kinds())


@pytest.mark.parametrize(
    "changes, field",
    [
        (dict(family="neural"), "kinds.trial.family"),
        (dict(family="model_based"), "kinds.trial.model_law"),
        (dict(model_law="computed_torque"), "kinds.trial.model_law"),
        (dict(family="model_based", model_law="lqr"), "kinds.trial.model_law"),
        (dict(family="model_based", model_law="gravity_pd"), "kinds.trial.uses_network"),
    ],
)
def test_a_malformed_family_is_refused_naming_the_field(changes, field):
    with pytest.raises(ConfigError) as info:
        _entry(**changes)
    assert info.value.field == field
