"""Checks a YAML document against the scenario dataclasses before
``yaml_load_typed`` reads it, so that an unknown key or a value of the wrong type is
reported with its full field path (``controllers.afsnc.num_centers``) instead of the
loader's bare message.

It knows the field types the schema uses: nested dataclasses, tagged unions
(``!Sinusoidal {...}``), ``Optional``, ``float``, ``int``, ``str``, ``bool``,
``numpy.ndarray`` (a number or a flat list of numbers) and ``list[float]``.
"""

import dataclasses
import numbers
import typing

import numpy as np

from .errors import ConfigError


def _join(path, key):
    return f"{path}.{key}" if path else str(key)


def _is_number(x):
    """A YAML number. Untyped YAML 1.1 reads ``1e-3`` and ``1.0e4`` (no dot or no sign in
    the exponent) as strings, while ``yaml_load_typed`` reads them as floats: accept them."""
    if isinstance(x, str):
        try:
            float(x)
        except ValueError:
            return False
        return True
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _describe(value):
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_number_list(value, path, allow_scalar):
    if _is_number(value) and allow_scalar:
        return
    what = "a number or a list of numbers" if allow_scalar else "a list of numbers"
    if not isinstance(value, list) or not all(_is_number(v) for v in value):
        raise ConfigError(path, f"must be {what}, got {_describe(value)}")


def check_document(data, schema, path=""):
    """Checks untyped YAML ``data`` (from ``pydrake.common.yaml.yaml_load``) against
    ``schema``.

    Args:
        data: the parsed value (dicts, lists, scalars; tagged mappings carry ``_tag``).
        schema: a dataclass type or one of the field types listed in the module docstring.
        path: the dotted field path of ``data`` ("" for the document root).

    Raises:
        ConfigError: naming the first unknown key or mistyped value and what is accepted.
    """
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin is typing.Union:
        options = [a for a in args if a is not type(None)]
        if data is None and len(options) < len(args):
            return
        if options == [np.ndarray]:
            # yaml_load_typed reads Optional[ndarray] only from a list, not a scalar.
            return _check_number_list(data, path, allow_scalar=False)
        if len(options) == 1:
            return check_document(data, options[0], path)
        return _check_tagged(data, options, path)
    if dataclasses.is_dataclass(schema):
        return _check_dataclass(data, schema, path)
    if schema is float:
        if not _is_number(data):
            raise ConfigError(path or "scenario", f"must be a number, got {_describe(data)}")
    elif schema is int:
        if not isinstance(data, int) or isinstance(data, bool):
            raise ConfigError(path, f"must be an integer, got {_describe(data)}")
    elif schema is str:
        if not isinstance(data, str):
            raise ConfigError(path, f"must be a string, got {_describe(data)}")
    elif schema is bool:
        if not isinstance(data, bool):
            raise ConfigError(path, f"must be true or false, got {_describe(data)}")
    elif schema is np.ndarray:
        _check_number_list(data, path, allow_scalar=True)
    elif origin in (list, typing.List):
        _check_number_list(data, path, allow_scalar=False)


def _check_dataclass(data, schema, path):
    if data is None:
        return
    if not isinstance(data, dict):
        raise ConfigError(
            path or "scenario",
            f"must be a mapping of {schema.__name__} fields, got {_describe(data)}",
        )
    hints = typing.get_type_hints(schema)
    names = [f.name for f in dataclasses.fields(schema)]
    for key, value in data.items():
        if key == "_tag":
            continue
        if key not in names:
            raise ConfigError(_join(path, key), f"unknown key; accepted here: {', '.join(names)}")
        check_document(value, hints[key], _join(path, key))


def _check_tagged(data, options, path):
    by_tag = {f"!{o.__name__}": o for o in options}
    tag = data.get("_tag") if isinstance(data, dict) else None
    if tag is None:
        # Untagged: the loader takes the first option.
        return check_document(data, options[0], path)
    if tag not in by_tag:
        raise ConfigError(path, f"unknown kind {tag}; accepted: {', '.join(by_tag)}")
    return check_document(data, by_tag[tag], path)
