"""The file writers of afsnc_drake.files.outputs by their effect on disk: JSON as users read it
(indented, numpy values as plain numbers, non-finite as null), parents created, and the
atomic write (a hidden temporary file beside the destination, nothing left by a failure)."""

import fnmatch
import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from afsnc_drake.files import outputs


def test_json_converts_numpy_values_to_plain_numbers(tmp_path):
    obj = {
        "array": np.array([[1.0, 2.5]]),
        "int": np.int64(3),
        "float32": np.float32(0.5),
        "tuple": (1, np.float64(2.0)),
    }
    outputs.write_json(tmp_path / "m.json", obj)
    assert json.loads((tmp_path / "m.json").read_text()) == {
        "array": [[1.0, 2.5]],
        "int": 3,
        "float32": 0.5,
        "tuple": [1, 2.0],
    }


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, np.float64("nan")])
def test_json_writes_non_finite_numbers_as_null(tmp_path, value):
    outputs.write_json(tmp_path / "m.json", {"x": [value, 1.0], "y": np.array([value])})
    assert json.loads((tmp_path / "m.json").read_text()) == {"x": [None, 1.0], "y": [None]}


def test_json_is_indented_by_two_spaces_and_ends_with_a_newline(tmp_path):
    outputs.write_json(tmp_path / "m.json", {"rms": [0.1]})
    assert (tmp_path / "m.json").read_text() == '{\n  "rms": [\n    0.1\n  ]\n}\n'


@pytest.mark.parametrize("writer", ["json", "text", "npz"])
def test_writers_create_missing_parent_folders(tmp_path, writer):
    path = tmp_path / "a" / "b" / "file"
    if writer == "json":
        outputs.write_json(path, {"k": 1})
    elif writer == "text":
        outputs.write_text(path, "é")
        assert path.read_bytes() == "é".encode("utf-8")
    else:
        outputs.write_npz(path, {"t": np.arange(3.0)})
        np.testing.assert_array_equal(outputs.read_log(path)["t"], [0.0, 1.0, 2.0])
    assert path.is_file()


def test_the_temporary_file_is_hidden_beside_the_destination(tmp_path, monkeypatch):
    moves = []
    replace = os.replace

    def spy(src, dst):
        moves.append((Path(src), Path(dst)))
        replace(src, dst)

    monkeypatch.setattr(outputs.os, "replace", spy)
    outputs.write_json(tmp_path / "metrics.json", {"k": 1})
    [(src, dst)] = moves
    assert dst == tmp_path / "metrics.json"
    assert src.parent == dst.parent  # same file system: the rename is atomic
    assert src.name.startswith(".metrics.json.")  # hidden from ls and from globs
    assert not fnmatch.fnmatch(src.name, "*.json")


def test_a_failed_write_leaves_no_file_and_raises(tmp_path, monkeypatch):
    def broken(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(outputs.os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        outputs.write_json(tmp_path / "metrics.json", {"k": 1})
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_the_usual_mode(tmp_path):
    mask = os.umask(0o022)
    try:
        outputs.write_text(tmp_path / "t.md", "x")
    finally:
        os.umask(mask)
    assert stat.S_IMODE((tmp_path / "t.md").stat().st_mode) == 0o644
