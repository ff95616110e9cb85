"""The command line's contract under generated input (tests/helpers/fuzz_cli.py explains it): a
smoke-size, derandomized version of benchmarks/fuzz_cli.py. Sweeps run in this process
here (``run_sweep(in_process=True)``) to stay within seconds; the full fuzz runs them with
their worker processes."""

import pytest

pytest.importorskip("hypothesis", reason="the test extra's hypothesis is not installed")

from helpers.fuzz_cli import (  # noqa: E402
    check_document,
    damage_journal,
    gains_documents,
    journal_damage,
    scenario_documents,
    scratch,
    suite_documents,
    sweep_documents,
    tune_documents,
)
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


# --- tune, suite and gains files, and a damaged tune journal (issue 23) ----------------------
STUDY = settings(SMOKE, max_examples=40)


def _tally(kind, outcome):
    """Appends the outcome to $FUZZ_COUNTS (a file) when set: the counts per file kind
    that docs/ROBUSTNESS.md reports."""
    import os

    path = os.environ.get("FUZZ_COUNTS")
    if path:
        with open(path, "a") as f:
            f.write(f"{kind}\t{outcome}\n")


@STUDY
@given(text=tune_documents())
def test_tune_documents_keep_the_contract(sweeps_in_process, text):
    with scratch() as folder:
        outcome, detail = check_document(text, "tune", folder, bound=BOUND)
    _tally("tune", outcome)
    _assert_kept(outcome, detail, text)


@SMOKE
@given(text=suite_documents())
def test_suite_documents_keep_the_contract(sweeps_in_process, text):
    with scratch() as folder:
        outcome, detail = check_document(text, "evaluate", folder, bound=BOUND)
    _tally("suite", outcome)
    _assert_kept(outcome, detail, text)


@SMOKE
@given(text=gains_documents())
def test_gains_documents_keep_the_contract(sweeps_in_process, text):
    with scratch() as folder:
        outcome, detail = check_document(text, "gains", folder, bound=BOUND)
    _tally("gains", outcome)
    _assert_kept(outcome, detail, text)


JOURNAL_TUNE = (
    "budget: 3\nbatch: 1\nstartup_trials: 1\nseed: 1\nspace: {smc: [k1]}\n"
    "training: {scenarios: [paper], seeds: [0], duration: 3.0}\n"
)


@pytest.fixture(scope="module")
def finished_tune(tmp_path_factory):
    """A finished three-round tune (the journal each example damages a copy of)."""
    from afsnc_drake.cli.app import main

    folder = tmp_path_factory.mktemp("journal")
    (folder / "tune.yaml").write_text(JOURNAL_TUNE)
    args = ["tune", str(folder / "tune.yaml"), "--out", str(folder / "out"), "--workers", "1"]
    assert main([*args, "--no-progress"]) == 0
    return folder


def _journal(out):
    """The trials of a tune folder: (controller, number, round, multipliers), each once."""
    import json

    lines = (out / "trials.jsonl").read_text().splitlines()
    trials = [json.loads(line) for line in lines if line.strip()]
    return sorted(
        {json.dumps([t["controller"], t["number"], t["round"], t["params"]]) for t in trials}
    )


@STUDY
@given(damage=journal_damage())
def test_a_damaged_tune_journal_keeps_the_contract(sweeps_in_process, finished_tune, damage):
    import shutil
    from pathlib import Path

    with scratch() as folder:
        folder = Path(folder)
        shutil.copy(finished_tune / "tune.yaml", folder / "tune.yaml")
        shutil.copytree(finished_tune / "out", folder / "out")
        damage_journal(folder / "out" / "trials.jsonl", damage)
        outcome, detail = check_document(None, "tune", folder, sweep_args=("--resume",))
        _tally("journal", outcome)
        _assert_kept(outcome, detail, repr(damage))
        assert outcome == "exit 0", f"{outcome}: {detail} ({damage!r})"
        # the resumed tune holds the trials of the undamaged one, nothing more or less (a
        # value changed to another plausible number is not detected: see ROBUSTNESS.md)
        assert _journal(folder / "out") == _journal(finished_tune / "out"), repr(damage)
