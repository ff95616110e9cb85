"""What the studies (sweep, tune, evaluate) share: the configuration as plain data and its
hash input (:func:`config_json`), the exclusive lock of an output folder
(:func:`lock_folder`), a scenario named relative to a study file
(:func:`resolve_scenario_name`), the local Dask cluster of a study (:func:`start_local_cluster`,
:func:`start_dask`, :func:`stop_dask`) and the one reader of their JSON-lines journals
(:func:`read_journal`: ``results.jsonl`` of a sweep, ``trials.jsonl`` of a tune)."""

import dataclasses
import json
import os
import typing
from pathlib import Path

import numpy as np

from afsnc_drake.errors import ConfigError

#: What a dask backend says when the optional extra is not installed.
DASK_MISSING = "dask needs the optional extra: pip install 'afsnc_drake[distributed]'"


def config_json(cfg: typing.Any) -> typing.Any:
    """``cfg`` (a dataclass, dict or value, possibly nested, with numpy arrays) as plain
    JSON-able data: what workers get and what a study's id hashes."""

    def conv(x):
        if isinstance(x, np.ndarray):
            return x.tolist()
        if dataclasses.is_dataclass(x):
            return {k: conv(v) for k, v in dataclasses.asdict(x).items()}
        if isinstance(x, dict):
            return {k: conv(v) for k, v in x.items()}
        return x

    return conv(cfg)


def lock_folder(out: Path) -> typing.IO:
    """An exclusive lock on the folder ``out`` for a study's lifetime (freed by the OS even
    if the process is killed), so that two studies never append to one results file.

    Returns:
        The open lock file; closing it frees the lock.

    Raises:
        ConfigError: naming ``--out`` when another study holds the lock.
    """
    lock = open(out / ".lock", "w")
    try:
        import fcntl

        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except ImportError:  # not POSIX: no lock
        pass
    except OSError:
        lock.close()
        raise ConfigError("--out", f"another sweep is running in {out}") from None
    return lock


def resolve_scenario_name(name: str, base_dir: typing.Union[str, Path]) -> str:
    """A scenario named in a study file: a preset stays a name; a relative path resolves
    against ``base_dir`` (the study file's folder) when that file exists."""
    from afsnc_drake.config.scenario import PRESETS

    if name in PRESETS or os.path.isabs(name):
        return name
    candidate = Path(base_dir) / name
    return str(candidate.resolve()) if candidate.is_file() else name


def start_local_cluster(workers: typing.Optional[int]) -> tuple:
    """A Dask LocalCluster of ``workers`` single-threaded worker processes (None: one per
    CPU) and a Client of it, which waits for the workers: ``(cluster, client)``.

    Raises:
        ConfigError: naming ``--backend`` when dask is not installed.
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("--backend", DASK_MISSING) from None
    cluster = LocalCluster(
        n_workers=int(workers or os.cpu_count() or 1),
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
    )
    return cluster, Client(cluster)


def start_dask(workers: typing.Optional[int]) -> tuple:
    """A LocalCluster for all the sweeps of a study: its scheduler address and what
    :func:`stop_dask` closes."""
    cluster, client = start_local_cluster(workers)
    return cluster.scheduler_address, (cluster, client)


def stop_dask(cluster: typing.Optional[tuple]) -> None:
    """Closes what :func:`start_dask` started (the client, then the cluster); None:
    nothing was started."""
    if cluster is not None:
        cluster[1].close()
        cluster[0].close()


def read_journal(
    path: typing.Union[str, Path],
    check: typing.Optional[typing.Callable[[typing.Any], None]] = None,
    strict: bool = False,
    repair: bool = False,
) -> tuple:
    """Reads a journal of one JSON object per line (``results.jsonl``, ``trials.jsonl``).

    Args:
        path: the file (missing: no records).
        check: called with each parsed line; raises ValueError for a line that is not a
            record of this journal.
        strict: a line that does not parse (or fails ``check``) raises, instead of being
            reported among the problems.
        repair: a trailing partial line (an interrupted write) is cut from the file and
            not read.

    Returns:
        (records, problems): the records that parse, and (line number, reason, raw line)
        for every line that does not (a garbled line, or a last line cut by an
        interrupted write).
    """
    path = Path(path)
    if not path.exists():
        return [], []
    data = path.read_bytes()
    if repair:
        end = data.rfind(b"\n") + 1
        if end < len(data):
            with open(path, "r+b") as f:
                f.truncate(end)
        data = data[:end]
    records, problems = [], []
    lines = data.split(b"\n")
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        last = number == len(lines)
        try:
            record = json.loads(raw.decode("utf-8"))
            if check is not None:
                check(record)
        except (ValueError, UnicodeDecodeError) as exc:
            if strict:
                raise
            reason = "incomplete (an interrupted write)" if last else f"not a run record ({exc})"
            problems.append((number, reason, raw))
            continue
        records.append(record)
    return records, problems
