"""Each field's constraint declared once, beside the field, as dataclass field metadata
(:func:`spec`), and the one walker that checks a dataclass tree against it
(:func:`check_fields`).

Metadata is used, not ``typing.Annotated``: ``pydrake.common.yaml.yaml_load_typed`` and
``yaml_dump_typed`` read a field's type, which an ``Annotated`` wrapper hides from them,
and leave its metadata alone. A field declared with :func:`spec` keeps its plain type::

    k1: np.ndarray = spec(np.array(15.0), low=0.0, low_open=True, per_joint=True, vector=True)

The checks themselves are :mod:`afsnc_drake.config.checks`'s, so the messages are theirs.
Cross-field checks (``xi_max >= xi0``) and the model's stay hand-written.
"""

import dataclasses
import typing

from afsnc_drake.config import checks
from afsnc_drake.errors import ConfigError

#: The value kinds a constraint checks (each one function of :mod:`~.checks`).
KINDS = ("number", "integer", "period", "boolean", "choice", "text", "seed", "path", "lcm_url")

#: What a per-joint field holds one value of: a joint, or a coordinate of the state [q, v].
SIZES = ("joints", "state")


@dataclasses.dataclass(frozen=True)
class Constraint:
    """What one field accepts (see :func:`spec`)."""

    kind: str = "number"
    low: typing.Optional[float] = None
    high: typing.Optional[float] = None
    low_open: bool = False
    high_open: bool = False
    per_joint: bool = False
    optional: bool = False
    options: typing.Tuple[str, ...] = ()
    what: str = "a string"
    allow_empty: bool = True
    hint: str = ""
    vector: bool = False
    size: str = "joints"
    scalar: bool = True

    def check(self, value: typing.Any, path: str, n: typing.Optional[int] = None) -> typing.Any:
        """The checked value (a float, an int, a read-only per-joint array, ...).

        Args:
            value: the field's value.
            path: its field path, named in the error.
            n: the number of joints (for a per-joint field).

        Raises:
            ConfigError: naming ``path`` and what is accepted (with the hint, if any).
        """
        if value is None and self.optional:
            return None
        try:
            return self._check(value, path, n)
        except ConfigError as exc:
            if not self.hint:
                raise
            raise ConfigError(exc.field, f"{exc.message} ({self.hint})") from None

    def _check(self, value: typing.Any, path: str, n: typing.Optional[int]) -> typing.Any:
        bounds: typing.Dict[str, typing.Any] = dict(
            low=self.low, high=self.high, low_open=self.low_open
        )
        if self.per_joint:
            if n is None:
                raise ValueError(f"{path}: a per-joint field needs the number of joints")
            if self.size == "state":
                size, what = 2 * n, f"one per coordinate of [q, v] for {n} joints"
            else:
                size, what = n, "one per joint"
            return checks.vector(
                value, size, path, what, high_open=self.high_open, scalar=self.scalar, **bounds
            )
        if self.kind == "number":
            return checks.number(value, path, high_open=self.high_open, **bounds)
        if self.kind == "period":
            return checks.period(value, path)
        if self.kind == "integer":
            return checks.integer(value, path, low=self.low, high=self.high)
        if self.kind == "boolean":
            return checks.boolean(value, path)
        if self.kind == "choice":
            return checks.choice(value, path, self.options)
        if self.kind == "seed":
            return checks.seed(value, path)
        if self.kind == "path":
            return checks.file_path(value, path, self.what)
        if self.kind == "lcm_url":
            return checks.lcm_url(value, path)
        return checks.text(value, path, self.what, allow_empty=self.allow_empty)


def constraint(kind: str = "number", **options: typing.Any) -> typing.Dict[str, Constraint]:
    """The metadata of a field with a :class:`Constraint` (for ``dataclasses.field``).

    Args:
        kind: one of :data:`KINDS`.
        **options: the :class:`Constraint`'s other attributes: ``low``, ``high``,
            ``low_open``, ``high_open`` (bounds), ``per_joint`` (a number or one per
            joint), ``optional`` (None accepted), ``options`` (of a choice), ``what`` and
            ``allow_empty`` (of a text or a path), ``hint`` (added to the message),
            ``vector`` (the field is in the compiled step's parameter vector), ``size``
            (of a per-joint field: one of :data:`SIZES`) and ``scalar`` (whether one
            number for all is accepted there).
    """
    if kind not in KINDS:
        raise ValueError(f"unknown constraint kind {kind!r}")
    if options.get("size", "joints") not in SIZES:
        raise ValueError(f"unknown per-joint size {options['size']!r}")
    return {"constraint": Constraint(kind, **options)}


def spec(
    default: typing.Any = dataclasses.MISSING,
    *,
    factory: typing.Optional[typing.Callable[[], typing.Any]] = None,
    kind: str = "number",
    **options: typing.Any,
) -> typing.Any:
    """A dataclass field with its constraint: ``dataclasses.field`` with ``default`` (or
    ``factory``, for a mutable default) and :func:`constraint` metadata.

    Args:
        default: the default value.
        factory: a function making the default (instead of ``default``).
        kind: the :class:`Constraint`'s kind.
        **options: the constraint's options (see :func:`constraint`).
    """
    metadata = constraint(kind, **options)
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def constraint_of(field: dataclasses.Field) -> typing.Optional[Constraint]:
    """The :class:`Constraint` of a dataclass field, or None."""
    return field.metadata.get("constraint")


def constrained_fields(cls: typing.Any) -> typing.List[typing.Tuple[str, Constraint]]:
    """(name, constraint) of the fields of ``cls`` that declare one, in field order."""
    out: typing.List[typing.Tuple[str, Constraint]] = []
    for f in dataclasses.fields(cls):
        c = constraint_of(f)
        if c is not None:
            out.append((f.name, c))
    return out


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def check_fields(
    obj: typing.Any,
    path: str = "",
    n: typing.Optional[int] = None,
    names: typing.Optional[typing.Collection[str]] = None,
) -> typing.Dict[str, typing.Any]:
    """Checks every field of the dataclass ``obj`` that declares a constraint, in field
    order, and walks into the fields that are dataclasses themselves (checking theirs
    under their path).

    Args:
        obj: a dataclass instance.
        path: the field path of ``obj`` ("" at a file's root).
        n: the number of joints, for per-joint fields.
        names: only the fields of these names (None: all); for the sections checked in
            two stages, before and after the model gives n.

    Returns:
        name -> the checked value of each constrained field of ``obj`` (its nested
        dataclasses are checked, not returned).

    Raises:
        ConfigError: naming the first bad field's full path.
    """
    out: typing.Dict[str, typing.Any] = {}
    for f in dataclasses.fields(obj):
        if names is not None and f.name not in names:
            continue
        value = getattr(obj, f.name)
        c = constraint_of(f)
        if c is not None:
            out[f.name] = c.check(value, _join(path, f.name), n)
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            check_fields(value, _join(path, f.name), n)
    return out
