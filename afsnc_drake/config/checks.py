"""The one checker of values (THEORY.md section 6): numbers, integers, per-joint lists and
the other small things a scenario, a sweep file or a constructor argument holds.

Every check raises :class:`~afsnc_drake.errors.ConfigError` naming the field path and what is
accepted, and formats the offending value with :func:`describe`, which never formats an
unbounded value: YAML aliases can make a list of lists that holds 10^9 numbers in a few
bytes of memory (a "billion laughs"), and ``repr`` of it runs out of memory.

The scenario's resolve pass (:mod:`afsnc_drake.config.resolve`, :mod:`afsnc_drake.model.resolve`),
the controller parameters (:mod:`afsnc_drake.config.params`) and the sweep
(:mod:`afsnc_drake.studies.sweep`) all use these.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import typing
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from afsnc_drake.errors import ConfigError

_T = typing.TypeVar("_T")

#: Longest text :func:`describe` returns.
DESCRIBE_LIMIT = 60


def describe(value: typing.Any, limit: int = DESCRIBE_LIMIT) -> str:
    """A short, bounded description of ``value`` for an error message, in YAML's words
    (``null``, ``true``): containers are described element by element only until
    ``limit`` characters are used, so a value of any size (or sharing) costs O(limit).

    Args:
        value: anything.
        limit: the most characters returned (about).
    """
    parts: list[str] = []
    _describe_into(value, parts, [limit], 0)
    text = "".join(parts)
    return text if len(text) <= limit + 3 else text[:limit] + "..."


def _describe_into(value: typing.Any, parts: list[str], budget: list[int], depth: int) -> None:
    if budget[0] <= 0:
        parts.append("...")
        return
    if value is None:
        text = "null"
    elif isinstance(value, (bool, np.bool_)):
        text = "true" if value else "false"
    elif isinstance(value, (int, np.integer)):
        value = int(value)
        text = str(value) if abs(value) < 10**30 else f"an integer of {value.bit_length()} bits"
    elif isinstance(value, (float, np.floating)):
        text = f"{float(value):g}" if math.isfinite(value) else str(float(value))
    elif isinstance(value, str):
        text = repr(value[: budget[0]]) + ("..." if len(value) > budget[0] else "")
    elif isinstance(value, np.ndarray):
        if value.ndim == 0 and value.dtype.kind in "biuf":
            return _describe_into(value.item(), parts, budget, depth)
        if value.size <= 8 and value.ndim <= 1 and value.dtype.kind in "biuf":
            return _describe_into(value.tolist(), parts, budget, depth)
        text = f"an array of shape {value.shape}"
    elif isinstance(value, (list, tuple)):
        if depth >= 3:
            text = f"a list of {len(value)}" if value else "[]"
        else:
            parts.append("[")
            budget[0] -= 1
            for i, item in enumerate(value):
                if budget[0] <= 0:
                    parts.append(f"... ({len(value)} items)")
                    break
                if i:
                    parts.append(", ")
                    budget[0] -= 2
                _describe_into(item, parts, budget, depth + 1)
            parts.append("]")
            return
    elif isinstance(value, dict):
        if depth >= 3:
            text = f"a mapping of {len(value)} keys"
        else:
            parts.append("{")
            budget[0] -= 1
            for i, (key, item) in enumerate(value.items()):
                if budget[0] <= 0:
                    parts.append(f"... ({len(value)} keys)")
                    break
                if i:
                    parts.append(", ")
                    budget[0] -= 2
                _describe_into(key, parts, budget, depth + 1)
                parts.append(": ")
                budget[0] -= 2
                _describe_into(item, parts, budget, depth + 1)
            parts.append("}")
            return
    else:
        text = f"a {type(value).__name__}"
    parts.append(text)
    budget[0] -= len(text)


_PLAIN_KEY = re.compile(r"[A-Za-z0-9_.\-\[\]]{1,80}")


def join_key(path: str, key: typing.Any) -> str | None:
    """The field path of ``key`` under ``path``, or None when the key is not a plain name
    (spaces, punctuation, control characters, very long): such a key is then named in
    the message, and the error names ``path``.

    Args:
        path: the parent's field path ("" at the root).
        key: the mapping key (from a YAML document: anything).
    """
    if isinstance(key, bool) or not isinstance(key, (str, int)):
        return None
    key = str(key)
    if not _PLAIN_KEY.fullmatch(key):
        return None
    return f"{path}.{key}" if path else key


def is_number(value: typing.Any) -> bool:
    """A real number (int or float, numpy scalars included), not a bool."""
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real)


def bounds_text(
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> str:
    """``> 0``, ``>= 0``, ``<= 1`` or ``in [0, 1]`` (None: no bound)."""
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {low:g}"
    if high is not None:
        return f"{'<' if high_open else '<='} {high:g}"
    return "finite"


def _outside(
    x: float | np.ndarray,
    low: float | None,
    high: float | None,
    low_open: bool,
    high_open: bool,
) -> bool:
    """Whether any value of ``x`` (a float or an array) is outside the bounds."""
    if low is not None:
        below = (x <= low) if low_open else (x < low)
        if np.any(below):
            return True
    if high is not None:
        above = (x >= high) if high_open else (x > high)
        if np.any(above):
            return True
    return False


def number(
    value: typing.Any,
    path: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """A finite real number within the bounds.

    Args:
        value: the value to check.
        path: the field path named in the error.
        low: lower bound (None: none).
        high: upper bound (None: none).
        low_open: whether ``low`` itself is refused.
        high_open: whether ``high`` itself is refused.

    Returns:
        The value as a float.

    Raises:
        ConfigError: not a number, not finite or out of bounds.
    """
    if not is_number(value):
        raise ConfigError(path, f"must be a number, got {describe(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(path, f"must be finite, got {describe(x)}")
    if _outside(x, low, high, low_open, high_open):
        raise ConfigError(
            path, f"must be {bounds_text(low, high, low_open, high_open)}, got {describe(x)}"
        )
    return x


def period(value: typing.Any, path: str) -> float:
    """A time period: a finite number of seconds > 0.

    Args:
        value: the value to check.
        path: the field path named in the error.
    """
    if not is_number(value):
        raise ConfigError(path, f"must be a number of seconds > 0, got {describe(value)}")
    return number(value, path, low=0.0, low_open=True)


def integer(
    value: typing.Any, path: str, low: float | None = None, high: float | None = None
) -> int:
    """An integer (a Python or numpy int; not a bool, not a float such as 2.0).

    Args:
        value: the value to check.
        path: the field path named in the error.
        low: smallest accepted value (None: none).
        high: largest accepted value (None: none).

    Returns:
        The value as an int.
    """
    accepted = "an integer" + ("" if low is None and high is None else " " + bounds_text(low, high))
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ConfigError(path, f"must be {accepted}, got {describe(value)}")
    k = int(value)
    if (low is not None and k < low) or (high is not None and k > high):
        raise ConfigError(path, f"must be {accepted}, got {describe(k)}")
    return k


def seed(value: typing.Any, path: str) -> int:
    """A random seed: an integer in [0, 2^32 - 1]."""
    return integer(value, path, low=0, high=2**32 - 1)


def boolean(value: typing.Any, path: str) -> bool:
    """``true`` or ``false`` (a bool or numpy bool)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(path, f"must be true or false, got {describe(value)}")
    return bool(value)


def choice(value: typing.Any, path: str, options: Sequence[str]) -> str:
    """One of ``options`` (strings).

    Args:
        value: the value to check.
        path: the field path named in the error.
        options: the accepted values.
    """
    if not isinstance(value, str) or value not in options:
        raise ConfigError(path, f"must be one of {', '.join(options)}, got {describe(value)}")
    return value


def text(value: typing.Any, path: str, what: str = "a string", allow_empty: bool = True) -> str:
    """A string.

    Args:
        value: the value to check.
        path: the field path named in the error.
        what: how the accepted value is called in the error.
        allow_empty: whether ``""`` is accepted.
    """
    if not isinstance(value, str) or (not allow_empty and not value):
        raise ConfigError(path, f"must be {what}, got {describe(value)}")
    return value


def file_path(value: typing.Any, path: str, what: str = "a file path") -> str:
    """A non-empty file path (a string or an ``os.PathLike``), as a string.

    Args:
        value: the value to check.
        path: the field path named in the error.
        what: how the accepted value is called in the error.
    """
    if not isinstance(value, (str, os.PathLike)) or not str(value):
        raise ConfigError(path, f"must be {what}, got {describe(value)}")
    return str(value)


#: What :func:`lcm_url` accepts, as its messages say it.
LCM_URL_ACCEPTED = (
    "memq:// (in-process) or udpm://ADDR:PORT?ttl=N with a multicast ADDR "
    "(224.0.0.0 to 239.255.255.255), a PORT in 1-65535 and ttl 0 (this host) or 1 (the "
    "local network), e.g. udpm://239.255.76.67:7667?ttl=0"
)
_UDPM = re.compile(r"udpm://(?P<addr>[^:/?]*):(?P<port>[^?]*)(?:\?(?P<options>.*))?")


def lcm_url(value: typing.Any, path: str) -> str:
    """An LCM URL the real-robot path accepts (docs/HARDWARE.md): ``memq://`` or
    ``udpm://ADDR:PORT?ttl=N`` with ADDR a dotted multicast IPv4 address (224.0.0.0/4),
    PORT an integer in 1-65535 and N 0 or 1 (``?ttl=N`` may be left out: LCM's default is
    0). Anything else (``file://`` logs, a unicast address, options other than ``ttl``)
    is refused before an ``lcm.DrakeLcm`` is made of it (which accepts a bad URL with a
    line on stderr and then neither sends nor receives).

    Args:
        value: the value to check.
        path: the field path (or option) named in the error.

    Returns:
        The URL, unchanged.
    """
    if not isinstance(value, str) or not value:
        raise ConfigError(path, f"must be an LCM URL: {LCM_URL_ACCEPTED}; got {describe(value)}")
    if value == "memq://":
        return value

    def refuse(why: str) -> typing.NoReturn:
        raise ConfigError(path, f"{why} in {describe(value)}: must be {LCM_URL_ACCEPTED}")

    match = _UDPM.fullmatch(value)
    if match is None:
        scheme = value.split("://", 1)[0] if "://" in value else None
        refuse(
            "not an LCM URL"
            if scheme is None
            else f"the scheme {describe(scheme)} is not accepted"
            if scheme not in ("memq", "udpm")
            else "not of the accepted form"
        )
    octets = match["addr"].split(".")
    if len(octets) != 4 or not all(o.isdigit() and len(o) <= 3 and int(o) <= 255 for o in octets):
        refuse(f"the address {describe(match['addr'])} is not a dotted IPv4 address")
    if not 224 <= int(octets[0]) <= 239:
        refuse(f"the address {match['addr']} is not a multicast address (224.0.0.0/4)")
    port = match["port"]
    if not (port.isdigit() and 1 <= int(port) <= 65535):
        refuse(f"the port {describe(port)} is not an integer in 1-65535")
    options = match["options"]
    if options is not None:
        for option in options.split("&"):
            key, _, val = option.partition("=")
            if key != "ttl":
                refuse(f"the option {describe(option)} is not accepted (only ttl)")
            if val not in ("0", "1"):
                refuse(f"ttl={describe(val)} is not 0 or 1")
    return value


def compensation_fits_plant(delay: int, time_step: float, path: str, why: str = "") -> None:
    """Delay compensation through LCM needs a continuous simulated plant:
    ``delay_compensation: 1`` with a discrete ``plant.time_step`` diverged on the iiwa in
    the one-diagram LCM loop, at t = 0.08 s with h = T = 5 ms and at 1.1 s with h = 1 ms
    (docs/HARDWARE.md, "Faults on the wire"; probably because the robot's status, published
    just before t_k, reports the discrete plant's last update, up to a sample older than the
    compensator assumes: not verified). The direct loop with ``faults.actuation_delay: 1``
    and h = T tracks (20 s, no divergence) and is not refused.

    Args:
        delay: the controller's delay compensation (samples, as the loop resolved it).
        time_step: ``plant.time_step`` (s; 0 is continuous).
        path: the compensation's field path (``controllers.<kind>.delay_compensation``).
        why: where the value came from, for the message (e.g. the interface's default).

    Raises:
        ConfigError: ``delay`` > 0 and ``time_step`` > 0.
    """
    if delay > 0 and time_step > 0:
        raise ConfigError(
            path,
            f"is {delay}{why} with a discrete plant (plant.time_step: {time_step:g}): the "
            "compensated loop diverges on it (the iiwa: at 0.08 s with a time step of 5 ms, "
            "1.1 s with 1 ms); use "
            f"plant.time_step: 0 (continuous) or set {path.rsplit('.', 1)[-1]}: 0",
        )


def instance(value: typing.Any, cls: type[_T], path: str) -> _T:
    """``value`` itself when it is a ``cls`` (a dataclass of the scenario, say)."""
    if not isinstance(value, cls):
        raise ConfigError(path, f"must be a {cls.__name__}, got {describe(value)}")
    return value


def vector(
    value: typing.Any,
    size: int,
    path: str,
    what: str = "each",
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    scalar: bool = True,
) -> np.ndarray:
    """A number (broadcast) or a flat list of ``size`` numbers, each finite and within the
    bounds, as a read-only float array of shape ``(size,)``.

    The shape is checked before any conversion, so a nested list (however large, however
    shared) is refused after looking at its first levels only.

    Args:
        value: a number, a list or tuple of numbers, or a 0-d or 1-d numeric array.
        size: the number of values wanted.
        path: the field path named in the error.
        what: what the ``size`` values are, for the error (``one per joint``).
        low: lower bound of every value (None: none).
        high: upper bound of every value (None: none).
        low_open: whether ``low`` itself is refused.
        high_open: whether ``high`` itself is refused.
        scalar: whether one number (applied to all) is accepted.

    Raises:
        ConfigError: wrong shape or type, not finite or out of bounds.
    """
    accepted = (
        f"a number or a list of {size} numbers ({what})"
        if scalar
        else f"a list of {size} numbers ({what})"
    )
    if is_number(value):
        if not scalar:
            raise ConfigError(path, f"must be {accepted}, got {describe(value)}")
        arr = np.full(size, float(value))
    elif isinstance(value, np.ndarray):
        if value.ndim != 1 or value.dtype.kind not in "iuf":
            raise ConfigError(path, f"must be {accepted}, got {describe(value)}")
        if value.shape[0] != size:
            raise ConfigError(path, f"must be {accepted}, got {value.shape[0]} values")
        arr = value.astype(float)
    elif isinstance(value, (list, tuple)):
        if len(value) != size:
            raise ConfigError(path, f"must be {accepted}, got {len(value)} values")
        for item in value:
            if not is_number(item):
                raise ConfigError(path, f"must be {accepted}, got {describe(value)}")
        arr = np.array([float(item) for item in value], dtype=float)
    else:
        raise ConfigError(path, f"must be {accepted}, got {describe(value)}")
    if not np.isfinite(arr).all():
        raise ConfigError(path, f"must be finite, got {describe(arr.tolist())}")
    if _outside(arr, low, high, low_open, high_open):
        raise ConfigError(
            path,
            f"must be {bounds_text(low, high, low_open, high_open)} ({what}), "
            f"got {describe(arr.tolist())}",
        )
    arr.flags.writeable = False
    return arr


def per_joint(
    value: typing.Any,
    n: int,
    path: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> np.ndarray:
    """:func:`vector` with one value per joint of an n-joint arm.

    Args:
        value: a number or a list of n numbers.
        n: the number of joints.
        path: the field path named in the error.
        low: lower bound (None: none).
        high: upper bound (None: none).
        low_open: whether ``low`` itself is refused.
        high_open: whether ``high`` itself is refused.
    """
    return vector(value, n, path, "one per joint", low, high, low_open, high_open)


def frozen(arr: npt.ArrayLike) -> np.ndarray:
    """A read-only float copy of ``arr`` (for the frozen dataclasses of resolved values)."""
    out = np.array(arr, dtype=float)
    out.flags.writeable = False
    return out


class InputWarning(UserWarning):
    """An input that runs, but not as its file may suggest (a URDF effort limit that Drake
    clamped the torque at, say). The command line prints it as one line
    ``afsnc-drake: warning: <field>: <message>``.

    Args:
        field: the field path or option it is about.
        message: what happened.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")
