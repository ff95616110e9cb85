"""What the studies share (afsnc_drake.studies.common): the runner options of ``sweep``,
``tune`` and ``evaluate`` (the keywords and ``options=`` are one thing; both at once is an
error) and the study session (the folder's lock, the cluster and the progress bar, closed
in that order: the bar, the cluster, the lock, even when the study fails)."""

import pytest

from afsnc_drake.cli.parser import build_parser
from afsnc_drake.errors import ConfigError
from afsnc_drake.studies import common
from afsnc_drake.studies.common import RunnerOptions, lock_folder, study_session


def test_the_keywords_and_the_options_are_one_thing():
    keywords = RunnerOptions.of(None, 3, "dask", "tcp://127.0.0.1:8786", False)
    assert keywords == RunnerOptions(3, "dask", "tcp://127.0.0.1:8786", False)
    assert RunnerOptions.of(None) == RunnerOptions()
    assert RunnerOptions.of(keywords) is keywords
    with pytest.raises(TypeError, match="not both"):
        RunnerOptions.of(keywords, workers=2)


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "s.yaml", "--out", "o"],
        ["tune", "t.yaml", "--out", "o"],
        ["evaluate", "e.yaml", "--seeds", "3", "--out", "o"],
    ],
)
def test_every_study_command_reads_the_same_options(argv):
    parser = build_parser()
    assert RunnerOptions.from_args(parser.parse_args(argv)) == RunnerOptions()
    more = ["--workers", "3", "--backend", "dask", "--scheduler", "tcp://h:1", "--no-progress"]
    options = RunnerOptions.from_args(parser.parse_args(argv + more))
    assert options == RunnerOptions(3, "dask", "tcp://h:1", False)


def test_the_session_locks_its_folder_until_it_ends_even_on_error(tmp_path):
    out = tmp_path / "new" / "out"
    with pytest.raises(RuntimeError, match="the study failed"):
        with study_session(out, RunnerOptions()) as session:
            assert out.is_dir()
            with pytest.raises(ConfigError, match="another sweep is running"):
                lock_folder(out)
            session.start_cluster()  # local backend: no cluster
            assert session.scheduler is None
            assert session.progress_bar(10, "run", "x") is not None
            raise RuntimeError("the study failed")
    lock_folder(out).close()  # free again


def test_the_session_closes_the_bar_then_the_cluster_then_the_lock(tmp_path, monkeypatch):
    events = []

    class Bar:
        def __init__(self, **kwargs):
            events.append(("bar", kwargs["total"], kwargs["initial"], kwargs["unit"]))

        def close(self):
            events.append("bar closed")

    class Lock:
        def close(self):
            events.append("lock closed")

    import tqdm

    monkeypatch.setattr(tqdm, "tqdm", Bar)
    monkeypatch.setattr(common, "lock_folder", lambda out: Lock())
    monkeypatch.setattr(common, "start_dask", lambda workers: ("tcp://local:1", ("c", workers)))
    monkeypatch.setattr(common, "stop_dask", lambda cluster: events.append(("stopped", cluster)))
    options = RunnerOptions(workers=2, backend="dask")
    with study_session(tmp_path, options) as session:
        session.start_cluster()
        session.progress_bar(5, "trial", "tune", initial=1)
        assert session.sweep_options() == RunnerOptions(2, "dask", "tcp://local:1", False)
    assert events == [
        ("bar", 5, 1, "trial"),
        "bar closed",
        ("stopped", ("c", 2)),
        "lock closed",
    ]


def test_a_given_scheduler_starts_no_cluster(tmp_path, monkeypatch):
    monkeypatch.setattr(common, "start_dask", lambda workers: pytest.fail("started a cluster"))
    options = RunnerOptions(backend="dask", scheduler="tcp://h:1", progress=False)
    with study_session(tmp_path, options) as session:
        session.start_cluster()
        assert session.progress_bar(5, "run", "x") is None
        assert session.sweep_options() == RunnerOptions(None, "dask", "tcp://h:1", False)
