"""Checks a YAML document against the dataclasses of its file kind (scenario, sweep,
tune, suite) before ``yaml_load_typed`` reads it, so that an unknown key, a value of the
wrong type or a section given as ``null`` is reported with its full field path
(``controllers.afsnc.num_centers``, ``grid.controller.k1``, ``training.duration``)
instead of the loader's bare message.

It knows the field types the schemas use: nested dataclasses, tagged unions
(``!Sinusoidal {...}``), ``Optional``, ``float``, ``int``, ``str``, ``bool``,
``numpy.ndarray`` (a number or a flat list of numbers), ``list[float]``, ``list[int]``,
``list[str]`` and ``dict[str, T]``. Values are only looked at as far as their type
needs (a nested list is refused at its first level), and described with
:func:`~afsnc_drake.config.checks.describe`, so an alias bomb costs nothing.
"""

import dataclasses
import typing

import numpy as np

from afsnc_drake.config.checks import describe, is_number, join_key
from afsnc_drake.errors import ConfigError


def _join(path: str, key: typing.Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _is_number(x: typing.Any) -> bool:
    """A YAML number. Untyped YAML 1.1 reads ``1e-3`` and ``1.0e4`` (no dot or no sign in
    the exponent) as strings, while ``yaml_load_typed`` reads them as floats: accept them."""
    if isinstance(x, str):
        if len(x) > 40:
            return False
        try:
            float(x)
        except ValueError:
            return False
        return True
    return is_number(x)


def _check_list(
    value: typing.Any,
    path: str,
    item: typing.Callable[[typing.Any], bool],
    what: typing.Tuple[str, str],
    allow_scalar: bool = False,
) -> None:
    """A list whose items pass ``item`` (a predicate); a scalar too with ``allow_scalar``."""
    if allow_scalar and item(value):
        return
    accepted = f"{what[0]} or a list of {what[1]}" if allow_scalar else f"a list of {what[1]}"
    if not isinstance(value, list) or not all(item(v) for v in value):
        raise ConfigError(path, f"must be {accepted}, got {describe(value)}")


def _is_int(x: typing.Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def check_document(
    data: typing.Any, schema: typing.Any, path: str = "", root: str = "scenario"
) -> None:
    """Checks untyped YAML ``data`` (from :func:`~afsnc_drake.config.loader.read_document`)
    against ``schema``.

    Args:
        data: the parsed value (dicts, lists, scalars; tagged mappings carry ``_tag``).
        schema: a dataclass type or one of the field types listed in the module docstring.
        path: the dotted field path of ``data`` ("" for the document root).
        root: the field named for the document root itself (the file's kind).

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
            return _check_list(data, path, _is_number, ("", "numbers"))
        if len(options) == 1:
            return check_document(data, options[0], path)
        return _check_tagged(data, options, path)
    if dataclasses.is_dataclass(schema):
        return _check_dataclass(data, schema, path, root)
    where = path or root
    if schema is float:
        if not _is_number(data):
            raise ConfigError(where, f"must be a number, got {describe(data)}")
    elif schema is int:
        if not _is_int(data):
            raise ConfigError(where, f"must be an integer, got {describe(data)}")
    elif schema is str:
        if not isinstance(data, str):
            raise ConfigError(where, f"must be a string, got {describe(data)}")
    elif schema is bool:
        if not isinstance(data, bool):
            raise ConfigError(where, f"must be true or false, got {describe(data)}")
    elif schema is np.ndarray:
        _check_list(data, where, _is_number, ("a number", "numbers"), allow_scalar=True)
    elif origin in (list, typing.List):
        (item,) = args or (float,)
        if typing.get_origin(item) in (dict, typing.Dict):  # a list of mappings
            if not isinstance(data, list):
                raise ConfigError(where, f"must be a list of mappings, got {describe(data)}")
            for i, entry in enumerate(data):
                check_document(entry, item, f"{where}[{i}]")
        elif item is str:
            _check_list(data, where, lambda v: isinstance(v, str), ("", "strings"))
        elif item is int:
            _check_list(data, where, _is_int, ("", "integers"))
        else:
            _check_list(data, where, _is_number, ("", "numbers"))
    elif origin in (dict, typing.Dict):
        _, value_type = args
        if not isinstance(data, dict):
            raise ConfigError(where, f"must be a mapping, got {describe(data)}")
        for key, value in data.items():
            if not isinstance(key, str):
                raise ConfigError(where, f"keys must be strings, got {describe(key)}")
            field = join_key(path, key)
            if field is None:
                raise ConfigError(where, f"has a key that is not a plain name: {describe(key, 40)}")
            check_document(value, value_type, field)


def _check_dataclass(
    data: typing.Any,
    schema: typing.Any,
    path: str,
    root: str = "scenario",
    tag_allowed: bool = False,
) -> None:
    if data is None:
        raise ConfigError(
            path or root,
            f"is null: give its fields (a mapping of {schema.__name__} fields) or leave "
            f"it out for the defaults",
        )
    if not isinstance(data, dict):
        raise ConfigError(
            path or root,
            f"must be a mapping of {schema.__name__} fields, got {describe(data)}",
        )
    hints = typing.get_type_hints(schema)
    names = [f.name for f in dataclasses.fields(schema)]
    for key, value in data.items():
        if key == "_tag":
            if tag_allowed:
                continue
            shown = value if isinstance(value, str) and len(value) <= 40 else describe(value, 40)
            raise ConfigError(
                path or root,
                f"takes no tag, got {shown}: write it as a plain mapping of "
                f"{schema.__name__} fields",
            )
        if key not in names:
            field = join_key(path, key)
            if field is None:  # not a plain name: said in the message, the section named
                raise ConfigError(
                    path or root,
                    f"unknown key {describe(key, 40)}; accepted here: {', '.join(names)}",
                )
            raise ConfigError(field, f"unknown key; accepted here: {', '.join(names)}")
        check_document(value, hints[key], _join(path, key))


def _check_tagged(data: typing.Any, options: typing.Sequence[typing.Any], path: str) -> None:
    by_tag = {f"!{o.__name__}": o for o in options}
    tag = data.get("_tag") if isinstance(data, dict) else None
    if tag is None:
        # Untagged: the loader takes the first option.
        return check_document(data, options[0], path)
    if tag not in by_tag:
        shown = tag if isinstance(tag, str) and len(tag) <= 40 else describe(tag, 40)
        raise ConfigError(path, f"unknown kind {shown}; accepted: {', '.join(by_tag)}")
    if dataclasses.is_dataclass(by_tag[tag]):
        return _check_dataclass(data, by_tag[tag], path, tag_allowed=True)
    return check_document(data, by_tag[tag], path)
