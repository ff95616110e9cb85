"""What the controllers' state and stop messages look like from outside, and the weights
file they can start from: no LeafSystem here (they are in
:mod:`afsnc_drake.systems.controllers`).

- :func:`state_layout`: where tau, the diagnostics and the learned state [W, xi] sit in a
  controller's one discrete state vector;
- :func:`split_controller_state`: the C++ Demultiplexer of that vector that the closed
  loop reads;
- :func:`divergence_message` and :func:`parse_divergence`: the termination message a
  controller gives when it stops a diverging run, and the
  :class:`~afsnc_drake.errors.SimulationDiverged` read back from it;
- :func:`load_weights_file`: the ``weights.npz`` of a run, as initial weights.
"""

import os
import typing

import numpy as np
from pydrake.systems.framework import DiagramBuilder, System
from pydrake.systems.primitives import Demultiplexer

from afsnc_drake.errors import ConfigError, SimulationDiverged


def state_layout(n: int, b: int) -> dict[str, slice | int]:
    """Where each part of a controller's state vector sits (n joints, b centres): a dict
    name -> slice of ``generalized_force`` (tau), ``sliding_surface``, ``nn_estimate``,
    ``adaptive_gain`` (the xi used), ``weight_norms``, ``diagnostics`` (s, f_hat, xi,
    weight norms), ``rbf_weights`` (W), ``learned`` (W and xi) and ``xi`` (the next
    sample's xi; an int).

    Args:
        n: number of joints.
        b: number of RBF centres.
    """
    w0 = 4 * n + 1
    return {
        "generalized_force": slice(0, n),
        "sliding_surface": slice(n, 2 * n),
        "nn_estimate": slice(2 * n, 3 * n),
        "adaptive_gain": slice(3 * n, 3 * n + 1),
        "weight_norms": slice(3 * n + 1, 4 * n + 1),
        "diagnostics": slice(n, 4 * n + 1),
        "rbf_weights": slice(w0, w0 + b * n),
        "learned": slice(w0, w0 + b * n + 1),
        "xi": w0 + b * n,
    }


def split_controller_state(builder: DiagramBuilder, controller: typing.Any) -> System:
    """Adds a Demultiplexer (C++) that splits the controller's ``controller_state`` into
    [torque (n), diagnostics (3n + 1), learned (b n + 1)]: the closed loop takes the
    torque and the logged diagnostics from it with no Python at each evaluation (the
    controller's own ``generalized_force`` and ``diagnostics`` ports compute the same
    slices in Python).

    Args:
        builder: the DiagramBuilder holding ``controller``.
        controller: a controller.

    Returns:
        The Demultiplexer (outputs 0, 1, 2).
    """
    n, b = controller.num_joints, controller.num_centers
    demux = builder.AddNamedSystem(
        f"{controller.get_name()}_state", Demultiplexer([n, 3 * n + 1, b * n + 1])
    )
    builder.Connect(controller.GetOutputPort("controller_state"), demux.get_input_port())
    return demux


def divergence_message(joint: int, message: str) -> str:
    """The termination message a controller gives when it stops a run (joint 0-based);
    :func:`parse_divergence` reads it back."""
    return f"joint {joint + 1}: {message}"


def parse_divergence(time: float, message: str) -> SimulationDiverged | None:
    """The :class:`~afsnc_drake.errors.SimulationDiverged` of a termination message of
    :func:`divergence_message`, or None for another message."""
    head, _, rest = message.partition(": ")
    if not head.startswith("joint ") or not head[6:].isdigit():
        return None
    return SimulationDiverged(time, int(head[6:]) - 1, rest)


def load_weights_file(
    path: str | os.PathLike,
    num_centers: int,
    num_joints: int,
    field: str = "initial_weights",
) -> np.ndarray:
    """Reads the weights of a ``weights.npz`` that ``run`` wrote (array ``W``, (b, n)).

    Args:
        path: the file.
        num_centers: b of the controller that starts from them.
        num_joints: n.
        field: the field named in errors.

    Returns:
        The (b, n) float array.

    Raises:
        ConfigError: a missing or unreadable file, no ``W``, the wrong shape, non-finite.
    """
    try:
        with np.load(path) as data:
            if "W" not in data.files:
                raise ConfigError(field, f"{path} holds no array W (a weights.npz of run)")
            W = np.array(data["W"], dtype=float)
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(field, f"cannot read {path}: {str(exc).splitlines()[0][:200]}") from None
    if W.shape != (num_centers, num_joints):
        raise ConfigError(
            field,
            f"{path} holds weights of shape {W.shape}; this controller has "
            f"num_centers = {num_centers} and {num_joints} joints",
        )
    if not np.all(np.isfinite(W)):
        raise ConfigError(field, f"{path} holds non-finite weights")
    return W


def float_values(x: typing.Any) -> np.ndarray:
    """The float values of an array of floats or AutoDiffXd."""
    x = np.asarray(x)
    if x.dtype != object:
        return x
    return np.array([v.value() if hasattr(v, "value") else float(v) for v in x.ravel()])
