"""The package's layers as a user meets them: ``import afsnc_drake``, the math layer and
``afsnc-drake --help`` load no pydrake, and the lazy top-level names resolve to their one
home."""

import importlib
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


#: What ``afsnc-drake --help`` must not load (the heavy libraries).
HEAVY = ("pydrake", "numpy", "matplotlib", "yaml", "scipy")
SUBCOMMANDS = ("run", "compare", "sweep", "drive", "sim-robot", "tune", "evaluate")


def _modules_imported_by(*argv):
    """The modules ``python -X importtime -m afsnc_drake.cli.app *argv`` imports (its
    stderr lists each one as it is imported), and its stdout."""
    out = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "afsnc_drake.cli.app", *argv],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    names = [
        line.rsplit("|", 1)[1].strip()
        for line in out.stderr.splitlines()
        if line.startswith("import time:") and "|" in line
    ]
    assert "afsnc_drake.cli.parser" in names  # the listing is there
    return names, out.stdout


@pytest.mark.parametrize("argv", [("--help",)] + [(c, "--help") for c in SUBCOMMANDS])
def test_help_loads_no_pydrake_numpy_or_matplotlib(argv):
    names, stdout = _modules_imported_by(*argv)
    assert "usage: afsnc-drake" in stdout
    heavy = sorted({n for n in names if n.split(".")[0] in HEAVY})
    assert heavy == [], f"{' '.join(argv)} imports {heavy[:5]}"


def test_the_parser_binds_each_subcommand_to_its_handler():
    """The handlers are imported when a subcommand runs; each one named exists."""
    from afsnc_drake.cli.parser import build_parser

    parser = build_parser()
    subparsers = parser._subparsers._group_actions[0].choices
    assert set(subparsers) == set(SUBCOMMANDS)
    for name, sub in subparsers.items():
        func = sub.get_default("func")
        handler = getattr(importlib.import_module(func.__module__), func.__name__)
        assert callable(handler) and handler.__name__ == "cmd_" + name.replace("-", "_")


def test_the_parser_lists_the_presets_and_kinds_of_the_library():
    from afsnc_drake.cli.parser import build_parser
    from afsnc_drake.config.params import CONTROLLER_KINDS
    from afsnc_drake.config.scenario import PRESETS

    run = build_parser()._subparsers._group_actions[0].choices["run"]
    (controller,) = [a for a in run._actions if a.dest == "controller"]
    assert tuple(controller.choices) == CONTROLLER_KINDS
    assert f"a preset ({', '.join(PRESETS)})" in run.format_help()
