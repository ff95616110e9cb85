"""The checks a controller's constructor makes of its arguments, and the actuation matrix
of a plant it drives (THEORY.md section 12): ``initial_weights``, ``divergence_limits``,
``plant=`` / ``model_instance=``.
"""

import typing

import numpy as np
import numpy.typing as npt

from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT
from afsnc_drake.errors import ConfigError

#: The default divergence limits (|q| rad, |v| rad/s, |tau| N m) of :mod:`afsnc_drake.core.limits`.
DEFAULT_DIVERGENCE_LIMITS = (ANGLE_LIMIT, VELOCITY_LIMIT, TORQUE_LIMIT)


def check_weights(W: npt.ArrayLike, b: int, n: int) -> npt.NDArray[np.float64]:
    """``initial_weights`` as a (b, n) float array; ConfigError unless finite and of that
    shape.

    Args:
        W: the initial weights as given.
        b: the number of RBF centres (the rows).
        n: the number of joints (the columns).
    """
    try:
        W = np.array(W, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError("initial_weights", f"must be a ({b}, {n}) array of numbers") from None
    if W.shape != (b, n):
        raise ConfigError(
            "initial_weights", f"must have shape (num_centers, n) = ({b}, {n}), got {W.shape}"
        )
    if not np.all(np.isfinite(W)):
        raise ConfigError("initial_weights", "must be finite (it holds NaN or infinity)")
    return W


def check_divergence_limits(
    limits: typing.Optional[typing.Iterable[typing.Optional[float]]],
) -> tuple[float, ...]:
    """The (angle, velocity, torque) limits as floats (inf for off): three of them.

    Args:
        limits: None (all off) or three entries, each None (off) or a number at least
            the default (the compiled step's fast path only looks closer beyond the
            defaults, so a smaller limit would not be checked at every sample).
    """
    if limits is None:
        return (np.inf, np.inf, np.inf)
    try:
        entries = tuple(limits)
    except TypeError:
        entries = ()
    if len(entries) != 3:
        raise ConfigError(
            "divergence_limits",
            f"must be None or (angle, velocity, torque), got {limits!r}",
        )
    out: list[float] = []
    for name, value, default in zip(
        ("angle", "velocity", "torque"), entries, DEFAULT_DIVERGENCE_LIMITS
    ):
        if value is None:
            out.append(np.inf)
            continue
        try:
            value = float(value)
        except (TypeError, ValueError):
            value = np.nan
        if not value >= default:
            raise ConfigError(
                "divergence_limits",
                f"the {name} limit must be None (off) or a number >= {default:g}, "
                f"got {entries[len(out)]!r}",
            )
        out.append(value)
    return tuple(out)


def force_to_actuation(
    plant: typing.Any,  # Any: what the caller passed, refused here unless a MultibodyPlant
    model_instance: typing.Any,  # Any: a ModelInstanceIndex or None, checked against plant
    n: int,
) -> npt.NDArray[np.float64]:
    """B^-1 of ``plant`` (restricted to ``model_instance``, or the whole plant): the
    (n, n) matrix that maps the generalized force of the instance's velocities to its
    actuation input, in the order Drake's actuation port takes (the actuators' order,
    which need not be the joints').

    Args:
        plant: the plant the controller drives.
        model_instance: the arm's instance in it, or None for the whole plant.
        n: the controller's number of joints.

    Raises:
        ConfigError: ``plant`` not a finalized MultibodyPlant, ``model_instance`` not one
            of its instances, or that instance not fully actuated with n joints.
    """
    from pydrake.multibody.plant import MultibodyPlant

    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise ConfigError(
            "plant", f"must be a finalized MultibodyPlant (float), got {type(plant).__name__}"
        )
    nv, nu = plant.num_velocities(), plant.num_actuated_dofs()
    B = plant.MakeActuationMatrix()  # (nv, nu), columns in the actuation port's order
    rows: npt.NDArray[np.integer[typing.Any]]  # Any: numpy's integer of any width
    cols: npt.NDArray[np.integer[typing.Any]]
    if model_instance is None:
        rows, cols = np.arange(nv), np.arange(nu)
        what = "the plant"
    else:
        try:
            # Any: drake's stubs spell these float vectors differently from one version
            # to the next (the older as ndarray[float64], not numpy's NDArray)
            numbers: typing.Any = np.arange(nv, dtype=float)
            found: typing.Any = plant.GetVelocitiesFromArray(model_instance, numbers)
            name = plant.GetModelInstanceName(model_instance)
        except Exception:
            raise ConfigError(
                "model_instance", f"not a model instance of this plant: {model_instance!r}"
            ) from None
        rows = found.astype(int)
        starts: list[int] = []
        for index in plant.GetJointActuatorIndices(model_instance):
            actuator = plant.get_joint_actuator(index)
            starts.extend(
                range(actuator.input_start(), actuator.input_start() + actuator.num_inputs())
            )
        cols = np.array(sorted(starts), dtype=int)
        what = f"model instance {name!r}"
    if len(rows) != n or len(cols) != n:
        raise ConfigError(
            "plant",
            f"{what} has {len(rows)} velocities and {len(cols)} actuator inputs; this "
            f"controller has num_joints = {n} (a fully actuated arm of n joints is accepted)",
        )
    B_inst = B[np.ix_(rows, cols)]
    if abs(np.linalg.det(B_inst)) < 1e-12:
        raise ConfigError("plant", f"the actuation matrix of {what} is not invertible")
    return np.linalg.inv(B_inst)
