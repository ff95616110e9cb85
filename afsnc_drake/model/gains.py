"""Gains for arms other than the paper's: the sampled-loop limit and inertia-scaled gains
(docs/ARMS.md).

With the torque held over each control period T, a joint of inertia I under the
velocity-like feedback ``tau = K s`` (K = K1 + xi for the adaptive controllers) is the
sampled double integrator with ZOH. Its characteristic polynomial (with s = edot + Lambda e)
is stable iff (Jury) ``a = K T / I < 2`` and ``Lambda T < 2`` (THEORY.md section 4): with the
paper's Lambda T = 0.1 the gain limit is ``K T / I < 2``. For n coupled joints the same
bound holds for the spectral radius of ``T M(q)^-1 K``: the paper's gains (K1 + xi = 25 at
T = 5 ms) need a smallest mass-matrix eigenvalue well above 0.0625 kg m^2, which a
7-DOF arm's wrist (about 3e-4 kg m^2 for the iiwa's flange) is far from.
"""

from __future__ import annotations

import typing

import numpy as np
import numpy.typing as npt

from afsnc_drake.config.params import per_joint
from afsnc_drake.model.plant import make_plant


def mass_matrix(plant_config: typing.Any, q: npt.ArrayLike) -> np.ndarray:
    """Drake's mass matrix M(q) of the arm of ``plant_config``.

    Args:
        plant_config: :class:`~afsnc_drake.config.scenario.PlantConfig`.
        q: joint positions (n).

    Returns:
        The (n, n) mass matrix (kg m^2 for revolute joints).
    """
    # (Any: pydrake's stubs spell their arrays in a form numpy's types do not match)
    plant: typing.Any = make_plant(plant_config)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.asarray(q, dtype=float))
    return plant.CalcMassMatrix(context)


def effective_inertia(M: npt.ArrayLike) -> np.ndarray:
    """The inertia each joint sees when the other joints are free: ``1 / (M^-1)_ii``.

    Args:
        M: (n, n) mass matrix.
    """
    return 1.0 / np.diag(np.linalg.inv(np.asarray(M, dtype=float)))


def sampled_loop_margin(M: npt.ArrayLike, gain: npt.ArrayLike, period: float) -> float:
    """Spectral radius of ``T M^-1 K`` (K = diag(gain)): the sampled loop of
    :mod:`afsnc_drake.model.gains` is stable for values below 2 (exactly, for one joint).

    Args:
        M: (n, n) mass matrix.
        gain: the velocity-like gain K1 + xi per joint (scalar or n values).
        period: control period T (s).
    """
    M = np.asarray(M, dtype=float)
    K = per_joint(gain, M.shape[0], "gain", inclusive=True)
    return float(np.max(np.abs(np.linalg.eigvals(period * np.linalg.solve(M, np.diag(K))))))


def inertia_scaled_k1(M: npt.ArrayLike, period: float, margin: float = 0.35) -> np.ndarray:
    """Per-joint K1 that puts each joint at the same sampled-loop margin:
    ``K1_i = margin * I_eff,i / T`` with :func:`effective_inertia` (use xi = 0).

    Args:
        M: (n, n) mass matrix at a nominal pose.
        period: control period T (s).
        margin: the target value of K1_i T / I_eff,i (well below 2; coupling between
            joints raises the spectral radius of T M^-1 K above it, see docs/ARMS.md).
    """
    return margin * effective_inertia(M) / float(period)
