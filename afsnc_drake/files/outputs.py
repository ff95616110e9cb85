"""Output files of a run (THEORY.md section 5), written atomically: a failed run leaves no
half-written file behind."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import typing
from collections.abc import Callable, Collection, Iterator, Mapping
from pathlib import Path
from typing import IO

import numpy as np
import numpy.typing as npt


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], object]) -> None:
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


def jsonable(x: typing.Any) -> typing.Any:
    """``x`` with numpy arrays and scalars, tuples and non-finite floats made JSON-able
    (nested dicts and lists included): what the output files and the sweep records hold."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if np.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def write_json(path: str | os.PathLike[str], obj: typing.Any) -> None:
    """Writes ``obj`` as indented JSON (numpy values converted, non-finite as null)."""
    text = json.dumps(jsonable(obj), indent=2) + "\n"
    _atomic_write(path, lambda f: f.write(text.encode()))


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Writes ``data`` (bytes) to ``path`` atomically.

    Args:
        path: destination file.
        data: the bytes to write.
    """
    _atomic_write(path, lambda f: f.write(data))


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Writes ``text`` (UTF-8) to ``path`` atomically.

    Args:
        path: destination file.
        text: the text to write.
    """
    write_bytes(path, text.encode("utf-8"))


def write_npz(path: str | os.PathLike[str], arrays: Mapping[str, typing.Any]) -> None:
    """Writes a dict of arrays as an uncompressed .npz."""
    _atomic_write(path, lambda f: np.savez(f, **arrays))


@contextlib.contextmanager
def staged_folder(out_dir: str | os.PathLike[str], managed: Collection[str] = ()) -> Iterator[Path]:
    """Stages the files of one output folder, so that the folder holds either all of the
    new results or all of the old ones, never a mix, and no half-written file.

    Yields a fresh hidden folder beside ``out_dir``; write everything into it. On success
    the staged entries (files and folders at its top level) and the ``managed`` names (what
    the command writes, rewritten or not this time: a figure not drawn again must not stay
    beside a new table) replace those of ``out_dir`` together: the old ones are moved into a
    hidden backup folder beside it, the new ones moved in, and the backup deleted. If a move
    fails, the moves done are undone. Other entries of ``out_dir`` are kept. On any
    exception in the block, the staging folder is deleted and ``out_dir`` is untouched.

    Args:
        out_dir: the destination folder (created if missing).
        managed: names (relative to ``out_dir``, at its top level) that belong to the
            command: removed when the new results do not include them.
    """
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.staging-"))
    try:
        yield stage
        commit_folder(stage, out_dir, managed)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def commit_folder(
    stage: str | os.PathLike[str], out_dir: str | os.PathLike[str], managed: Collection[str] = ()
) -> None:
    """Moves the entries of ``stage`` into ``out_dir``, replacing them (and the
    ``managed`` names) together or not at all (see :func:`staged_folder`).

    Args:
        stage: the staging folder (same file system as ``out_dir``).
        out_dir: the destination folder.
        managed: names of ``out_dir`` that belong to the command.
    """
    stage, out_dir = Path(stage), Path(out_dir)
    os.chmod(stage, 0o777 & ~_umask())  # mkdtemp makes 0700
    if not out_dir.exists() and not out_dir.is_symlink():
        os.rename(stage, out_dir)  # one atomic step
        return
    new = sorted(p.name for p in stage.iterdir())
    old = sorted(
        name
        for name in {*new, *managed}
        if (out_dir / name).exists() or (out_dir / name).is_symlink()
    )
    backup = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.old-"))
    moved_out: list[str] = []
    moved_in: list[str] = []
    try:
        for name in old:
            os.rename(out_dir / name, backup / name)
            moved_out.append(name)
        for name in new:
            os.rename(stage / name, out_dir / name)
            moved_in.append(name)
    except BaseException:
        for name in reversed(moved_in):
            os.rename(out_dir / name, stage / name)
        for name in reversed(moved_out):
            os.rename(backup / name, out_dir / name)
        shutil.rmtree(backup, ignore_errors=True)
        raise
    shutil.rmtree(backup, ignore_errors=True)


#: The files ``run`` writes into its folder (weights.npz: a warm start, THEORY.md 12).
RUN_FILES = ("log.npz", "metrics.json", "weights.npz")


def save_or_rescue(
    save: Callable[[str | os.PathLike[str]], object],
    out_dir: str | os.PathLike[str],
    field: str = "--out",
) -> None:
    """Calls ``save(folder)`` for ``out_dir``; if that fails with an OSError (the folder
    became unwritable, the disk is full), saves into a new folder in the temporary
    directory instead and raises a ConfigError that says where the results are, so that a
    finished run is never lost.

    Args:
        save: a callable writing the results into the folder it is given.
        out_dir: the output folder asked for.
        field: the option named in the error.

    Raises:
        ConfigError: ``out_dir`` could not be written (the message names the rescue
            folder, or says that it could not be written either).
    """
    from afsnc_drake.errors import ConfigError

    try:
        save(out_dir)
        return
    except OSError as exc:
        reason = exc.strerror or str(exc)
    rescue = Path(tempfile.mkdtemp(prefix="afsnc-drake-rescue-"))
    try:
        save(rescue / "results")
    except OSError as exc:
        raise ConfigError(
            field,
            f"cannot write into {out_dir} ({reason}), nor into {rescue} "
            f"({exc.strerror or exc}): the results are lost",
        ) from None
    raise ConfigError(
        field,
        f"cannot write into {out_dir} ({reason}); the results were saved in "
        f"{rescue / 'results'} instead",
    )


def write_run(
    out_dir: str | os.PathLike[str],
    arrays: Mapping[str, npt.ArrayLike],
    metrics: Mapping[str, typing.Any],
    weights: Mapping[str, npt.ArrayLike] | None = None,
) -> None:
    """Writes ``out_dir/log.npz``, ``out_dir/metrics.json`` and, if given,
    ``out_dir/weights.npz`` (all or none; an older run's files of :data:`RUN_FILES` are
    replaced or removed with them).

    Args:
        out_dir: the run's folder.
        arrays: the arrays of log.npz.
        metrics: the metrics.json dict.
        weights: the arrays of weights.npz, or None.
    """
    with staged_folder(out_dir, RUN_FILES) as stage:
        write_npz(stage / "log.npz", arrays)
        write_json(stage / "metrics.json", metrics)
        if weights is not None:
            write_npz(stage / "weights.npz", weights)


def read_log(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Reads a log.npz into a dict of arrays."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
