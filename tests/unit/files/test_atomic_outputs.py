"""No output files from a failed run, no half-written folder, no mix of old and new results,
and no finished run lost to a failure after it (THEORY.md section 6)."""

import dataclasses
import json
import os

import pytest
from helpers.bad_inputs import BAD_INPUTS, try_bad_input

from afsnc_drake.cli.app import main
from afsnc_drake.files import outputs
from afsnc_drake.views import plots
from afsnc_drake.views.plots import FIGURES

SCENARIO_CASES = [c for c in BAD_INPUTS if c.command == "run" and not c.args and c.expect == 2]


@pytest.fixture
def short_yaml(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("duration: 0.2\n")
    return path


@pytest.mark.parametrize("case", SCENARIO_CASES[::9], ids=[c.what for c in SCENARIO_CASES[::9]])
def test_compare_refuses_bad_input_before_running_any(tmp_path, capsys, case):
    status, err, out_exists = try_bad_input(dataclasses.replace(case, command="compare"), tmp_path)
    assert status == 2
    assert err.startswith(f"afsnc-drake: error: {case.field}: ")
    assert capsys.readouterr().out == ""  # not even the "comparing" line
    assert not out_exists


def test_compare_leaves_no_folder_when_a_figure_fails(tmp_path, short_yaml, monkeypatch, capsys):
    def broken(logs, out_dir):
        (out_dir / "fig2_position.png").write_bytes(b"half a png")
        raise RuntimeError("the figure could not be drawn")

    monkeypatch.setattr(plots, "make_figures", broken)
    out = tmp_path / "out"
    assert main(["compare", str(short_yaml), "--out", str(out)]) == 1
    assert "internal error: RuntimeError" in capsys.readouterr().err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["short.yaml"]  # no staging folder left


def test_run_writes_both_files_or_neither(tmp_path, short_yaml, monkeypatch, capsys):
    def broken(path, obj):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs, "write_json", broken)
    out = tmp_path / "out"
    assert main(["run", str(short_yaml), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("afsnc-drake: error: --out: ") and "No space left" in err
    assert not out.exists()


def test_a_finished_run_is_rescued_when_its_folder_fails(tmp_path, short_yaml, monkeypatch, capsys):
    out = tmp_path / "out"
    real = outputs.write_run

    def refuses_out(folder, arrays, metrics, weights=None):
        if os.fspath(folder) == os.fspath(out):
            raise PermissionError(13, "Permission denied")
        return real(folder, arrays, metrics, weights)

    monkeypatch.setattr(outputs, "write_run", refuses_out)
    assert main(["run", str(short_yaml), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("afsnc-drake: error: --out: ") and "saved in " in err
    rescue = err.rsplit("saved in ", 1)[1].split(" instead")[0]
    assert json.loads((tmp_path / rescue / "metrics.json").read_text())["controller"] == "afsnc"


def test_staged_folder_keeps_other_files_and_replaces_its_own(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "log.npz").write_bytes(b"old")
    with outputs.staged_folder(out) as stage:
        outputs.write_text(stage / "log.npz", "new")
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "log.npz").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failure_while_moving_the_results_in_leaves_the_old_folder(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("a.txt", "b.txt", "c.txt"):
        (out / name).write_text(f"old {name}")
    (out / "notes.txt").write_text("mine")
    rename = os.rename
    calls = []

    def fails_on_the_fifth(src, dst):
        calls.append(src)
        if len(calls) == 5:  # three moved out, one moved in, then the disk fails
            raise OSError(5, "Input/output error")
        return rename(src, dst)

    with pytest.raises(OSError):
        with outputs.staged_folder(out, managed=("a.txt", "b.txt", "c.txt")) as stage:
            for name in ("a.txt", "b.txt", "c.txt"):
                outputs.write_text(stage / name, f"new {name}")
            monkeypatch.setattr(os, "rename", fails_on_the_fifth)
    monkeypatch.setattr(os, "rename", rename)
    assert {p.name: p.read_text() for p in out.iterdir()} == {
        "a.txt": "old a.txt",
        "b.txt": "old b.txt",
        "c.txt": "old c.txt",
        "notes.txt": "mine",
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no backup or stage left


def test_compare_without_figures_removes_the_old_figures(tmp_path, short_yaml):
    out = tmp_path / "out"
    assert main(["compare", str(short_yaml), "--out", str(out)]) == 0
    assert all((out / name).exists() for name in FIGURES)
    assert main(["compare", str(short_yaml), "--out", str(out), "--no-figures"]) == 0
    assert not any((out / name).exists() for name in FIGURES)  # no stale figures beside it
    assert (out / "table.md").exists() and (out / "afsnc" / "log.npz").exists()


def test_failed_run_keeps_the_previous_outputs(tmp_path, short_yaml):
    out = tmp_path / "out"
    assert main(["run", str(short_yaml), "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 0.2\ncontrollers:\n  afsnc: {width: -1}\n")
    assert main(["run", str(bad), "--out", str(out)]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_written_files_get_the_usual_mode_not_mkstemps_0600(tmp_path):
    mask = os.umask(0o022)
    try:
        outputs.write_text(tmp_path / "table.md", "x")
        with outputs.staged_folder(tmp_path / "new") as stage:
            outputs.write_text(stage / "a.txt", "x")
    finally:
        os.umask(mask)
    assert (tmp_path / "table.md").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "new").stat().st_mode & 0o777 == 0o755


@pytest.mark.parametrize("command", ["run", "compare"])
def test_an_output_path_that_is_a_file_is_refused_before_running(
    tmp_path, short_yaml, capsys, command
):
    target = tmp_path / "taken"
    target.write_text("a file")
    assert main([command, str(short_yaml), "--out", str(target / "sub")]) == 2
    assert main([command, str(short_yaml), "--out", str(target)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert all(line.startswith("afsnc-drake: error: --out: ") for line in err)
    assert target.read_text() == "a file"


def test_the_results_are_saved_before_the_replay_fails(tmp_path, short_yaml, monkeypatch, capsys):
    from afsnc_drake.views import meshcat as visualization

    def broken(meshcat, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(visualization, "write_replay", broken)
    out = tmp_path / "out"
    replay = tmp_path / "replay.html"
    argv = ["run", str(short_yaml), "--out", str(out), "--replay", str(replay)]
    assert main(argv) == 2
    assert capsys.readouterr().err.startswith("afsnc-drake: error: --replay: ")
    assert (out / "log.npz").exists() and (out / "metrics.json").exists()
    assert not replay.exists()
