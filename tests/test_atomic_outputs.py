"""No output files from a failed run, and no half-written folder (THEORY.md section 6)."""

import pytest
from bad_inputs import BAD_INPUTS

from afsnc_drake import outputs, plots
from afsnc_drake.cli import main


@pytest.fixture
def short_yaml(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("duration: 0.2\n")
    return path


@pytest.mark.parametrize("case", BAD_INPUTS[::9], ids=[c.what for c in BAD_INPUTS[::9]])
def test_compare_refuses_bad_input_before_running_any(tmp_path, capsys, case):
    (tmp_path / "scenario.yaml").write_text(case.yaml)
    for name, text in case.files:
        (tmp_path / name).write_text(text)
    out = tmp_path / "out"
    assert main(["compare", str(tmp_path / "scenario.yaml"), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # not even the "comparing" line
    assert captured.err.startswith(f"afsnc-drake: error: {case.field}: ")
    assert not out.exists()


def test_compare_leaves_no_folder_when_a_figure_fails(tmp_path, short_yaml, monkeypatch):
    def broken(logs, out_dir):
        (out_dir / "fig2_position.png").write_bytes(b"half a png")
        raise RuntimeError("the figure could not be drawn")

    monkeypatch.setattr(plots, "make_figures", broken)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        main(["compare", str(short_yaml), "--out", str(out)])
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["short.yaml"]  # no staging folder left


def test_run_writes_both_files_or_neither(tmp_path, short_yaml, monkeypatch):
    def broken(path, obj):
        raise OSError("disk full")

    monkeypatch.setattr(outputs, "write_json", broken)
    out = tmp_path / "out"
    with pytest.raises(OSError):
        main(["run", str(short_yaml), "--out", str(out)])
    assert not out.exists()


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


def test_failed_run_keeps_the_previous_outputs(tmp_path, short_yaml):
    out = tmp_path / "out"
    assert main(["run", str(short_yaml), "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 0.2\ncontrollers:\n  afsnc: {width: -1}\n")
    assert main(["run", str(bad), "--out", str(out)]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_written_files_get_the_usual_mode_not_mkstemps_0600(tmp_path):
    import os

    mask = os.umask(0o022)
    try:
        outputs.write_text(tmp_path / "table.md", "x")
    finally:
        os.umask(mask)
    assert (tmp_path / "table.md").stat().st_mode & 0o777 == 0o644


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
