"""The shared parts of the two real-time programs of the real-robot path (docs/HARDWARE.md):
signals, the garbage collector, the timing summary and the zero-torque command.
``drive`` is :mod:`afsnc_drake.hardware.drive`, ``sim-robot``
:mod:`afsnc_drake.hardware.sim_robot`; what ``drive`` accepts from the wire
:mod:`afsnc_drake.hardware.wire`.
"""

import contextlib
import gc
import signal
import threading
import types
import typing
from collections.abc import Callable, Iterator

import numpy as np
import numpy.typing as npt
from drake import lcmt_iiwa_command


@contextlib.contextmanager
def stop_on_signals() -> Iterator[Callable[[], typing.Optional[int]]]:
    """Turns SIGINT (Ctrl-C) and SIGTERM into a flag for the duration of the block (in
    the main thread; elsewhere the flag only says False).

    Yields:
        A callable returning the signal number that asked to stop, or None.
    """
    state: dict[str, typing.Optional[int]] = {"signal": None}

    def handler(signum: int, frame: typing.Optional[types.FrameType]) -> None:
        state["signal"] = signum

    previous: dict[signal.Signals, typing.Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    try:
        yield lambda: state["signal"]
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def gc_paused(pause: bool) -> Iterator[None]:
    """Python's cyclic garbage collector off for the block (after a collection and
    ``gc.freeze``), when ``pause``."""
    if not pause:
        yield
        return
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


def _quantiles_ms(x: npt.ArrayLike) -> dict[str, typing.Optional[float]]:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {
        "p50": float(np.percentile(x, 50) * 1e3),
        "p99": float(np.percentile(x, 99) * 1e3),
        "max": float(x.max() * 1e3),
    }


def timing_summary(
    start: npt.ArrayLike, command: npt.ArrayLike, period: float
) -> dict[str, typing.Any]:
    """The real-time figures of a ``drive`` run.

    Args:
        start: (N,) wall time (s) each sample started: its status arrived (or its wait
            timed out).
        command: (N,) wall time (s) its command was published.
        period: T (s).

    Returns:
        A dict: ``compute_ms`` (command - start) and ``jitter_ms`` (|interval between
        consecutive commands - T|) as p50 / p99 / max, ``status_jitter_ms`` (the same of
        the starts: the robot's share of the command jitter), ``missed_deadlines``
        (samples whose command went out more than T after their start), ``samples``.
    """
    start = np.asarray(start, dtype=float)
    command = np.asarray(command, dtype=float)
    compute = command - start
    return {
        "samples": int(command.size),
        "period_ms": period * 1e3,
        "compute_ms": _quantiles_ms(compute),
        "jitter_ms": _quantiles_ms(np.abs(np.diff(command) - period)),
        "status_jitter_ms": _quantiles_ms(np.abs(np.diff(start) - period)),
        "missed_deadlines": int(np.sum(compute > period)),
    }


def zero_torque_command(num_joints: int, utime: int = 0) -> lcmt_iiwa_command:
    """A torque-only ``lcmt_iiwa_command`` of zero torque."""
    msg = lcmt_iiwa_command()
    msg.utime = int(utime)
    msg.num_joints = 0
    msg.joint_position = []
    msg.num_torques = int(num_joints)
    msg.joint_torque = [0.0] * int(num_joints)
    return msg


def set_realtime_priority(priority: int) -> typing.Optional[str]:
    """Puts this process under the SCHED_FIFO real-time policy at ``priority`` (1-99), as
    drake-iiwa-driver's ``--realtime`` does: the scheduler then runs it as soon as its
    status arrives, ahead of every normal process (it sleeps while it waits, so it does
    not starve them).

    Returns:
        None when set, else why not (one line).
    """
    import os

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (AttributeError, OSError, ValueError) as exc:
        return f"could not set SCHED_FIFO priority {priority}: {exc}"
    return None


def say(log: typing.Optional[typing.Callable[[str], object]], text: str) -> None:
    """``log(text)`` unless ``log`` is None."""
    if log is not None:
        log(text)


def format_quantiles(q: typing.Mapping[str, typing.Optional[float]]) -> str:
    """``p50 / p99 / max`` of a :func:`timing_summary` entry, ``-`` where missing."""
    return " / ".join("-" if q[k] is None else f"{q[k]:.3f}" for k in ("p50", "p99", "max"))
