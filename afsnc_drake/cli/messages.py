"""The one-line output of the ``afsnc-drake`` command line: its program name, and the
handlers that print warnings and the log messages of Drake and Dask as one line each on
stderr while a command runs (the contract of :mod:`afsnc_drake.cli.app`)."""

import contextlib
import logging
import sys
import warnings

PROG = "afsnc-drake"


def _adopt_dask_logging():
    """Imports Dask (which gives its loggers handlers of their own at import) and puts the
    one-line handler of :func:`_one_line_warnings` in their place (ERROR and above)."""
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


def _one_line(text, limit=400):
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


class _OneLine(logging.Handler):
    """Prints a log record as one warning line on stderr."""

    one_line = True

    def emit(self, record):
        """Prints ``afsnc-drake: warning: <logger>: <message>`` in one line.

        Args:
            record: the log record.
        """
        name = record.name.split(".")[0]
        text = record.getMessage().strip()
        if not text and record.exc_info and record.exc_info[1] is not None:
            exc = record.exc_info[1]
            text = f"{type(exc).__name__}: {exc}"
        print(f"{PROG}: warning: {name}: {_one_line(text)}", file=sys.stderr)


@contextlib.contextmanager
def _one_line_warnings():
    """Prints warnings as one line each on stderr while a command runs: the library's own
    (:class:`~afsnc_drake.config.checks.InputWarning`) and the log messages of Drake and Dask.
    numpy's
    RuntimeWarnings about empty or overflowing arithmetic are dropped: what they concern
    (a metric over an empty window, a diverging state) is reported by the results."""

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RuntimeWarning):
            return
        print(f"{PROG}: warning: {_one_line(message)}", file=sys.stderr)

    # Drake's log (WARNING and above; its INFO lines are dropped: the command says what it
    # does) and Dask's client and local cluster (ERROR and above), one line each.
    levels = {"drake": logging.WARNING, "distributed": logging.ERROR, "asyncio": logging.ERROR}
    saved = {}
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
