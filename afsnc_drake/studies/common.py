"""What the studies (sweep, tune, evaluate) share: the configuration as plain data and its
hash input (:func:`config_json`), how a study runs its runs (:class:`RunnerOptions`) and
what it holds while it runs (:func:`study_session`: the exclusive lock of its output folder,
:func:`lock_folder`, its local Dask cluster, :func:`start_local_cluster`, :func:`start_dask`,
:func:`stop_dask`, and its progress bar), a scenario named relative to a study file
(:func:`resolve_scenario_name`) and the one reader of their JSON-lines journals
(:func:`read_journal`: ``results.jsonl`` of a sweep, ``trials.jsonl`` of a tune)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import errno
import json
import os
import typing
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from afsnc_drake.errors import ConfigError

#: What a dask backend says when the optional extra is not installed.
DASK_MISSING = "dask needs the optional extra: pip install 'afsnc_drake[distributed]'"


def config_json(cfg: typing.Any) -> typing.Any:
    """``cfg`` (a dataclass, dict or value, possibly nested, with numpy arrays) as plain
    JSON-able data: what workers get and what a study's id hashes."""

    def conv(x: typing.Any) -> typing.Any:
        if isinstance(x, np.ndarray):
            return x.tolist()
        if dataclasses.is_dataclass(x):
            fields = dataclasses.asdict(typing.cast(typing.Any, x))
            return {k: conv(v) for k, v in fields.items()}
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


@dataclasses.dataclass(frozen=True)
class RunnerOptions:
    """How a study (a sweep, a tune, an evaluation) runs its runs: the options
    ``--workers``, ``--backend``, ``--scheduler`` and ``--no-progress`` that ``sweep``,
    ``tune`` and ``evaluate`` share (checked by the sweep that runs them,
    :func:`~afsnc_drake.studies.sweep.run.run_sweep`).

    Attributes:
        workers: worker processes (None: one per CPU).
        backend: ``local`` (worker processes) or ``dask`` (Dask distributed).
        scheduler: a Dask scheduler's address; None with ``dask`` starts a LocalCluster.
        progress: show a tqdm progress bar.
    """

    workers: int | None = None
    backend: str = "local"
    scheduler: str | None = None
    progress: bool = True

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RunnerOptions:
        """The options of a parsed command line (``--workers``, ``--backend``,
        ``--scheduler``, ``--no-progress``)."""
        return cls(
            workers=args.workers,
            backend=args.backend,
            scheduler=args.scheduler,
            progress=not args.no_progress,
        )

    def check(self) -> RunnerOptions:
        """Checks the options before a study writes anything: ``workers`` None or an
        integer in [1, 1024], ``backend`` local or dask, ``scheduler`` a Dask address
        (with ``dask`` only).

        Returns:
            The options.

        Raises:
            ConfigError: naming ``--workers``, ``--backend`` or ``--scheduler``.
        """
        from afsnc_drake.config import checks
        from afsnc_drake.studies.sweep.config import check_scheduler_address

        if self.workers is not None:
            checks.integer(self.workers, "--workers", low=1, high=1024)
        checks.choice(self.backend, "--backend", ("local", "dask"))
        if self.scheduler is not None:
            if self.backend != "dask":
                raise ConfigError("--scheduler", "needs --backend dask")
            check_scheduler_address(self.scheduler)
        return self

    @classmethod
    def of(
        cls,
        options: RunnerOptions | None,
        workers: int | None = None,
        backend: str = "local",
        scheduler: str | None = None,
        progress: bool = True,
    ) -> RunnerOptions:
        """The options of a study function that takes them either as ``options`` or as
        the keywords ``workers``, ``backend``, ``scheduler`` and ``progress`` (their
        defaults: the defaults of this class).

        Raises:
            TypeError: ``options`` and a keyword other than its default, both given.
        """
        keywords = cls(workers, backend, scheduler, progress)
        if options is None:
            return keywords
        if keywords != cls():
            raise TypeError("pass options= or workers/backend/scheduler/progress, not both")
        return options


class StudySession:
    """What a study holds while it runs (made by :func:`study_session`): the lock of its
    output folder, the local Dask cluster its sweeps share (:meth:`start_cluster`) and its
    progress bar (:meth:`progress_bar`); :meth:`close` closes them (the bar, the cluster,
    then the lock).

    Attributes:
        options: the study's :class:`RunnerOptions`.
        scheduler: the Dask scheduler the study's sweeps use (``options.scheduler``, or
            the address of the cluster :meth:`start_cluster` started; None: none).
    """

    def __init__(self, lock: typing.IO, options: RunnerOptions) -> None:
        self.options = options
        self.scheduler = options.scheduler
        self._lock = lock
        self._cluster: tuple | None = None
        self._bar: typing.Any = None

    def start_cluster(self) -> None:
        """With the ``dask`` backend and no scheduler, starts one LocalCluster of
        ``options.workers`` for all the study's sweeps (:func:`start_dask`); otherwise
        nothing.

        Raises:
            ConfigError: naming ``--backend`` when dask is not installed.
        """
        if self.options.backend == "dask" and self.scheduler is None:
            self.scheduler, self._cluster = start_dask(self.options.workers)

    def sweep_options(self) -> RunnerOptions:
        """The options of each sweep the study runs: its workers and backend, the
        session's scheduler and no progress bar of their own."""
        return dataclasses.replace(self.options, scheduler=self.scheduler, progress=False)

    def progress_bar(self, total: int, unit: str, desc: str, initial: int = 0) -> typing.Any:
        """The study's tqdm progress bar on stderr (closed by :meth:`close`), or None
        without ``options.progress``."""
        if self.options.progress:
            import sys

            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, unit=unit, file=sys.stderr, desc=desc)
        return self._bar

    def close(self) -> None:
        """Closes the progress bar, then the cluster (:func:`stop_dask`), then frees the
        lock (freed even if closing the others fails)."""
        try:
            if self._bar is not None:
                self._bar.close()
            stop_dask(self._cluster)
        finally:
            self._lock.close()


@contextlib.contextmanager
def study_session(out: Path, options: RunnerOptions) -> Iterator[StudySession]:
    """Checks ``out`` and the options (before anything is written), creates the folder
    ``out`` and locks it (:func:`lock_folder`) for the ``with`` block, in which the study
    may start its cluster and progress bar (a :class:`StudySession`); they are closed when
    the block ends, however it ends. A write that fails in the block because the disk is
    full or the folder is read-only (:data:`WRITE_ERRNOS`) becomes one ConfigError naming
    ``--out``: every finished run is already in the study's journal, so the study goes on
    with ``--resume`` once the disk has room.

    Raises:
        ConfigError: naming ``--out`` (a path that cannot be a folder, another study
            holds the lock, the disk is full or read-only) or a bad option.
    """
    from afsnc_drake.config.paths import validate_output_folder

    validate_output_folder(out)
    options.check()
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        session = StudySession(lock_folder(out), options)
    except OSError as exc:
        raise write_error(out, exc) from None
    try:
        yield session
    except OSError as exc:
        if exc.errno not in WRITE_ERRNOS:
            raise
        raise write_error(out, exc) from None
    finally:
        session.close()


#: The errors of a write that the disk refuses (full, over quota, read-only, too large,
#: not permitted): a study stops with one line, its journal kept for ``--resume``.
WRITE_ERRNOS = frozenset(
    getattr(errno, name)
    for name in ("ENOSPC", "EDQUOT", "EROFS", "EFBIG", "EACCES", "EPERM")
    if hasattr(errno, name)
)


def write_error(out: Path, exc: OSError) -> ConfigError:
    """The one-line error of a study whose folder ``out`` could not be written (``exc``):
    the reason first, then the file (relative to ``out``), then how to go on."""
    where = ""
    if exc.filename:
        try:
            where = f" ({Path(exc.filename).relative_to(out)})"
        except ValueError:
            where = f" ({exc.filename})"
    return ConfigError(
        "--out",
        f"cannot write into {out}: {exc.strerror or exc}{where}; the finished runs stay there: "
        "make room (or make it writable) and continue with --resume",
    )


def read_journal(
    path: typing.Union[str, Path],
    check: typing.Optional[typing.Callable[[typing.Any], None]] = None,
    strict: bool = False,
    repair: bool = False,
    what: str = "run record",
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
        what: what a line is, in the reason of a problem.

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
            reason = "incomplete (an interrupted write)" if last else f"not a {what} ({exc})"
            problems.append((number, reason, raw))
            continue
        records.append(record)
    return records, problems


def check_sweeps(
    sweeps: typing.Sequence[tuple], rename: typing.Callable[[int, str], typing.Optional[str]]
) -> None:
    """Checks the sweeps a study will run (each ``(label, SweepConfig)``) as
    :func:`~afsnc_drake.studies.sweep.run.run_sweep` checks them (their fields, sizes,
    scenario with its duration and every parameter value), before the study writes
    anything, so that a bad study file fails up front naming the field the user wrote.

    Args:
        sweeps: the (label, SweepConfig) pairs.
        rename: ``rename(index, field)`` gives the study file's field for the field of
            the ``index``-th sweep (None: the sweep's field).

    Raises:
        ConfigError: naming the study file's field.
    """
    from afsnc_drake.studies.sweep.config import check_sweep
    from afsnc_drake.studies.sweep.study import study_of

    for index, (_, cfg) in enumerate(sweeps):
        try:
            check_sweep(cfg)
            study_of(cfg)
        except ConfigError as exc:
            raise ConfigError(rename(index, exc.field) or exc.field, exc.message) from None


def read_manifest(path: Path) -> typing.Any:
    """A study's JSON manifest (``tune.json``, ``evaluate.json``), or None when it does
    not read as a JSON object (garbled, cut, not UTF-8)."""
    try:
        data = json.loads(Path(path).read_bytes().decode("utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


def warn_manifest_rewritten(path: Path) -> None:
    """Warns that a study's damaged manifest is written again: each of the study's
    sweeps still checks, from its own ``sweep.json``, that its runs are of this study."""
    import warnings

    from afsnc_drake.config.checks import InputWarning

    warnings.warn(
        InputWarning(
            "--resume",
            f"{path} was damaged: written again (each of the study's sweeps checks its own "
            "sweep.json, so runs of another study are still refused)",
        ),
        stacklevel=3,
    )


def repair_journal(
    path: Path, problems: typing.Sequence[tuple], skipped: Path, redone: str, stacklevel: int = 3
) -> None:
    """Rewrites the journal ``path`` without its damaged lines (``problems``, as
    :func:`read_journal` gives them), which are appended to ``skipped`` (so that nothing
    is destroyed), warning about each (the first five, then how many more).

    Args:
        path: the journal.
        problems: (line number, reason, raw line) of each damaged line.
        skipped: the file that keeps the damaged lines.
        redone: what becomes of a skipped line's work, e.g. ``its run is done again``.
        stacklevel: of the warnings.
    """
    import warnings

    from afsnc_drake.config.checks import InputWarning
    from afsnc_drake.files.outputs import write_bytes

    bad = {number for number, _, _ in problems}
    kept = [line for i, line in enumerate(path.read_bytes().split(b"\n"), 1) if i not in bad]
    with open(skipped, "ab") as f:
        for number, reason, raw in problems:
            f.write(f"# line {number}: {reason}\n".encode() + raw + b"\n")
    write_bytes(path, b"\n".join(line for line in kept if line.strip()) + b"\n")
    for number, reason, _ in problems[:5]:
        warnings.warn(
            InputWarning(
                "--resume",
                f"{path} line {number} is {reason}: skipped (kept in {skipped.name}); {redone}",
            ),
            stacklevel=stacklevel,
        )
    if len(problems) > 5:
        warnings.warn(
            InputWarning("--resume", f"and {len(problems) - 5} more damaged lines skipped"),
            stacklevel=stacklevel,
        )
