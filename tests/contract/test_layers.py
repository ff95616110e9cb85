"""The package's layers as a user meets them: ``import afsnc_drake`` and the math layer
load no pydrake, and the lazy top-level names resolve to their one home."""

import subprocess
import sys

import pytest

import afsnc_drake

CORE = ["kinds", "kernel", "laws", "limits", "metrics", "rbf", "stats", "surfaces", "update"]


def _loads_pydrake(statement):
    code = f"import sys\n{statement}\nprint('pydrake' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    return out.stdout.strip() == "True"


def test_import_of_the_package_loads_no_pydrake():
    assert not _loads_pydrake("import afsnc_drake")


def test_the_math_layer_loads_no_pydrake():
    assert not _loads_pydrake("\n".join(f"import afsnc_drake.core.{m}" for m in CORE))


def test_a_drake_name_loads_pydrake_when_used():
    assert _loads_pydrake("import afsnc_drake\nafsnc_drake.AfsncController")


@pytest.mark.parametrize("name", afsnc_drake.__all__)
def test_every_public_name_resolves(name):
    value = getattr(afsnc_drake, name)
    home = afsnc_drake._EXPORTS[name]
    assert getattr(sys.modules[home], name) is value


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        afsnc_drake.simulat  # noqa: B018
