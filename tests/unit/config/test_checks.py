"""The one checker of values (afsnc_drake.config.checks): what it accepts, what it says, and that
describing a value never costs more than the description."""

import time

import numpy as np
import pytest

from afsnc_drake.config import checks
from afsnc_drake.errors import ConfigError


def _bomb(levels=9, width=9):
    value = [1.0] * width
    for _ in range(levels - 1):
        value = [value] * width  # shared, as YAML aliases make it: 9^9 numbers
    return value


def test_describe_is_bounded_for_a_shared_nested_list():
    t0 = time.perf_counter()
    text = checks.describe(_bomb())
    assert time.perf_counter() - t0 < 0.1
    assert len(text) <= checks.DESCRIBE_LIMIT + 3 and text.startswith("[[[")


@pytest.mark.parametrize(
    "value, text",
    [
        (None, "null"),
        (True, "true"),
        (2.5, "2.5"),
        ("x" * 100, "'" + "x" * 59),
        (10**400, "an integer of 1329 bits"),
    ],
)
def test_describe_speaks_yaml_and_cuts_long_values(value, text):
    assert checks.describe(value).startswith(text)


def test_a_nested_list_is_refused_after_looking_at_its_first_level():
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        checks.per_joint([_bomb(), 1.0], 2, "controllers.afsnc.k1")
    assert time.perf_counter() - t0 < 0.1
    assert info.value.field == "controllers.afsnc.k1" and len(info.value.message) < 160


@pytest.mark.parametrize(
    "value, expected",
    [(2, [2.0, 2.0]), (np.array(3.0), [3.0, 3.0]), ([1, 2.5], [1.0, 2.5]), ((4, 5), [4.0, 5.0])],
)
def test_per_joint_broadcasts_a_number_and_keeps_a_list(value, expected):
    out = checks.per_joint(value, 2, "f", low=0.0, low_open=True)
    assert out.tolist() == expected and not out.flags.writeable


@pytest.mark.parametrize(
    "value, words",
    [
        ([1.0], "got 1 values"),
        ([1.0, "x"], "a number or a list of 2 numbers"),
        ([1.0, True], "a number or a list of 2 numbers"),
        ([1.0, float("nan")], "must be finite"),
        ([1.0, 0.0], "must be > 0 (one per joint)"),
        (np.zeros((2, 2)), "a number or a list of 2 numbers"),
    ],
)
def test_per_joint_refuses_with_what_is_accepted(value, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        checks.per_joint(value, 2, "f", low=0.0, low_open=True)


@pytest.mark.parametrize("value", [2.0, True, "3", None, 2**40])
def test_integer_refuses_what_is_not_an_int_in_range(value):
    with pytest.raises(ConfigError, match=r"must be an integer in \[0, 100\]"):
        checks.integer(value, "f", low=0, high=100)


def test_number_names_its_bounds():
    assert checks.number(0.0, "f", low=0.0) == 0.0
    with pytest.raises(ConfigError, match=r"must be > 0, got 0"):
        checks.number(0.0, "f", low=0.0, low_open=True)
    with pytest.raises(ConfigError, match=r"must be in \[0, 1\], got 2"):
        checks.number(2, "f", low=0.0, high=1.0)
    with pytest.raises(ConfigError, match="must be a number, got null"):
        checks.number(None, "f")
