"""The one-line output of the ``afsnc-drake`` command line: its program name, and the
handlers that print warnings and the log messages of Drake and Dask as one line each on
stderr while a command runs (the contract of :mod:`afsnc_drake.cli.app`)."""

import contextlib
import logging
import sys
import typing
import warnings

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


def one_line(text: object, limit: int = 400) -> str:
    """``str(text)`` as one line: its whitespace runs (newlines too) become one space, and
    a line longer than ``limit`` characters is cut to ``limit`` ending in ``...``."""
    line = " ".join(str(text).split())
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
