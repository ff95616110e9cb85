"""The checks of the output paths a command is given (``--out``, ``--replay``), run before
the command runs so that a path that cannot receive its results fails up front with one
:class:`~afsnc_drake.errors.ConfigError` naming the option."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from afsnc_drake.config import checks
from afsnc_drake.errors import ConfigError


def validate_output_folder(
    out_dir: str | os.PathLike[str] | None, field: str = "--out", files: Iterable[str] = ()
) -> None:
    """Checks, before a run, that its results can be written to ``out_dir``: a non-empty
    path, not an existing file, whose nearest existing ancestor is a writable folder, and
    in which none of ``files`` (the names the command writes) is a folder.

    Args:
        out_dir: the output folder (need not exist yet).
        field: the option named in the error.
        files: relative paths of the files the command will write there.

    Raises:
        ConfigError: ``out_dir`` cannot receive the results.
    """
    if out_dir is None or not str(out_dir).strip():
        raise ConfigError(field, "must name a folder, got an empty path")
    check_path_length(out_dir, field)
    path = Path(out_dir)
    if path.is_symlink() and not path.exists():
        raise ConfigError(
            field, f"{checks.describe(str(out_dir))} is a symbolic link to a missing target"
        )
    if path.exists() and not path.is_dir():
        raise ConfigError(field, f"{out_dir} is a file; give a folder (created if missing)")
    ancestor = path.absolute()
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ConfigError(field, f"{ancestor} is a file, so {out_dir} cannot be created")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ConfigError(field, f"cannot write into {ancestor}")
    for name in files:
        target = path / name
        if target.is_dir():
            raise ConfigError(
                field, f"{target} is a folder, where the file {name} is to be written"
            )
        for parent in Path(name).parents:
            if str(parent) != "." and (path / parent).exists() and not (path / parent).is_dir():
                raise ConfigError(field, f"{path / parent} is a file, where a folder is needed")


#: The longest file name and path the file system takes (POSIX's usual limits, used where
#: the system does not say).
NAME_MAX, PATH_MAX = 255, 4096


def check_path_length(path: str | os.PathLike[str], field: str) -> None:
    """Refuses a path with a component longer than the file system's NAME_MAX or a whole
    longer than its PATH_MAX (they fail only when written, as ENAMETOOLONG).

    Raises:
        ConfigError: naming ``field``.
    """
    text = os.fsencode(os.path.abspath(os.fspath(path)))
    limits = {"PC_NAME_MAX": NAME_MAX, "PC_PATH_MAX": PATH_MAX}
    for name in limits:
        try:
            limits[name] = os.pathconf("/", name)
        except (OSError, ValueError, AttributeError):
            pass
    if len(text) >= limits["PC_PATH_MAX"]:
        raise ConfigError(
            field,
            f"is a path of {len(text)} bytes; the file system takes at most "
            f"{limits['PC_PATH_MAX'] - 1}",
        )
    longest = max(text.split(b"/"), key=len)
    if len(longest) > limits["PC_NAME_MAX"]:
        raise ConfigError(
            field,
            f"holds a name of {len(longest)} bytes ({longest[:20].decode(errors='replace')}...); "
            f"the file system takes at most {limits['PC_NAME_MAX']}",
        )


def validate_output_file(
    path: str | os.PathLike[str] | None, field: str, suffixes: Sequence[str] | None = None
) -> None:
    """Checks, before a run, that a file can be written at ``path``: a non-empty path with
    one of ``suffixes``, not a folder, in an existing writable folder.

    Args:
        path: the file to be written.
        field: the option named in the error.
        suffixes: accepted endings (lower case), or None for any.

    Raises:
        ConfigError: the file cannot be written there.
    """
    if path is None or not str(path).strip():
        raise ConfigError(field, "must name a file, got an empty path")
    check_path_length(path, field)
    p = Path(path)
    if suffixes and not str(path).lower().endswith(tuple(suffixes)):
        raise ConfigError(
            field, f"must be a {' or '.join(suffixes)} file name, got {checks.describe(str(path))}"
        )
    if p.is_dir():
        raise ConfigError(field, f"{path} is a folder; give a file name")
    parent = p.absolute().parent
    if not parent.is_dir():
        raise ConfigError(field, f"the folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(field, f"cannot write into {parent}")
    if p.exists() and not os.access(p, os.W_OK):
        raise ConfigError(field, f"{path} exists and is not writable")
