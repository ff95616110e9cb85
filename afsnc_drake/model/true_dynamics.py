"""The true nonlinearity f(x) of eq. (15), computed from a model of the plant.

The network controllers learn ``f_hat`` as an estimate of

    f = D(q) (qd_ddot + a e_dot + b d/dt sig(e)^r) + C(q, q_dot) (qd_dot + a e + b sig(e)^r)
        + F(q_dot) + g(q)

(THEORY.md section 5), where the surface is ``s = e_dot + a e + b sig(e)^r``: a = phi1, b = phi2
for AFSNC's fast surface, a = Lambda, b = 0 for the linear surface of SMC, NNSMC and
NNSMAC. :class:`TrueDynamics` evaluates it from its *own* MultibodyPlant (the controllers
never see the model), with the simulated plant's masses and friction, so that Fig. 6 can
show f beside f_hat.

Drake exposes only the product C(q, v) v (``CalcBiasTerm``), while eq. (15) needs C(q, v)
times another vector w. For the Christoffel-symbol C (the one whose ``D_dot - 2 C`` is
skew-symmetric, and the one printed in the paper's appendix),
``C(q, v) w = sum_jk Gamma_ijk(q) w_j v_k`` with ``Gamma_ijk`` symmetric in j and k, so
``C(q, v) w = C(q, w) v`` is the symmetric bilinear form of the quadratic form
``c(u) = C(q, u) u``, and the polarization identity gives it exactly:

    C(q, v) w = (c(v + w) - c(v - w)) / 4.
"""

import typing

import numpy as np
import numpy.typing as npt
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, LeafSystem

from afsnc_drake.config.resolve import resolve_friction
from afsnc_drake.core import kernel
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.core.surfaces import sig, sig_rate
from afsnc_drake.model.plant import apply_masses, make_plant
from afsnc_drake.model.rnea import inverse_dynamics, pack_tree, tree_model

_INV_2_SQRT_2 = 1.0 / (2.0 * np.sqrt(2.0))


def coriolis_times(
    plant: MultibodyPlant, context: Context, v: npt.ArrayLike, w: npt.ArrayLike
) -> np.ndarray:
    """``C(q, v) w`` for the Christoffel-symbol Coriolis matrix, from Drake's bias term.

    Uses the polarization identity ``C(q, v) w = (c(v + w) - c(v - w)) / 4`` with
    ``c(u) = C(q, u) u`` from ``CalcBiasTerm``. The velocities in ``context`` are
    overwritten (they are left equal to ``v - w``).

    Args:
        plant: a finalized MultibodyPlant.
        context: its context, holding the positions q.
        v: the velocity the matrix is evaluated at (nv).
        w: the vector it multiplies (nv).

    Returns:
        The (nv,) vector C(q, v) w.
    """
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    plant.SetVelocities(context, v + w)
    # (Any: pydrake's stubs spell their arrays in a form numpy's types do not match)
    plus: typing.Any = plant.CalcBiasTerm(context)
    plant.SetVelocities(context, v - w)
    minus: typing.Any = plant.CalcBiasTerm(context)
    return (plus - minus) / 4.0


def surface_coefficients(
    kind: str, params: typing.Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The surface of a controller as ``s = e_dot + a e + b sig(e)^r``.

    Args:
        kind: controller kind; a kind with the fast surface (``afsnc``: a = phi1,
            b = phi2) or the linear one (a = Lambda, b = 0, r = 1), as its registry entry
            says (:mod:`afsnc_drake.core.kinds`).
        params: its :class:`~afsnc_drake.config.params.ResolvedParams` (gains per joint).

    Returns:
        (a, b, r), arrays of length n.
    """
    if get_kind(kind).surface == "fast":
        return params.phi1, params.phi2, params.r
    n = len(params.lam)
    return params.lam, np.zeros(n), np.ones(n)


def true_f(
    plant: MultibodyPlant,
    context: Context,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    qd: npt.ArrayLike,
    vd: npt.ArrayLike,
    ad: npt.ArrayLike,
    a: npt.ArrayLike,
    b: npt.ArrayLike,
    r: npt.ArrayLike,
    viscous_friction: npt.ArrayLike = 0.0,
    coulomb_friction: npt.ArrayLike = 0.0,
) -> np.ndarray:
    """Eq. (15): the nonlinearity the network estimates, from the plant model.

    ``f = D (ad + a e_dot + b d/dt sig(e)^r) + C(q, v) (vd + a e + b sig(e)^r) + F(v) + g``
    with ``e = qd - q``, ``e_dot = vd - v``, ``F(v) = Fv v + Fc sgn(v)`` and
    ``g = -CalcGravityGeneralizedForces``. For r < 1, |e| is floored inside |e|^(r-1)
    (:func:`~afsnc_drake.core.surfaces.sig_rate`).

    Args:
        plant: a finalized MultibodyPlant of the arm.
        context: its context (mass overrides already applied); its state is overwritten.
        q, v: joint positions and velocities (n).
        qd, vd, ad: desired positions, velocities and accelerations (n).
        a, b, r: surface coefficients (see :func:`surface_coefficients`).
        viscous_friction: Fv, scalar or n values.
        coulomb_friction: Fc, scalar or n values.

    Returns:
        The (n,) vector f(x).
    """
    # (the rows unpacked by name: mypy cannot place a star argument before others)
    q_, v_, qd_, vd_, ad_ = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, qd, vd, ad))
    return true_f_samples(
        plant, context, q_, v_, qd_, vd_, ad_, a, b, r, viscous_friction, coulomb_friction
    )[0]


def true_f_samples(
    plant: MultibodyPlant,
    context: Context,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    qd: npt.ArrayLike,
    vd: npt.ArrayLike,
    ad: npt.ArrayLike,
    a: typing.Any,
    b: typing.Any,
    r: typing.Any,
    viscous_friction: typing.Any = 0.0,
    coulomb_friction: typing.Any = 0.0,
) -> np.ndarray:
    """:func:`true_f` at many samples at once (rows), e.g. over a run's logs.

    The elementwise terms are computed for all rows together; only the model's D(q),
    g(q) and C(q, v) w are evaluated row by row. :func:`true_f` is this with one row.

    Args:
        plant: a finalized MultibodyPlant of the arm.
        context: its context (mass overrides already applied); its state is overwritten.
        q, v, qd, vd, ad: (N, n) arrays of positions, velocities and the reference.
        a, b, r: surface coefficients (see :func:`surface_coefficients`).
        viscous_friction: Fv, scalar or n values.
        coulomb_friction: Fc, scalar or n values.

    Returns:
        The (N, n) array of f(x) per row.
    """
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    qd, vd, ad = (np.asarray(x, dtype=float) for x in (qd, vd, ad))
    e, edot = qd - q, vd - v
    qr_dot = vd + a * e
    qr_ddot = ad + a * edot
    if np.any(b):
        qr_dot = qr_dot + b * sig(e, r)
        qr_ddot = qr_ddot + b * sig_rate(e, edot, r)
    out = viscous_friction * v + coulomb_friction * np.sign(v)
    return out + model_terms(plant, context, q, v, qr_dot, qr_ddot)


def model_terms(
    plant: MultibodyPlant,
    context: Context,
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    w: npt.ArrayLike,
    a: npt.ArrayLike,
    step: str = "auto",
) -> np.ndarray:
    """``D(q) a + C(q, v) w + g(q)`` at N samples (rows): by the batch Newton-Euler pass of
    :mod:`afsnc_drake.model.rnea` where the plant's tree allows (two passes, with the
    polarization identity of this module's docstring), else by Drake row by row
    (:func:`model_terms_drake`, the reference; tests hold the three together).

    The pass runs compiled (``model_terms`` of afsnc_drake/csrc/step.c, the same
    operations one sample at a time) where the compiled control step is available, else
    in numpy (:func:`afsnc_drake.model.rnea.inverse_dynamics`).

    Args:
        plant: a finalized MultibodyPlant of the arm.
        context: its context (mass overrides applied); its state may be overwritten.
        q, v: (N, n) positions and velocities.
        w: (N, n) the vector C(q, v) multiplies.
        a: (N, n) the acceleration D(q) multiplies.
        step: ``"auto"``, ``"compiled"`` or ``"numpy"``, as the controllers' ``step``
            (:func:`afsnc_drake.core.kernel.resolve_step`).
    """
    tree = tree_model(plant, context)
    if tree is None:
        return model_terms_drake(plant, context, q, v, w, a)
    if kernel.resolve_step(step) == "compiled":
        q, v, w, a = (np.ascontiguousarray(x, dtype=float) for x in (q, v, w, a))
        out = np.empty_like(q)
        # (not None: resolve_step chose the compiled step, so the extension is there)
        compiled = typing.cast(typing.Callable[..., None], kernel.model_terms)
        compiled(pack_tree(tree), q, v, w, a, out)
        return out
    # With ID(u, x) = D x + c(u) + g (one Newton-Euler pass) and the polarization identity,
    # 2 ID((v + w) / (2 sqrt 2), a / 2) - ID((v - w) / 2, 0)
    #   = D a + (c(v + w) - c(v - w)) / 4 + g = D a + C(q, v) w + g:
    # two passes, run as one on the stacked rows.
    q, v, w, a = (np.asarray(x, dtype=float) for x in (q, v, w, a))
    N = q.shape[0]
    tau = inverse_dynamics(
        tree,
        np.concatenate([q, q]),
        np.concatenate([(v + w) * _INV_2_SQRT_2, (v - w) * 0.5]),
        np.concatenate([a * 0.5, np.zeros_like(a)]),
    )
    return 2.0 * tau[:N] - tau[N:]


def model_terms_drake(
    plant: MultibodyPlant,
    context: Context,
    q: typing.Any,
    v: typing.Any,
    w: typing.Any,
    a: typing.Any,
) -> np.ndarray:
    """:func:`model_terms` by Drake's mass matrix, bias term and gravity, one row at a
    time (the reference; any plant).

    Args:
        plant: a finalized MultibodyPlant of the arm.
        context: its context (mass overrides applied); its state is overwritten.
        q, v, w, a: (N, n) arrays as in :func:`model_terms`.
    """
    out = np.empty_like(np.asarray(q, dtype=float))
    for k in range(out.shape[0]):
        plant.SetPositions(context, q[k])
        out[k] = (
            plant.CalcMassMatrix(context) @ a[k]
            + coriolis_times(plant, context, v[k], w[k])
            - plant.CalcGravityGeneralizedForces(context)
        )
    return out


def make_model(
    plant_config: typing.Any, plant: typing.Optional[MultibodyPlant] = None
) -> tuple[MultibodyPlant, Context, np.ndarray, np.ndarray]:
    """The model f(x) is computed from: a plant of the arm with the scenario's mass
    overrides in a context of its own, and the friction per joint.

    Args:
        plant_config: the scenario's :class:`~afsnc_drake.config.scenario.PlantConfig`
            (raw or resolved).
        plant: a finalized MultibodyPlant of that model to use (the closed loop's own:
            its dynamics are evaluated in a separate context, so the model is not parsed
            again), or None to build a standalone one.

    Returns:
        (plant, context, viscous_friction, coulomb_friction), the last two of length n.
    """
    if plant is None:
        plant = make_plant(plant_config)
    context = plant.CreateDefaultContext()
    apply_masses(plant, context, plant_config.masses)
    fv, fc = resolve_friction(plant_config, plant.num_velocities())
    return plant, context, fv, fc


class TrueDynamics(LeafSystem):
    """Computes the true f(x) of eq. (15) from its own model of the plant.

    The system owns a standalone MultibodyPlant built from the scenario's
    :class:`~afsnc_drake.config.scenario.PlantConfig` (same URDF, gravity, mass overrides and
    friction as the simulated plant), so the controllers stay model-free.

    Ports:
        inputs: ``estimated_state`` [q, v] (2n), ``desired_state`` [qd, vd] (2n),
            ``desired_acceleration`` (n).
        output: ``f`` (n).

    Args:
        plant_config: the scenario's PlantConfig.
        kind: controller kind, choosing the surface (see :func:`surface_coefficients`).
        params: the controller's ResolvedParams (e.g. ``controller.params``).
    """

    def __init__(self, plant_config: typing.Any, kind: str, params: typing.Any) -> None:
        LeafSystem.__init__(self)
        self._plant, self._context, self._fv, self._fc = make_model(plant_config)
        n = self._plant.num_velocities()
        self._n = n
        self._a, self._b, self._r = surface_coefficients(kind, params)
        self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.DeclareVectorInputPort("desired_state", 2 * n)
        self.DeclareVectorInputPort("desired_acceleration", n)
        self.DeclareVectorOutputPort("f", n, self._calc)

    @property
    def model(self) -> MultibodyPlant:
        """The system's own MultibodyPlant."""
        return self._plant

    def _calc(self, context: Context, output: typing.Any) -> None:  # output: a BasicVector
        # (Any: pydrake's stubs spell their arrays in a form numpy's types do not match)
        n = self._n
        # (Any: the stubs' Eval returns object)
        x: typing.Any = self.get_input_port(0).Eval(context)
        xd: typing.Any = self.get_input_port(1).Eval(context)
        ad: typing.Any = self.get_input_port(2).Eval(context)
        output.SetFromVector(
            true_f(
                self._plant,
                self._context,
                x[:n],
                x[n:],
                xd[:n],
                xd[n:],
                ad,
                self._a,
                self._b,
                self._r,
                self._fv,
                self._fc,
            )
        )
