"""The one-line output of the ``afsnc-drake`` command line: its program name, and the
handlers that print warnings and the log messages of Drake and Dask as one line each on
stderr while a command runs (the contract of :mod:`afsnc_drake.cli.app`)."""

import contextlib
import logging
import os
import signal
import sys
import typing
import warnings

from afsnc_drake.errors import Terminated

#: The program name every line of the command line starts with.
PROG = "afsnc-drake"


def adopt_dask_logging() -> None:
    """Imports Dask (which gives its loggers handlers of their own at import) and puts the
    one-line handler of :func:`one_line_warnings` in their place (ERROR and above)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return  # the sweep says how to install it
    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"]
    for name in ["distributed", *names]:
        logger = logging.getLogger(name)
        if logger.handlers or name == "distributed":
            logger.handlers[:] = [_OneLine(level=logging.ERROR)]
            logger.propagate = False


def printable(text: object) -> str:
    """``str(text)`` safe to print on a terminal: every control character (C0 but tab,
    DEL, C1: an ANSI escape, a carriage return, a newline) written as its Python escape
    (``\\x1b``, ``\\n``), so that text from a file (a scenario's name, a path) cannot
    forge a line, move the cursor or recolour the terminal."""
    return "".join(
        ch.encode("unicode_escape").decode("ascii")
        if (ord(ch) < 32 and ch != "\t") or 127 <= ord(ch) < 160
        else ch
        for ch in str(text)
    )


def one_line(text: object, limit: int = 400) -> str:
    """``str(text)`` as one line: its whitespace runs (newlines too) become one space, any
    other control character is escaped (:func:`printable`), and a line longer than
    ``limit`` characters is cut to ``limit`` ending in ``...``."""
    line = printable(" ".join(str(text).split()))
    return line if len(line) <= limit else line[: limit - 3] + "..."


class _OneLine(logging.Handler):
    """Prints a log record as one warning line on stderr."""

    one_line = True

    def emit(self, record: logging.LogRecord) -> None:
        """Prints ``afsnc-drake: warning: <logger>: <message>`` in one line.

        Args:
            record: the log record.
        """
        name = record.name.split(".")[0]
        text = record.getMessage().strip()
        if not text and record.exc_info and record.exc_info[1] is not None:
            exc = record.exc_info[1]
            text = f"{type(exc).__name__}: {exc}"
        print(f"{PROG}: warning: {name}: {one_line(text)}", file=sys.stderr)


@contextlib.contextmanager
def one_line_warnings() -> typing.Iterator[None]:
    """Prints warnings as one line each on stderr while a command runs: the library's own
    (:class:`~afsnc_drake.config.checks.InputWarning`) and the log messages of Drake and Dask.
    numpy's RuntimeWarnings about empty or overflowing arithmetic are dropped: what they concern
    (a metric over an empty window, a diverging state) is reported by the results."""

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: typing.TextIO | None = None,
        line: str | None = None,
    ) -> None:
        if issubclass(category, RuntimeWarning):
            return
        print(f"{PROG}: warning: {one_line(message)}", file=sys.stderr)

    # Drake's log (WARNING and above; its INFO lines are dropped: the command says what it
    # does) and Dask's client and local cluster (ERROR and above), one line each.
    levels = {"drake": logging.WARNING, "distributed": logging.ERROR, "asyncio": logging.ERROR}
    saved: dict[str, tuple[list[logging.Handler], bool]] = {}
    for name, level in levels.items():
        logger = logging.getLogger(name)
        saved[name] = logger.handlers[:], logger.propagate
        logger.handlers[:] = [_OneLine(level=level)]
        logger.propagate = False
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        try:
            yield
        finally:
            for name, (handlers, propagate) in saved.items():
                logger = logging.getLogger(name)
                logger.handlers[:], logger.propagate = handlers, propagate


#: The exit status of a command stopped by SIGTERM (128 + 15, as a shell reports it).
TERMINATED = 128 + signal.SIGTERM


def interrupted_status(exc: KeyboardInterrupt) -> int:
    """The exit status of a command stopped by ``exc``: 143 for SIGTERM
    (:class:`~afsnc_drake.errors.Terminated`), 130 for an interrupt (Ctrl-C)."""
    return 128 + exc.signum if isinstance(exc, Terminated) else 130


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def terminate_cleanly() -> typing.Iterator[None]:
    """While a command runs in the main thread, SIGTERM raises
    :class:`~afsnc_drake.errors.Terminated` (a KeyboardInterrupt) where the program is, so
    that a staged output folder is removed and the command says what happened, instead of
    the process dying with what it was writing left behind."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class _GuardedStdout:
    """sys.stdout that survives its reader going away (a closed pipe, a full device):
    the first failed write warns once on stderr, points the descriptor at /dev/null (so
    the interpreter's last flush cannot fail either) and drops the rest of the output;
    the command goes on and writes its files."""

    def __init__(self, stream: typing.TextIO) -> None:
        self._stream = stream
        self.lost = False

    def write(self, text: str) -> int:
        if not self.lost:
            try:
                return self._stream.write(text)
            except OSError as exc:
                self._lose(exc)
        return len(text)

    def flush(self) -> None:
        if not self.lost:
            try:
                self._stream.flush()
            except OSError as exc:
                self._lose(exc)

    def _lose(self, exc: OSError) -> None:
        self.lost = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass  # not a real descriptor (a test's capture)
        try:
            print(
                f"{PROG}: warning: stdout: cannot be written ({exc.strerror or exc}); the "
                "rest of the output is not printed, the files are still written",
                file=sys.stderr,
            )
        except OSError:
            pass

    def __getattr__(self, name: str) -> typing.Any:
        return getattr(self._stream, name)


@contextlib.contextmanager
def guarded_stdout() -> typing.Iterator[None]:
    """sys.stdout replaced by one that a closed pipe or a full device costs only the
    printing (:class:`_GuardedStdout`) while a command runs."""
    saved = sys.stdout
    guarded = _GuardedStdout(saved)
    sys.stdout = typing.cast(typing.TextIO, guarded)
    try:
        yield
    finally:
        guarded.flush()
        sys.stdout = saved
