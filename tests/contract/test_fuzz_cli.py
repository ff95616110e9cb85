"""The command line's contract under generated input (tests/helpers/fuzz_cli.py explains it): a
smoke-size, derandomized version of benchmarks/fuzz_cli.py. Sweeps run in this process
here (``run_sweep(in_process=True)``) to stay within seconds; the full fuzz runs them with
their worker processes."""

import pytest

pytest.importorskip("hypothesis", reason="the test extra's hypothesis is not installed")

from helpers.fuzz_cli import check_document, scenario_documents, scratch, sweep_documents  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SMOKE = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
BOUND = 20.0


def _assert_kept(outcome, detail, text):
    assert outcome in ("exit 0", "exit 2", "exit 3"), f"{outcome}: {detail}\n--- document:\n{text}"


@SMOKE
@given(text=scenario_documents(), command=st.sampled_from(["run", "run", "run", "compare"]))
def test_scenario_documents_keep_the_contract(text, command):
    with scratch() as folder:
        outcome, detail = check_document(text, command, folder, bound=BOUND)
    _assert_kept(outcome, detail, text)


@pytest.fixture
def sweeps_in_process(monkeypatch):
    import afsnc_drake.studies.sweep.run as sweep

    real = sweep.run_sweep
    monkeypatch.setattr(sweep, "run_sweep", lambda *a, **k: real(*a, **k, in_process=True))


@SMOKE
@given(text=sweep_documents())
def test_sweep_documents_keep_the_contract(sweeps_in_process, text):
    with scratch() as folder:
        outcome, detail = check_document(text, "sweep", folder, bound=BOUND)
    _assert_kept(outcome, detail, text)
