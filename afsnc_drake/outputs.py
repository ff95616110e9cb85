"""Output files of a run (THEORY.md section 5), written atomically: a failed run leaves no
half-written file behind."""

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic_write(path, write):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if np.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def write_json(path, obj):
    """Writes ``obj`` as indented JSON (numpy values converted, non-finite as null)."""
    text = json.dumps(_jsonable(obj), indent=2) + "\n"
    _atomic_write(path, lambda f: f.write(text.encode()))


def write_bytes(path, data):
    """Writes ``data`` (bytes) to ``path`` atomically.

    Args:
        path: destination file.
        data: the bytes to write.
    """
    _atomic_write(path, lambda f: f.write(data))


def write_text(path, text):
    """Writes ``text`` (UTF-8) to ``path`` atomically.

    Args:
        path: destination file.
        text: the text to write.
    """
    write_bytes(path, text.encode("utf-8"))


def write_npz(path, arrays):
    """Writes a dict of arrays as an uncompressed .npz."""
    _atomic_write(path, lambda f: np.savez(f, **arrays))


@contextlib.contextmanager
def staged_folder(out_dir):
    """Stages the files of one output folder, so that a failure while writing them (a
    figure that cannot be drawn, an interrupt) leaves no half-written folder.

    Yields a fresh hidden folder beside ``out_dir``; write everything into it. On
    success each staged file is moved into ``out_dir`` by ``os.replace`` (other files
    already in ``out_dir`` are kept); on any exception the staging folder is deleted and
    ``out_dir`` is untouched.

    Args:
        out_dir: the destination folder (created if missing).
    """
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.staging-"))
    try:
        yield stage
        for path in sorted(p for p in stage.rglob("*") if p.is_file()):
            target = out_dir / path.relative_to(stage)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_run(out_dir, arrays, metrics, weights=None):
    """Writes ``out_dir/log.npz``, ``out_dir/metrics.json`` and, if given,
    ``out_dir/weights.npz`` (all or none).

    Args:
        out_dir: the run's folder.
        arrays: the arrays of log.npz.
        metrics: the metrics.json dict.
        weights: the arrays of weights.npz, or None.
    """
    with staged_folder(out_dir) as stage:
        write_npz(stage / "log.npz", arrays)
        write_json(stage / "metrics.json", metrics)
        if weights is not None:
            write_npz(stage / "weights.npz", weights)


def read_log(path):
    """Reads a log.npz into a dict of arrays."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
