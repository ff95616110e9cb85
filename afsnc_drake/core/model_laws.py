"""The model-based laws (THEORY.md section 15): computed torque and PD with gravity
compensation, on the controller's own nominal model of the arm.

Plain functions over a *nominal dynamics* object, so that the math is here (no pydrake)
and the model is whatever evaluates it: the controllers pass Drake's inverse dynamics on
a nominal MultibodyPlant (:mod:`afsnc_drake.systems.model_controllers`), the tests a
hand-written two-link arm or the project's Newton-Euler. A nominal dynamics object has

- ``inverse_dynamics(q, v, a)``: ``M(q) a + C(q, v) v - tau_g(q)``, the generalized force
  that gives the acceleration a at (q, v) (Drake's ``CalcInverseDynamics`` with no
  applied force);
- ``gravity(q)``: ``g(q) = -tau_g(q)``, the generalized force that holds the arm still at
  q (minus Drake's ``CalcGravityGeneralizedForces``).

Error convention as everywhere: ``e = qd - q``, ``edot = vd - v``. They also work on numpy
object arrays of pydrake's AutoDiffXd (scalar conversion).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt


class NominalDynamics(Protocol):
    """What the model-based laws evaluate (see the module's docstring)."""

    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> np.ndarray: ...

    def gravity(self, q: Any) -> np.ndarray: ...


@dataclasses.dataclass(frozen=True)
class ModelTorque:
    """What one sample of a model-based law computes.

    Attributes:
        tau: the unclipped torque (n).
        model_term: the nominal model's part of it (n): ``M(q) qd_ddot + C(q, v) v + g(q)``
            for computed torque, ``g(q)`` for PD (the controllers' ``nn_estimate``).
    """

    tau: np.ndarray
    model_term: np.ndarray


def reference_acceleration(
    accel: npt.ArrayLike, e: Any, edot: Any, kp: npt.ArrayLike, kd: npt.ArrayLike
) -> Any:
    """The computed-torque reference acceleration ``qd_ddot + Kd edot + Kp e`` (Kp in
    1/s^2, Kd in 1/s): on the exact model the error obeys ``e'' + Kd e' + Kp e = 0``."""
    return accel + kd * edot + kp * e


def pd_term(e: Any, edot: Any, kp: npt.ArrayLike, kd: npt.ArrayLike) -> Any:
    """``Kp e + Kd edot`` (Kp in N m/rad, Kd in N m s/rad)."""
    return kp * e + kd * edot


def computed_torque(
    model: NominalDynamics, q: Any, v: Any, accel: Any, e: Any, edot: Any, kp: Any, kd: Any
) -> ModelTorque:
    """``tau = M(q)(qd_ddot + Kd edot + Kp e) + C(q, v) v + g(q)``: the nominal inverse
    dynamics at the reference acceleration."""
    tau = model.inverse_dynamics(q, v, reference_acceleration(accel, e, edot, kp, kd))
    return ModelTorque(tau, model.inverse_dynamics(q, v, accel))


def gravity_pd(
    model: NominalDynamics, q: Any, v: Any, accel: Any, e: Any, edot: Any, kp: Any, kd: Any
) -> ModelTorque:
    """``tau = Kp e + Kd edot + g(q)``: PD with nominal gravity compensation."""
    g = model.gravity(q)
    return ModelTorque(pd_term(e, edot, kp, kd) + g, g)


#: The model-based laws by name (a kind's ``model_law`` in :mod:`afsnc_drake.core.kinds`).
MODEL_LAWS: dict[str, Callable[..., ModelTorque]] = {
    "computed_torque": computed_torque,
    "gravity_pd": gravity_pd,
}


def error_filter(e: Any, edot: Any, kp: Any, kd: Any) -> Any:
    """``edot + Kd^-1 Kp e``, the error combination a model-based law weighs (``Kd`` times
    it is the PD term): what their ``sliding_surface`` output reports (no sliding mode)."""
    return edot + (kp / kd) * e
