"""The one reader of every YAML file the package takes: scenarios, sweep, tune and suite
files and a tune's ``best.yaml`` (:func:`load_yaml_file`).

It refuses, each as one :class:`~afsnc_drake.errors.ConfigError` naming the field path,
what PyYAML and ``pydrake.common.yaml.yaml_load_typed`` would accept silently or report
without a path: a file too large, not UTF-8 or holding NUL or other control bytes; more
than one document; a duplicate key at any depth (PyYAML keeps the last); nesting deeper
than any file kind needs; an empty document, or one without the keys its kind needs
(:class:`FileKind`); unknown keys and values of the wrong type
(:func:`~afsnc_drake.config.schema_check.check_document`). Only then does
``yaml_load_typed`` read the text, and any error it still raises is wrapped into a
ConfigError naming the file.
"""

import dataclasses
import re
import typing
from pathlib import Path

import yaml

from afsnc_drake.config.checks import describe, join_key
from afsnc_drake.config.schema_check import check_document
from afsnc_drake.errors import ConfigError

#: Largest file read (bytes): a scenario is a few hundred bytes, a sweep with a long grid
#: a few kilobytes.
MAX_DOCUMENT_BYTES = 1 << 20
#: Deepest nesting of mappings and lists accepted in a document (a scenario nests 3 deep).
MAX_DOCUMENT_DEPTH = 20


@dataclasses.dataclass(frozen=True)
class FileKind:
    """What one kind of file must hold beyond its schema.

    Attributes:
        what: the kind's name (``scenario``, ``sweep``, ``tune``, ``suite``, ``gains``):
            the field named by errors about the whole file.
        required: top-level keys the file must give (with why, for the message); a file
            without them would run only defaults, which is never what such a file means.
    """

    what: str
    required: typing.Tuple[typing.Tuple[str, str], ...] = ()


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with the tagged mappings of ``pydrake.common.yaml``
    (``!Uniform {...}`` -> a dict with ``_tag``)."""


def _tagged(
    loader: yaml.SafeLoader, tag: str, node: yaml.MappingNode
) -> typing.Dict[typing.Any, typing.Any]:
    result = loader.construct_mapping(node)
    result["_tag"] = tag
    return result


_Loader.add_multi_constructor("", _tagged)
_MERGE = "tag:yaml.org,2002:merge"


def _check_nodes(node: yaml.Node, what: str) -> None:
    """Refuses duplicate keys (PyYAML keeps the last silently) and nesting deeper than
    :data:`MAX_DOCUMENT_DEPTH`, naming the key's field path. Each node is visited once,
    so aliases that share nodes cost nothing extra."""
    seen = set()
    stack = [(node, "", 0)]
    while stack:
        node, path, depth = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if depth > MAX_DOCUMENT_DEPTH:
            raise ConfigError(
                path or what,
                f"nested more than {MAX_DOCUMENT_DEPTH} levels deep (line "
                f"{node.start_mark.line + 1}); a {what} file nests a few levels",
            )
        if isinstance(node, yaml.MappingNode):
            keys: typing.Dict[str, int] = {}
            for key_node, value_node in node.value:
                if key_node.tag == _MERGE:
                    stack.append((value_node, path, depth + 1))
                    continue
                key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
                child = join_key(path, key) if key is not None else None
                if key is not None and key in keys:
                    line = key_node.start_mark.line + 1
                    if child is None:  # not a plain name: said in the message
                        raise ConfigError(
                            path or what,
                            f"the key {describe(key, 40)} appears twice in the same mapping "
                            f"(lines {keys[key]} and {line}); give each key once",
                        )
                    raise ConfigError(
                        child,
                        f"appears twice in the same mapping (lines {keys[key]} and "
                        f"{line}); give each key once",
                    )
                child = child or path
                if key is not None:
                    keys[key] = key_node.start_mark.line + 1
                stack.append((value_node, child, depth + 1))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                stack.append((item, f"{path}[{i}]", depth + 1))


def _empty_message(path: Path, kind: FileKind) -> str:
    if kind.required:
        needs = ", ".join(key for key, _ in kind.required)
        return f"{path} is empty (only comments or blank lines); a {kind.what} file needs {needs}"
    return (
        f"{path} is empty (only comments or blank lines); write the fields to change, or {{}} "
        f"for all the defaults"
    )


#: What PyYAML's reader refuses (its NON_PRINTABLE): NUL and the other control characters
#: but tab, LF, CR and NEL, surrogates, U+FFFE and U+FFFF.
_NON_PRINTABLE = re.compile(
    "[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]"
)


def _control_character(text: str) -> typing.Optional[typing.Tuple[int, int]]:
    """The first character PyYAML refuses, as (line, code point), or None."""
    match = _NON_PRINTABLE.search(text)
    if match is None:
        return None
    return text.count("\n", 0, match.start()) + 1, ord(match.group())


def read_document(
    path: typing.Union[str, Path], what: str = "scenario", kind: typing.Optional[FileKind] = None
) -> typing.Tuple[str, typing.Any]:
    """Reads a YAML file untyped, refusing what PyYAML would accept silently (or raise
    without a field): duplicate keys, a file that holds nothing (empty or only comments),
    more than one document, nesting deeper than :data:`MAX_DOCUMENT_DEPTH`, files larger
    than :data:`MAX_DOCUMENT_BYTES`, text that is not UTF-8 or holds control bytes such as
    NUL. Private root keys (``_name``, for anchors) are dropped, as
    ``pydrake.common.yaml.yaml_load`` does.

    Args:
        path: the file.
        what: the kind of file (``scenario``, ``sweep``, ...): the field named in errors
            about the whole file.
        kind: its :class:`FileKind` (for the message about an empty file); None: ``what``
            with no required keys.

    Returns:
        (text, data): the file's text and the parsed value (dicts, lists, scalars; a tagged
        mapping carries ``_tag``).

    Raises:
        ConfigError: any of the above, or a file that cannot be read or is not YAML.
    """
    path = Path(path)
    kind = kind or FileKind(what)
    try:
        size = path.stat().st_size
        if size > MAX_DOCUMENT_BYTES:
            raise ConfigError(
                what,
                f"{path} holds {size} bytes; a {what} file is at most {MAX_DOCUMENT_BYTES} bytes",
            )
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(what, f"{path} is not UTF-8 text") from None
    except OSError as exc:
        raise ConfigError(what, f"cannot read {path}: {exc.strerror or exc}") from None
    bad = _control_character(text)
    if bad is not None:
        raise ConfigError(
            what,
            f"{path} holds the character U+{bad[1]:04X} (line {bad[0]}), which YAML text "
            f"cannot hold (NUL or another control character)",
        )
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise ConfigError(what, _empty_message(path, kind))
        _check_nodes(node, what)
        data = loader.construct_document(node)
    except ConfigError:
        raise
    except RecursionError:
        raise ConfigError(what, f"{path} is nested too deeply to parse") from None
    except yaml.YAMLError as exc:
        raise ConfigError(what, f"{path} is not valid YAML: {yaml_syntax_message(exc)}") from None
    finally:
        loader.dispose()
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if not (isinstance(k, str) and k.startswith("_"))}
    return text, data


T = typing.TypeVar("T")


def load_yaml_file(
    path: typing.Union[str, Path], schema: typing.Type[T], *, kind: FileKind, defaults: T
) -> T:
    """Reads one YAML file of any kind into its dataclass ``schema``: the text checks of
    :func:`read_document`, the keys ``kind`` requires, the structure against the schema
    with field paths (:func:`~afsnc_drake.config.schema_check.check_document`), then
    ``pydrake.common.yaml.yaml_load_typed`` onto ``defaults``. Values are not checked
    here: that is each kind's check (the constraints beside the fields,
    :mod:`afsnc_drake.config.constraints`, and the cross-field checks).

    Args:
        path: the file (it must exist: the caller says what a missing one means).
        schema: the dataclass type of the file.
        kind: the :class:`FileKind` (its name and required keys).
        defaults: the values of the fields the file leaves out (a ``schema`` instance).

    Returns:
        The ``schema`` instance.

    Raises:
        ConfigError: naming the field path (or ``kind.what`` for the whole file).
    """
    from pydrake.common.yaml import yaml_load_typed

    path = Path(path)
    text, raw = read_document(path, kind.what, kind)
    check_document(raw, schema, root=kind.what)
    for key, why in kind.required:
        if key not in raw:  # raw is a mapping: check_document said so
            raise ConfigError(key, f"is required in a {kind.what} file ({why})")
    try:
        return yaml_load_typed(schema=schema, data=text, defaults=defaults)
    except ConfigError:
        raise
    except Exception as exc:  # what the structure check does not know about
        raise ConfigError(kind.what, f"{path}: {yaml_message(exc)}") from None


def yaml_message(exc: BaseException) -> str:
    """The text of a loader's exception on one bounded line."""
    text = str(exc).strip()[:2000].splitlines()
    return " ".join(line.strip() for line in text)[:300] or type(exc).__name__


def yaml_syntax_message(exc: BaseException) -> str:
    """``line L, column C: problem (context)`` from a PyYAML error, else its text."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None)
    if mark is None or problem is None:
        return yaml_message(exc)
    context = getattr(exc, "context", None)
    return f"line {mark.line + 1}, column {mark.column + 1}: {problem}" + (
        f" ({context})" if context else ""
    )
