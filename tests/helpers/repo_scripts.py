"""Loads the repository's scripts (``docs/*.py``, ``benchmarks/*.py``) as modules, for
the tests that check them."""

import importlib.util
from pathlib import Path

#: The repository root.
ROOT = Path(__file__).resolve().parents[2]


def load_script(relative_path):
    """Imports a script of the repository (e.g. ``docs/make_robustness.py``) as a module.

    Args:
        relative_path: the script's path relative to the repository root.
    """
    path = ROOT / relative_path
    spec = importlib.util.spec_from_file_location("script_" + path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
