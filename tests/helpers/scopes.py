"""Fixture scopes that stay right under mutation testing (docs/TESTING.md)."""

import os


def module_unless_mutating(fixture_name, config):
    """``"module"``, or ``"function"`` while mutmut runs (it sets ``MUTANT_UNDER_TEST``).

    mutmut runs, for each mutant, only the tests that called the mutated function in its
    first pass; the calls a module-scoped fixture makes count for the first test that
    used it only, so the other tests on the same fixture would never see the mutant.

    Args:
        fixture_name: the fixture's name (unused; pytest passes it).
        config: the pytest config (unused).
    """
    return "function" if os.environ.get("MUTANT_UNDER_TEST") else "module"
