"""Controller parameters (THEORY.md section 4): one dataclass for the four kinds, with each
kind's defaults, and validation that names the bad field."""

import dataclasses
import math
import typing

import numpy as np
import numpy.typing as npt

from afsnc_drake.config import checks
from afsnc_drake.config.constraints import check_fields, constrained_fields, spec
from afsnc_drake.core.kinds import get_kind, kind_names
from afsnc_drake.core.laws import LEAKAGE_MODES, SWITCHING_MODES
from afsnc_drake.errors import ConfigError

#: The controller kinds, in ladder order (the registry's, :mod:`afsnc_drake.core.kinds`).
CONTROLLER_KINDS = kind_names()

if typing.TYPE_CHECKING:
    from _typeshed import DataclassInstance

_P = typing.TypeVar("_P", bound="DataclassInstance")

#: Upper bound on ``delay_compensation`` (samples).
MAX_DELAY_SAMPLES = 1000
#: Upper bound on the number of RBF nodes b (the features are b x 5n per sample).
MAX_CENTERS = 10_000


def _gain(value: float, **options: typing.Any) -> typing.Any:
    """A per-joint gain > 0 in the parameter vector (a scalar default: any n joints)."""
    options = {"low": 0.0, "low_open": True, **options}
    return spec(factory=lambda: np.array(float(value)), per_joint=True, vector=True, **options)


def _optional_gain() -> typing.Any:
    """An optional per-joint bound > 0 in the parameter vector (None: inf there)."""
    return spec(None, per_joint=True, optional=True, low=0.0, low_open=True, vector=True)


def _scalar(value: float, **options: typing.Any) -> typing.Any:
    """A scalar real in the parameter vector (>= 0 unless the options say otherwise)."""
    return spec(value, **{"low": 0.0, "vector": True, **options})


@dataclasses.dataclass
class ControllerParams:
    """Parameters of one controller (the "paper" preset by default).

    Each field's constraint is declared beside it (:func:`~afsnc_drake.config.constraints.spec`;
    :func:`resolve_params` checks them and the cross-field rules), and so is whether it is
    in the parameter vector of the compiled step (``vector``; :data:`PARAM_VECTOR_FIELDS`:
    the per-joint fields, then the scalars, each group in this order).

    Fields a kind does not use (for example ``phi2`` for SMC) are ignored by it.
    ``k1`` ... ``q_gain`` accept a scalar or a list of n values (one per joint).

    Attributes:
        k1: proportional gain K1 on s (> 0). The paper's "C = diag{15, 15}".
        k2: switching gain K2 (> 0); 35 for SMC, 1 for the others.
        lam: slope Lambda of the linear surface (> 0).
        phi1: linear gain of the fast surface (> 0).
        phi2: power-term gain of the fast surface (> 0).
        r: exponent of the fast surface (> 0); 3/5 gives the finite-time surface.
        q_gain: learning rate Q of the weights (> 0).
        num_centers: number of RBF nodes b (>= 1).
        width: Gaussian width sigma (> 0).
        c_span: the centres are spread over [-c_span, c_span] (>= 0).
        xi0: initial (and rest) value of the adaptive gain (>= 0).
        gamma_xi: adaptation rate of xi (>= 0); 0 holds xi constant.
        sigma_xi: leakage of xi towards xi0 (>= 0).
        xi_max: upper bound of xi (>= xi0).
        switching: ``sign``, ``saturation`` or ``implicit`` (the backward-Euler
            switching term, THEORY.md section 14).
        boundary: boundary-layer width Phi (> 0), used with ``saturation``.
        dead_zone: per-joint width (>= 0): no adaptation of joint i while |s_i| <= it.
        torque_limit: optional per-joint limit on |tau| (N m, > 0) that the controller
            itself respects: it clips its output (THEORY.md section 10). None: no limit
            of its own (the closed-loop builder then gives it ``faults.torque_limit``).
        anti_windup: freeze the adaptation of a joint (and of xi) while its torque is
            saturated in the direction of s (needs a torque limit).
        leakage: ``none``, ``sigma`` (sigma-modification) or ``e`` (e-modification) of
            the weight update.
        sigma_w: leakage coefficient (>= 0; > 0 with ``sigma`` or ``e``).
        w_max: optional per-joint bound (> 0) on the norm of each weight column: the
            update projects the column back onto that ball.
        kp: position gain Kp of the model-based kinds (> 0): N m/rad for ``pd``
            (tau = Kp e + Kd e_dot + g_hat), 1/s^2 for ``ctc`` (the reference acceleration
            qd_ddot + Kd e_dot + Kp e); THEORY.md section 15.
        kd: velocity gain Kd of the model-based kinds (> 0): N m s/rad for ``pd``, 1/s for
            ``ctc``.
        inertia: the nominal inertia m_i of each joint (kg m^2, > 0) with which the
            ``implicit`` switching predicts the sliding variable (THEORY.md section 14).
        nominal_model: the model-based kinds' nominal model (a URDF), or None for the
            scenario's ``plant.model`` as written (before ``plant.masses``, payloads,
            friction and faults).
        nominal_mass_scale: the factor (> 0) on every moving body's mass of the nominal
            model (1: the masses of the file).
        delay_compensation: samples of actuation delay the controller compensates
            (integer >= 0; THEORY.md section 11); 0 keeps the laws of sections 4 and 10.
            None (the default): the delay the loop's interface is known to have
            (:data:`~afsnc_drake.config.scenario.INTERFACE_DELAY`: 1 through LCM, 0 in the
            direct loop, whose ``faults.actuation_delay`` is a fault the controller is not
            told of), given by the loop that builds the controller
            (:func:`with_known_delay`).
        initial_weights: optional path of a ``weights.npz`` written by ``run`` to start
            the RBF weights from (a warm start); None starts from zero weights.
    """

    k1: np.ndarray = _gain(15.0)
    k2: np.ndarray = _gain(1.0)
    lam: np.ndarray = _gain(20.0)
    phi1: np.ndarray = _gain(20.0)
    phi2: np.ndarray = _gain(3.0)
    r: np.ndarray = _gain(0.6)
    q_gain: np.ndarray = _gain(20.0)
    num_centers: int = spec(12, kind="integer", low=1, high=MAX_CENTERS)
    width: float = _scalar(math.sqrt(2.0), low_open=True)
    c_span: float = _scalar(1.5)
    xi0: float = _scalar(10.0)
    gamma_xi: float = _scalar(0.0)
    sigma_xi: float = _scalar(0.0)
    xi_max: float = _scalar(100.0)
    switching: str = spec("sign", kind="choice", options=SWITCHING_MODES, vector=True)
    boundary: float = _scalar(0.05, low_open=True)
    dead_zone: np.ndarray = _gain(0.0, low_open=False)
    torque_limit: typing.Optional[np.ndarray] = _optional_gain()
    anti_windup: bool = spec(False, kind="boolean", vector=True)
    leakage: str = spec("none", kind="choice", options=LEAKAGE_MODES, vector=True)
    sigma_w: float = _scalar(0.0)
    w_max: typing.Optional[np.ndarray] = _optional_gain()
    kp: np.ndarray = _gain(300.0)
    kd: np.ndarray = _gain(15.0)
    inertia: np.ndarray = _gain(1.0)
    nominal_model: typing.Optional[str] = spec(
        None, kind="text", optional=True, what="a model file path (a URDF)", allow_empty=False
    )
    nominal_mass_scale: float = spec(1.0, low=0.0, low_open=True)
    delay_compensation: typing.Optional[int] = spec(
        None, kind="integer", optional=True, low=0, high=MAX_DELAY_SAMPLES
    )
    initial_weights: typing.Optional[str] = spec(
        None, kind="text", optional=True, what="a file path (a .npz)", allow_empty=False
    )


#: The fields and constraints of :class:`ControllerParams`, in field order.
PARAM_CONSTRAINTS = dict(constrained_fields(ControllerParams))
#: The per-joint gains (> 0, a number or one per joint): k1 ... q_gain.
PER_JOINT_FIELDS = tuple(
    name for name, c in PARAM_CONSTRAINTS.items() if c.per_joint and not c.optional and c.low_open
)


def default_params(kind: str) -> ControllerParams:
    """The "paper" preset for one controller kind (K2 = 35 for SMC, 1 otherwise): the
    dataclass defaults with the kind's registry ``default_changes``.

    Args:
        kind: one of :data:`CONTROLLER_KINDS`.
    """
    check_kind(kind)
    params = ControllerParams()
    for field, value in get_kind(kind).default_changes.items():
        setattr(params, field, np.array(value))
    return params


def check_kind(kind: typing.Any, field: str = "controller") -> None:
    """Raises ConfigError unless ``kind`` is one of :data:`CONTROLLER_KINDS`."""
    if not isinstance(kind, str) or kind not in CONTROLLER_KINDS:
        raise ConfigError(
            field,
            f"unknown controller kind {checks.describe(kind)}; accepted: "
            f"{', '.join(CONTROLLER_KINDS)}",
        )


def _finite_scalar(
    value: typing.Any, path: str, low: typing.Optional[float], inclusive: bool = False
) -> float:
    """A finite number > ``low`` (>= with ``inclusive``): :func:`~.checks.number`."""
    return checks.number(value, path, low=low, low_open=not inclusive)


def per_joint(
    value: typing.Any,
    n: int,
    path: str,
    low: typing.Optional[float] = 0.0,
    inclusive: bool = False,
) -> np.ndarray:
    """Broadcasts a scalar or n-list to a read-only float array of length n, checking it
    (:func:`afsnc_drake.config.checks.per_joint`, with this module's historical defaults).

    Args:
        value: scalar, list or array.
        n: number of joints.
        path: field path for the error message.
        low: lower bound; values must be > low (>= low with ``inclusive``); -inf for none.
        inclusive: whether ``low`` itself is accepted.

    Raises:
        ConfigError: wrong length, non-finite or out of range.
    """
    bounded = low is not None and np.isfinite(low)
    return checks.per_joint(
        value, n, path, low=low if bounded else None, low_open=bounded and not inclusive
    )


if typing.TYPE_CHECKING:
    # mypy cannot see the fields of a make_dataclass: it reads ResolvedParams as the
    # ControllerParams it is made from (the same fields and types; frozen at run time).
    ResolvedParams = ControllerParams
else:
    ResolvedParams = dataclasses.make_dataclass(
        "ResolvedParams",
        [
            (f.name, f.type, dataclasses.field(metadata=f.metadata))
            for f in dataclasses.fields(ControllerParams)
        ],
        frozen=True,
    )
    ResolvedParams.__module__ = __name__
    ResolvedParams.__doc__ = (
        "ControllerParams checked and broadcast to n joints (arrays of length n):\n"
        "the same fields and constraints (made from :class:`ControllerParams`'s), frozen."
    )


def with_actuator_limit(params: _P, limit: typing.Optional[npt.ArrayLike]) -> _P:
    """``params`` with the actuator's torque limit as its own when it has none (the
    closed loop gives a controller ``faults.torque_limit`` that way, THEORY.md section 10).

    Args:
        params: a :class:`ControllerParams`.
        limit: the actuator's per-joint limit, or None.

    Returns:
        ``params`` itself, or a copy with ``torque_limit = limit``.
    """
    if limit is None or getattr(params, "torque_limit", None) is not None:
        return params
    return dataclasses.replace(params, torque_limit=np.asarray(limit, dtype=float))


def with_known_delay(params: _P, known_delay: int) -> _P:
    """``params`` with ``delay_compensation = known_delay`` when it leaves it to the loop
    (None), else ``params`` itself.

    Args:
        params: a :class:`ControllerParams`.
        known_delay: the samples of delay the loop's interface is known to have.
    """
    if getattr(params, "delay_compensation", 0) is not None:
        return params
    return dataclasses.replace(params, delay_compensation=int(known_delay))


def resolve_params(
    params: typing.Any,
    n: int,
    path: str = "params",
    control_period: typing.Optional[float] = None,
) -> ResolvedParams:
    """Validates ``params`` for an n-joint arm and broadcasts the per-joint gains.

    Accepted (THEORY.md sections 4, 10, 11): ``k1 k2 lam phi1 phi2 r q_gain`` finite
    and > 0, a number or one per joint; ``num_centers`` an integer in [1,
    :data:`MAX_CENTERS`]; ``width``, ``boundary`` > 0; ``c_span``, ``xi0``,
    ``gamma_xi``, ``sigma_xi`` >= 0; ``xi_max`` >= ``xi0``; ``switching`` sign,
    saturation or implicit; ``torque_limit`` null or > 0 per joint; ``anti_windup`` a
    bool that needs a limit; ``leakage`` none, sigma or e with ``sigma_w`` >= 0 (> 0 unless none);
    ``w_max`` null or > 0 per joint; ``dead_zone`` >= 0 per joint;
    ``delay_compensation`` null or an integer in [0, :data:`MAX_DELAY_SAMPLES`];
    ``initial_weights`` null or an existing .npz whose arrays fit (see
    :func:`check_initial_weights`). Given the control period T, also ``T q_gain_i sigma_w
    < 2`` on every joint with ``leakage: sigma`` (the sampled leak multiplies W by
    ``1 - T q sigma_w`` each sample: beyond 2 the weights grow without bound whatever the
    run does; THEORY.md section 10).

    Args:
        params: a :class:`ControllerParams` (or a :class:`ResolvedParams`, which is checked
            again the same way).
        n: number of joints (>= 1).
        path: prefix of field paths in error messages, e.g. ``controllers.afsnc``.
        control_period: T in seconds, for the leak's bound (None: not checked).

    Raises:
        ConfigError: naming the first bad field and what is accepted.
    """
    if not isinstance(params, (ControllerParams, ResolvedParams)):
        raise ConfigError(path, f"must be a ControllerParams, got {checks.describe(params)}")
    out = check_fields(params, path, n)  # each field's own constraint
    if not 2.0 * out["width"] * out["width"] > 0.0:  # the features divide by 2 width^2
        raise ConfigError(
            f"{path}.width",
            f"must be > 1e-154 (the features divide by 2 width^2, which is 0 below that), "
            f"got {checks.describe(out['width'])}",
        )
    if out["xi_max"] < out["xi0"]:
        raise ConfigError(
            f"{path}.xi_max", f"must be >= xi0 = {out['xi0']:g}, got {out['xi_max']:g}"
        )
    if out["anti_windup"] and out["torque_limit"] is None:
        raise ConfigError(
            f"{path}.anti_windup",
            "needs a torque limit: set torque_limit (or faults.torque_limit in a scenario)",
        )
    if out["leakage"] != "none" and out["sigma_w"] == 0.0:
        raise ConfigError(
            f"{path}.sigma_w", f"must be > 0 with leakage: {out['leakage']} (0 leaks nothing)"
        )
    if control_period is not None and out["leakage"] == "sigma":
        _check_sigma_leak(out, control_period, path)
    if out["initial_weights"] is not None:
        from afsnc_drake.core.rbf import rbf_centers

        check_initial_weights(
            out["initial_weights"],
            n,
            out["num_centers"],
            f"{path}.initial_weights",
            centers=rbf_centers(out["num_centers"], out["c_span"], 5 * n),
        )
    return ResolvedParams(**out)


def _check_sigma_leak(
    out: typing.Mapping[str, typing.Any], control_period: float, path: str
) -> None:
    """``T q_i sigma_w < 2`` on every joint: the sampled sigma-leak is stable."""
    rate = control_period * out["q_gain"] * out["sigma_w"]
    if np.any(rate >= 2.0):
        i = int(np.argmax(rate))
        raise ConfigError(
            f"{path}.sigma_w",
            f"with leakage: sigma, control_period * q_gain * sigma_w must be < 2 on every "
            f"joint (each sample multiplies the weights by 1 - T q sigma_w, so beyond 2 they "
            f"grow without bound); joint {i + 1}: {control_period:g} * {out['q_gain'][i]:g} "
            f"* {out['sigma_w']:g} = {rate[i]:g}: take sigma_w < "
            f"{2.0 / (control_period * out['q_gain'][i]):g}",
        )


# --- the parameter vector of a controller's Context (THEORY.md section 12) -------------------
#: The fields of the numeric parameter vector, in order: (name, per_joint), made from the
#: ``vector`` fields of :class:`ControllerParams` (the per-joint ones, then the scalars,
#: each group in field order). Per-joint fields take n entries, the others one. Modes
#: are numbers: ``switching`` 0 sign / 1 saturation, ``leakage`` 0 none / 1 sigma / 2 e,
#: ``anti_windup`` 0 / 1; a missing ``torque_limit`` or ``w_max`` is inf. The compiled
#: step (csrc/step.c) reads the same layout by its ``P_*`` enums:
#: tests/unit/core/test_compiled_step.py reads them from the C source and checks that the two
#: agree (and, with the extension built, its PARAM_FIELDS).
PARAM_VECTOR_FIELDS = tuple(
    (name, c.per_joint)
    for group in (True, False)
    for name, c in PARAM_CONSTRAINTS.items()
    if c.vector and c.per_joint == group
)
#: Fields of :class:`ControllerParams` that shape a controller's state (or its file
#: input) and so are fixed when it is built: they are not in the parameter vector.
STRUCTURE_FIELDS = tuple(name for name, c in PARAM_CONSTRAINTS.items() if not c.vector)
#: Fields of the parameter vector stored as numbers of their own kind (modes and flags).
MODE_FIELDS = tuple(
    name for name, c in PARAM_CONSTRAINTS.items() if c.vector and c.kind in ("choice", "boolean")
)
#: The scalar real-valued fields of the parameter vector (one value for all joints).
SCALAR_PARAM_FIELDS = tuple(
    name for name, per_joint in PARAM_VECTOR_FIELDS if not per_joint and name not in MODE_FIELDS
)


def param_slices(n: int) -> typing.Tuple[typing.Dict[str, typing.Union[slice, int]], int]:
    """Where each field of :data:`PARAM_VECTOR_FIELDS` sits in the vector for n joints.

    Args:
        n: number of joints.

    Returns:
        A dict name -> slice (per-joint fields) or int index (the others), and the size.
    """
    out: typing.Dict[str, typing.Union[slice, int]] = {}
    i = 0
    for name, per_joint_field in PARAM_VECTOR_FIELDS:
        if per_joint_field:
            out[name] = slice(i, i + n)
            i += n
        else:
            out[name] = i
            i += 1
    return out, i


def pack_params(resolved: typing.Any, n: int) -> np.ndarray:
    """The parameter vector of :class:`ResolvedParams` (see :data:`PARAM_VECTOR_FIELDS`).

    Args:
        resolved: ResolvedParams for n joints.
        n: number of joints.

    Returns:
        A float array.
    """
    slices, size = param_slices(n)
    vec = np.empty(size)
    for name, where in slices.items():
        value = getattr(resolved, name)
        if name == "switching":
            value = float(SWITCHING_MODES.index(value))
        elif name == "leakage":
            value = float(LEAKAGE_MODES.index(value))
        elif name in ("torque_limit", "w_max") and value is None:
            value = np.inf
        vec[where] = value
    return vec


if typing.TYPE_CHECKING:

    class GainView:
        """The make_dataclass below as mypy sees it: one field per entry of
        PARAM_VECTOR_FIELDS, of any type."""

        def __init__(self, **fields: typing.Any) -> None: ...
        def __getattr__(self, name: str) -> typing.Any: ...

else:
    GainView = dataclasses.make_dataclass(
        "GainView", [(name, object) for name, _ in PARAM_VECTOR_FIELDS], frozen=True
    )
    GainView.__module__ = __name__
    GainView.__doc__ = """The parameter vector read back by name (float or AutoDiffXd entries): the
per-joint fields as length-n arrays, the others as scalars; ``switching`` and
``leakage`` as their names, ``anti_windup`` as a bool, a ``torque_limit`` or
``w_max`` of all inf as None. See :func:`unpack_params`.
"""


def _value(x: typing.Any) -> float:
    """The float value of a float or an AutoDiffXd."""
    return float(x.value()) if hasattr(x, "value") else float(x)


def unpack_params(vec: npt.ArrayLike, n: int) -> GainView:
    """Reads a parameter vector (floats or AutoDiffXd) by field.

    Args:
        vec: the vector (numpy array, float or object dtype).
        n: number of joints.

    Returns:
        A :class:`GainView`.
    """
    slices, size = param_slices(n)
    vec = np.asarray(vec)
    if vec.shape != (size,):
        raise ConfigError("parameters", f"must hold {size} values for {n} joints, got {vec.size}")
    out: typing.Dict[str, typing.Any] = {name: vec[where] for name, where in slices.items()}
    out["switching"] = SWITCHING_MODES[int(round(_value(out["switching"])))]
    out["leakage"] = LEAKAGE_MODES[int(round(_value(out["leakage"])))]
    out["anti_windup"] = _value(out["anti_windup"]) != 0.0
    for name in ("torque_limit", "w_max"):
        if all(np.isinf(_value(v)) for v in out[name]):
            out[name] = None
    return GainView(**out)


def _warn_other_kind(data: typing.Any, field: str, name: str) -> None:
    """Warns when a weights.npz was written by a run of another kind than the controller
    of ``field`` (``controllers.<kind>.initial_weights``): the network's structure fits
    (the shapes are checked), so it runs, but it may not be what the file meant."""
    parts = field.split(".")
    if "kind" not in data.files or len(parts) != 3 or parts[0] != "controllers":
        return
    written = data["kind"]
    if written.shape != () or written.dtype.kind != "U" or str(written) == parts[1]:
        return
    import warnings

    from afsnc_drake.config.checks import InputWarning

    warnings.warn(
        InputWarning(
            field, f"{name} holds the weights of a {str(written)[:20]} run; used for {parts[1]}"
        ),
        stacklevel=4,
    )


def check_initial_weights(
    path_text: str, n: int, b: int, field: str, centers: npt.ArrayLike | None = None
) -> None:
    """Checks a warm-start file (THEORY.md section 12): an existing ``.npz`` that numpy can
    read without pickles; if it holds ``W``, a finite (b, n) array; if it holds
    ``centers``, a finite (b, 5n) array (the run that wrote it had the same network).

    Args:
        path_text: the file's path.
        n: number of joints.
        b: the controller's ``num_centers``.
        field: the field path named in errors.
        centers: the (b, 5n) RBF centres of the controller that starts from the file
            (None: not compared); a file whose ``centers`` differ was learned on another
            network and is refused.

    Raises:
        ConfigError: missing, not a .npz, unreadable, too large for its arrays, arrays
            that do not fit, or weights learned on other centres.
    """
    import os
    import zipfile

    if not path_text.lower().endswith(".npz"):
        raise ConfigError(
            field,
            "must name a .npz file (a weights.npz written by run), got "
            f"{checks.describe(path_text)}",
        )
    if not os.path.isfile(path_text):
        raise ConfigError(field, f"no file {checks.describe(path_text)}")
    name = os.path.basename(path_text)
    expected = {"W": (b, n), "centers": (b, 5 * n)}
    # What a weights.npz of this controller can hold uncompressed: W and centers as
    # float64, xi and kind, each with its .npy header (a larger directory: a zip bomb).
    most = 8 * (b * n + b * 5 * n) + 64 * 1024
    try:
        if not zipfile.is_zipfile(path_text):
            raise ConfigError(
                field,
                f"{name} is not an .npz archive (a single .npy array or another file named "
                ".npz?); give a weights.npz written by run",
            )
        with zipfile.ZipFile(path_text) as archive:
            size = sum(info.file_size for info in archive.infolist())
        if size > most:
            raise ConfigError(
                field,
                f"{name} unpacks to {size} bytes by its directory, more than the weights of "
                f"this controller take ({most} bytes at most): not a weights.npz of run",
            )
        with np.load(path_text, allow_pickle=False) as data:
            if not hasattr(data, "files"):
                raise ValueError("it holds one array, not an .npz archive")
            _warn_other_kind(data, field, name)
            for name, shape in expected.items():
                if name not in data.files:
                    continue
                arr = data[name]
                if arr.shape != shape:
                    raise ConfigError(
                        field,
                        f"{name} in {os.path.basename(path_text)} has shape {arr.shape}; this "
                        f"controller needs {shape} (num_centers = {b}, {n} joints)",
                    )
                if arr.dtype.kind not in "iuf" or not np.all(np.isfinite(arr)):
                    raise ConfigError(
                        field, f"{name} in {os.path.basename(path_text)} is not all finite numbers"
                    )
                if name == "centers" and centers is not None:
                    mine = np.asarray(centers, dtype=float)
                    if not np.allclose(arr, mine, rtol=1e-12, atol=1e-12):
                        raise ConfigError(
                            field,
                            f"{name} in {os.path.basename(path_text)} spans "
                            f"[{arr.min():g}, {arr.max():g}], this controller's "
                            f"[{mine.min():g}, {mine.max():g}]: the weights were learned on "
                            "other RBF centres (another c_span)",
                        )
    except ConfigError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ConfigError(
            field, f"cannot read {os.path.basename(path_text)} as .npz: {str(exc)[:100]}"
        ) from None
