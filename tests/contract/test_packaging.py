"""The installed distribution ships the models, the built-in scenarios and the compiled
control step (a plain, non-editable ``pip install .``, as .ci/run does, must be able to
load them)."""

import importlib.metadata
import json
import sysconfig

import pytest

SHIPPED = [
    "afsnc_drake/models/two_link_arm.urdf",
    "afsnc_drake/models/three_link_arm.urdf",
    "afsnc_drake/models/iiwa14.urdf",
    "afsnc_drake/scenarios/paper.yaml",
    "afsnc_drake/scenarios/paper-printed.yaml",
    "afsnc_drake/csrc/step.c",
]


def _installed_files():
    # Look in site-packages only: a build leaves an afsnc_drake.egg-info in the source
    # tree, which is on sys.path when the tests run from the repository root.
    site = list({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    dists = list(importlib.metadata.distributions(name="afsnc_drake", path=site))
    if not dists:
        pytest.skip("afsnc_drake is not installed (tests run from the source tree)")
    dist = dists[0]
    direct = dist.read_text("direct_url.json")
    if direct and json.loads(direct).get("dir_info", {}).get("editable"):
        pytest.skip("editable install: the package data is the source tree itself")
    return {str(f).replace("\\", "/") for f in dist.files or []}


@pytest.mark.parametrize("path", SHIPPED)
def test_distribution_ships(path):
    assert path in _installed_files()


def test_distribution_ships_the_compiled_step():
    files = _installed_files()
    built = [f for f in files if f.startswith("afsnc_drake/_step.") and f.endswith((".so", ".pyd"))]
    assert len(built) == 1, sorted(f for f in files if "_step" in f)
