"""Actuation delay: the stability limit of the delayed sampled loop, and the delay
compensation of ``controllers.<kind>.delay_compensation`` (THEORY.md section 11,
docs/ARMS.md "Actuation delay").

The plain numpy functions here are the method; :class:`DelayCompensator` is a prototype
LeafSystem that puts them in front of an unchanged controller (so that the method can be
measured before it is folded into the controller's own step).

The limit. One joint of inertia I under ``tau = K s``, ``s = edot + Lambda e``, with the
torque held over each period T and reaching the plant d samples late, is the sampled double
integrator ``q_(k+1) = q_k + T v_k + T^2/(2 I) u_k``, ``v_(k+1) = v_k + T/I u_k``,
``u_k = tau_(k-d)``. With ``a = K T / I`` and ``b = Lambda T`` its characteristic
polynomial is::

    P_d(z) = z^d (z - 1)^2 + a ((1 + b/2) z - (1 - b/2))

(:func:`delayed_loop_polynomial`); the loop is stable iff every root is inside the unit
circle (:func:`schur_stable`, the Schur-Cohn / Jury recursion). The largest stable ``a``
is :func:`delayed_gain_limit`: 2 for d = 0, ``(1 - 3b/2) / (1 - b/2)^2`` for d = 1 and
``2 sin(pi / (2 (2d + 1)))`` for any d at b = 0 (1, 0.618, 0.445 for d = 1, 2, 3).

The compensation (:func:`predict_state`). At t_k the torque the controller computes acts
over [t_(k+d), t_(k+d+1)). So it is computed from a prediction of the state at t_(k+d):
the measured state carried d periods forward under the torques already sent but not yet
felt (tau_(k-d) ... tau_(k-1)), with the acceleration the plant showed over the last
period, ``(v_k - v_(k-1)) / T``, standing for everything the model does not know
(gravity, Coriolis, friction, disturbance), and an identified inverse inertia for the
change of torque since then: M(q)^-1 of the controller's model of the arm at the measured
q (:class:`InverseMassMatrix`; a constant M(q(0))^-1 is not enough on the iiwa,
docs/ARMS.md). The reference is extrapolated d periods with its own velocity and
acceleration (:func:`extrapolate_reference`). With the true inertia and a
constant disturbance the prediction is exact and the delayed loop is the undelayed one,
d samples later (stable for a < 2 again).
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiagramBuilder,
    EventStatus,
    LeafSystem,
    OutputPort,
    System,
)

from afsnc_drake.config import checks
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.errors import ConfigError


# --- the stability limit -------------------------------------------------------------------
def delayed_loop_polynomial(a: float, b: float, delay: int) -> np.ndarray:
    """Coefficients (highest power first) of the characteristic polynomial of one joint
    under ``tau = K (edot + Lambda e)`` with the torque held and delayed ``delay`` samples.

    ``P_d(z) = z^d (z - 1)^2 + a ((1 + b/2) z - (1 - b/2))``, degree d + 2.

    Args:
        a: K T / I.
        b: Lambda T.
        delay: d >= 0 (samples).

    Returns:
        The d + 3 coefficients.
    """
    d = int(delay)
    if d < 0:
        raise ConfigError("delay", f"must be an integer >= 0, got {delay!r}")
    p = np.zeros(d + 3)
    p[:3] = (1.0, -2.0, 1.0)
    p[-2] += a * (1.0 + b / 2.0)
    p[-1] += -a * (1.0 - b / 2.0)
    return p


def schur_stable(coeffs: npt.ArrayLike) -> bool:
    """True iff every root of the real polynomial ``coeffs`` (highest power first) lies
    strictly inside the unit circle, by the Schur-Cohn recursion (the Jury table):
    with ``c_n`` the leading and ``c_0`` the constant coefficient, the polynomial is Schur
    stable iff ``|c_0| < |c_n|`` and the degree-(n - 1) polynomial
    ``(c_n P(z) - c_0 P*(z)) / z`` is (``P*`` the reversed polynomial).

    Args:
        coeffs: real coefficients, highest power first, leading one nonzero.
    """
    c = np.trim_zeros(np.asarray(coeffs, dtype=float), "f")
    if c.size == 0:
        raise ValueError("the zero polynomial has no roots to test")
    while c.size > 1:
        lead, const = c[0], c[-1]
        if not abs(const) < abs(lead):
            return False
        # (lead P - const P*) / z: the z^n terms cancel, the constant term is zero.
        c = (lead * c - const * c[::-1])[:-1]
    return True


def delayed_gain_limit(b: float, delay: int, tol: float = 1e-9) -> float:
    """The largest ``a = K T / I`` for which the delayed sampled loop of one joint is
    stable (:func:`delayed_loop_polynomial`, :func:`schur_stable`), by bisection on
    [1e-3, 2] (the loop is stable from small a up to the limit).

    At b = 0 the position loop is marginal for every a (s = edot feeds back no
    position: a root at z = 1); the limit as b -> 0 is ``2 sin(pi / (2 (2d + 1)))``, the
    limit of the velocity loop ``z^(d+1) - z^d + a``.

    Args:
        b: Lambda T (> 0).
        delay: d >= 0 samples.
        tol: bisection tolerance on a.

    Returns:
        The limit, or 0.0 when even a = 1e-3 is unstable.
    """
    lo, hi = 1e-3, 2.0
    if not schur_stable(delayed_loop_polynomial(lo, b, delay)):
        return 0.0
    if schur_stable(delayed_loop_polynomial(hi, b, delay)):
        return hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if schur_stable(delayed_loop_polynomial(mid, b, delay)):
            lo = mid
        else:
            hi = mid
    return lo


# --- the compensation ----------------------------------------------------------------------
def predict_state(
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    v_prev: typing.Optional[npt.ArrayLike],
    applied: npt.ArrayLike,
    inverse_inertia: npt.ArrayLike,
    period: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The state d periods ahead, under the torques already sent.

    Each period j = 1..d is one exact ZOH step of the double integrator with the
    acceleration ``a_j = a_meas + M^-1 (applied[j] - applied[0])``, where
    ``a_meas = (v - v_prev) / T`` is what the plant showed over the last period while it
    felt ``applied[0]``::

        q <- q + T v + T^2 / 2 a_j,   v <- v + T a_j

    Args:
        q: measured positions at t_k (n).
        v: measured velocities at t_k (n).
        v_prev: measured velocities at t_(k-1) (n), or None at the first sample (then
            ``a_meas`` = 0).
        applied: (d + 1, n) torques in the order the plant feels them: row 0 acted over
            [t_(k-1), t_k) (tau_(k-1-d)), row j acts over [t_(k+j-1), t_(k+j))
            (tau_(k-1-d+j)); the last row is tau_(k-1), the torque sent last.
        inverse_inertia: the identified M^-1, an (n, n) matrix (or n values: a diagonal).
        period: the control period T (s).

    Returns:
        (q_pred, v_pred) at t_(k+d).
    """
    q = np.array(q, dtype=float)
    v = np.array(v, dtype=float)
    applied = np.asarray(applied, dtype=float)
    T = float(period)
    a_meas = np.zeros_like(v) if v_prev is None else (v - np.asarray(v_prev, dtype=float)) / T
    Minv = np.asarray(inverse_inertia, dtype=float)
    for j in range(1, applied.shape[0]):
        dtau = applied[j] - applied[0]
        acc = a_meas + (Minv @ dtau if Minv.ndim == 2 else Minv * dtau)
        q += T * v + 0.5 * T * T * acc
        v += T * acc
    return q, v


def extrapolate_reference(
    qd: npt.ArrayLike, vd: npt.ArrayLike, ad: npt.ArrayLike, horizon: float
) -> tuple[np.ndarray, np.ndarray]:
    """The reference ``horizon`` seconds ahead by its own Taylor series to second order:
    ``qd + h vd + h^2/2 ad``, ``vd + h ad`` (the acceleration is kept).

    Args:
        qd: desired positions (n).
        vd: desired velocities (n).
        ad: desired accelerations (n).
        horizon: h = d T (s).

    Returns:
        (qd_pred, vd_pred).
    """
    h = float(horizon)
    qd, vd, ad = (np.asarray(x, dtype=float) for x in (qd, vd, ad))
    return qd + h * vd + 0.5 * h * h * ad, vd + h * ad


def scheduled_gain_factor(b: float, delay: int) -> float:
    """The factor by which gain scheduling scales K1 (and K2, Q) for ``delay`` samples: the
    ratio of the delayed limit to the undelayed one, ``delayed_gain_limit(b, d) / 2``.

    Args:
        b: Lambda T.
        delay: d samples.
    """
    return delayed_gain_limit(b, delay) / 2.0


def compensated_loop_radius(a: float, b: float, delay: int, inertia_ratio: float = 1.0) -> float:
    """Spectral radius of the one-joint delayed loop with the compensation of
    :func:`predict_state` (regulation to zero, no disturbance): below 1 is stable.

    In units of T (``v' = v T``, ``u' = u T^2 / I``) the loop is
    ``q <- q + v' + u'/2``, ``v' <- v' + u'`` with ``u'_k = tau'_(k-d)`` and
    ``tau'_k = -a (v'_pred + b q_pred)``, the prediction made with ``M^-1`` =
    ``inertia_ratio / I`` (1: the true inertia; 0: no model, a purely kinematic
    extrapolation). The state is [q, v', v'_prev, tau'_(k-1-d) ... tau'_(k-1)].

    Args:
        a: K T / I.
        b: Lambda T.
        delay: d >= 1.
        inertia_ratio: I / I_identified (the model's inverse inertia relative to the
            true one).

    Returns:
        The largest |eigenvalue| of the (d + 4)-dimensional linear map.
    """
    d = int(delay)
    m = d + 4

    def step(x: np.ndarray) -> np.ndarray:
        q, v, v_prev = x[0], x[1], x[2]
        taus = x[3:]  # tau_(k-1-d) ... tau_(k-1)
        qp, vp = predict_state([q], [v], [v_prev], taus[:, None], [inertia_ratio], 1.0)
        tau_k = -a * (vp[0] + b * qp[0])
        u = taus[1]  # acts over [t_k, t_(k+1)): tau_(k-d)
        return np.concatenate([[q + v + 0.5 * u, v + u, v], taus[1:], [tau_k]])

    A = np.column_stack([step(e) for e in np.eye(m)])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


# --- Drake systems -------------------------------------------------------------------------
class InverseMassMatrix(LeafSystem):
    """``M(q)^-1`` of a model of the arm, for the compensation's prediction.

    The model is the controller's identified plant (as InverseDynamicsController has a
    controller plant), not the simulated one: a payload the model does not know is a
    model error the prediction sees.

    Ports:
        input: ``estimated_state`` [q, v] (2n).
        output: ``inverse_mass_matrix`` (n n, row-major (n, n)).

    Args:
        plant: a finalized MultibodyPlant of the arm (kept alive by this system).
    """

    def __init__(self, plant: MultibodyPlant) -> None:
        LeafSystem.__init__(self)
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        n = plant.num_velocities()
        self._n = n
        self._in = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.DeclareVectorOutputPort("inverse_mass_matrix", n * n, self._calc)
        self.set_name("inverse_mass_matrix")

    # (Any: pydrake's stubs spell the arrays their methods take and give as
    # ndarray[float64[m, 1]], which numpy's arrays do not match; Eval returns object)
    def _calc(self, context: Context, output: typing.Any) -> None:
        x: typing.Any = self._in.Eval(context)
        q = x[: self._n]
        self._plant.SetPositions(self._plant_context, q)
        M: typing.Any = self._plant.CalcMassMatrix(self._plant_context)
        output.SetFromVector(np.linalg.inv(M).ravel())


class DelayCompensator(LeafSystem):
    """Prototype of the delay compensation as a system in front of an unchanged
    controller: it feeds the controller the predicted state and reference at t_(k+d)
    instead of the measured ones (:func:`predict_state`, :func:`extrapolate_reference`).

    State: the last d torques the controller sent before the one it holds now
    (tau_(k-1-d) ... tau_(k-2) at t_k; tau_(k-1) is read live on ``commanded_torque``),
    the velocity measured at the previous sample, and [v_prev valid, time of the last
    sample]. It samples at t_k = k T (an initialization update at the start and a
    periodic one, the second skipped at the start time), like the controllers, so at t_k
    it sees the controller's output from before the controller's update at t_k: tau_(k-1).
    Its outputs are computed from the inputs at the instant they are read (direct
    feedthrough), so the controller's update at t_k sees the prediction from the state
    measured at t_k.

    Ports:
        inputs: ``estimated_state`` [q, v] (2n), the measured state;
            ``desired_state`` [qd, vd] (2n); ``desired_acceleration`` (n, optional: zero
            when unconnected); ``commanded_torque`` (n): the controller's
            ``generalized_force``; ``inverse_mass_matrix`` (n n, optional: the constant
            ``inverse_inertia`` when unconnected), e.g. from :class:`InverseMassMatrix`;
            ``applied_torque`` ((d + 1) n, optional): the torques the plant felt and will
            feel, row m over [t_(k-1+m), t_(k+m)), as measured by the caller (``drive``
            fixes it at every sample from when each command reached the robot, so a
            command that arrived a sample late is accounted for); when unconnected the
            rows are the assumed ones, tau_(k-1-d) ... tau_(k-1).
        outputs: ``predicted_state`` (2n) and ``predicted_desired_state`` (2n), for the
            controller's ``estimated_state`` and ``desired_state``.

    Args:
        num_joints: n.
        delay: d >= 1 samples compensated.
        control_period: T (s).
        inverse_inertia: a constant M^-1, (n, n) or n diagonal values, used while the
            ``inverse_mass_matrix`` input is unconnected (None: that input must be
            connected).
    """

    def __init__(
        self,
        num_joints: int,
        delay: int,
        control_period: float,
        inverse_inertia: typing.Optional[npt.ArrayLike] = None,
    ) -> None:
        LeafSystem.__init__(self)
        n = int(num_joints)
        d = checks.integer(delay, "delay_compensation", low=1)
        self._n, self._d, self._T = n, d, float(control_period)
        self._Minv: typing.Optional[np.ndarray] = None
        if inverse_inertia is not None:
            Minv = np.asarray(inverse_inertia, dtype=float)
            if Minv.shape not in ((n, n), (n,)):
                raise ConfigError(
                    "inverse_inertia", f"must be ({n}, {n}) or {n} values, got {Minv.shape}"
                )
            self._Minv = Minv
        self._state_in = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_in = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._accel_in = self.DeclareVectorInputPort("desired_acceleration", n)
        self._tau_in = self.DeclareVectorInputPort("commanded_torque", n)
        self._minv_in = self.DeclareVectorInputPort("inverse_mass_matrix", n * n)
        self._applied_in = self.DeclareVectorInputPort("applied_torque", (d + 1) * n)
        # (Any: the stubs take an int where Drake takes these indices, and only their
        # ndarray spelling for the vector)
        self._history: typing.Any = self.DeclareDiscreteState(d * n)
        self._v_prev: typing.Any = self.DeclareDiscreteState(n)
        flags: typing.Any = [0.0, -np.inf]
        self._flags: typing.Any = self.DeclareDiscreteState(BasicVector(flags))
        self.DeclareVectorOutputPort("predicted_state", 2 * n, self._calc_state)
        self.DeclareVectorOutputPort("predicted_desired_state", 2 * n, self._calc_desired)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, self._update)
        self.set_name("delay_compensator")

    @property
    def delay(self) -> int:
        """d, the samples compensated."""
        return self._d

    # The callbacks' outputs, discrete values and Eval results are Any, for the reasons given
    # at InverseMassMatrix._calc.
    def _applied(self, context: Context) -> np.ndarray:
        """(d + 1, n): tau_(k-1-d) ... tau_(k-1) at t_k (or the measured rows)."""
        if self._applied_in.HasValue(context):
            measured: typing.Any = self._applied_in.Eval(context)
            return np.asarray(measured, dtype=float).reshape(self._d + 1, self._n)
        hist: typing.Any = context.get_discrete_state(self._history).value()
        tau: typing.Any = self._tau_in.Eval(context)
        return np.vstack([hist.reshape(self._d, self._n), tau])

    def _inverse_inertia(self, context: Context) -> np.ndarray:
        if self._minv_in.HasValue(context):
            minv: typing.Any = self._minv_in.Eval(context)
            return minv.reshape(self._n, self._n)
        if self._Minv is None:
            raise ConfigError(
                "inverse_mass_matrix",
                "the DelayCompensator has no constant inverse_inertia: connect this input",
            )
        return self._Minv

    def _calc_state(self, context: Context, output: typing.Any) -> None:
        n = self._n
        x: typing.Any = self._state_in.Eval(context)
        flags: typing.Any = context.get_discrete_state(self._flags).value()
        valid = flags[0]
        v_prev: typing.Any = context.get_discrete_state(self._v_prev).value() if valid else None
        q, v = predict_state(
            x[:n], x[n:], v_prev, self._applied(context), self._inverse_inertia(context), self._T
        )
        output.SetFromVector(np.concatenate([q, v]))

    def _calc_desired(self, context: Context, output: typing.Any) -> None:
        n = self._n
        xd: typing.Any = self._desired_in.Eval(context)
        ad: typing.Any = (
            self._accel_in.Eval(context) if self._accel_in.HasValue(context) else np.zeros(n)
        )
        qd, vd = extrapolate_reference(xd[:n], xd[n:], ad, self._d * self._T)
        output.SetFromVector(np.concatenate([qd, vd]))

    def _update(self, context: Context, discrete_state: typing.Any) -> EventStatus:
        t = context.get_time()
        flags = discrete_state.get_mutable_value(self._flags)
        if flags[1] == t:
            return EventStatus.DidNothing()
        flags[:] = (1.0, t)
        applied = self._applied(context)
        discrete_state.get_mutable_value(self._history)[:] = applied[1:].ravel()
        x: typing.Any = self._state_in.Eval(context)
        discrete_state.get_mutable_value(self._v_prev)[:] = x[self._n :]
        return EventStatus.Succeeded()


def add_delay_compensator(
    builder: DiagramBuilder,
    controller: typing.Any,
    delay: int,
    plant_model: typing.Optional[MultibodyPlant] = None,
    inverse_inertia: typing.Optional[npt.ArrayLike] = None,
) -> System:
    """Puts a :class:`DelayCompensator` in front of ``controller`` in ``builder``: the
    sources already connected to its ``estimated_state`` and ``desired_state`` (and
    ``desired_acceleration``) are rerouted through the compensator, whose
    ``commanded_torque`` is the controller's ``generalized_force``.

    Args:
        builder: the DiagramBuilder holding ``controller``, its inputs connected.
        controller: a controller LeafSystem in ``builder``.
        delay: d >= 1 samples.
        plant_model: a finalized MultibodyPlant of the arm for M(q)^-1 at every sample
            (an :class:`InverseMassMatrix` on the measured state), or None to use
            ``inverse_inertia``.
        inverse_inertia: a constant M^-1 ((n, n) or n values), when ``plant_model`` is
            None.

    Returns:
        The DelayCompensator.
    """
    n = controller.num_joints
    name = controller.get_name()
    comp = builder.AddNamedSystem(
        f"{name}_delay_compensator",
        DelayCompensator(n, delay, controller.control_period, inverse_inertia),
    )
    sources = _input_sources(builder, controller)
    for port, out in (
        ("estimated_state", "predicted_state"),
        ("desired_state", "predicted_desired_state"),
    ):
        src = sources[port]
        builder.Disconnect(src, controller.GetInputPort(port))
        builder.Connect(src, comp.GetInputPort(port))
        builder.Connect(comp.GetOutputPort(out), controller.GetInputPort(port))
    if "desired_acceleration" in sources:
        builder.Connect(sources["desired_acceleration"], comp.GetInputPort("desired_acceleration"))
    builder.Connect(
        controller.GetOutputPort("generalized_force"), comp.GetInputPort("commanded_torque")
    )
    # The controller refuses a nonzero delay_compensation at Initialize without this mark.
    controller._delay_compensator = comp.get_name()
    if plant_model is not None:
        minv = builder.AddNamedSystem(f"{name}_inverse_mass_matrix", InverseMassMatrix(plant_model))
        builder.Connect(sources["estimated_state"], minv.get_input_port())
        builder.Connect(minv.get_output_port(), comp.GetInputPort("inverse_mass_matrix"))
    return comp


def _input_sources(builder: DiagramBuilder, system: System) -> dict[str, OutputPort]:
    """{input port name: the output port connected to it} of ``system`` in ``builder``."""
    sources: dict[str, OutputPort] = {}
    for (dest_sys, dest_index), (src_sys, src_index) in builder.connection_map().items():
        if dest_sys is system:
            port = system.get_input_port(int(dest_index)).get_name()
            sources[port] = src_sys.get_output_port(int(src_index))
    return sources


def delayed_gain_warning(
    controller: typing.Any, scenario: typing.Any, loop_delay: int, where: str
) -> typing.Optional[str]:
    """The warning for gains beyond the delayed-loop limit of docs/ARMS.md ("The limit with
    d samples of delay"), or None: with u = ``loop_delay`` - ``delay_compensation`` > 0
    samples of delay left uncompensated, a = the spectral radius of T M(q(0))^-1 (K1 + xi0)
    (xi0 only for the kinds with the adaptive gain; None for the model-based kinds, which
    this analysis of the sliding-mode gain does not cover)
    (:func:`~afsnc_drake.model.gains.sampled_loop_margin`, M of the scenario's URDF) against
    :func:`delayed_gain_limit` (b = Lambda T, the largest Lambda).

    Args:
        controller: the controller (its resolved ``params``, named by its kind).
        scenario: the Scenario.
        loop_delay: the samples of actuation delay of the loop (the interface's and
            ``faults.actuation_delay``).
        where: how the loop's delay comes about, for the message.
    """
    from afsnc_drake.model.gains import mass_matrix, sampled_loop_margin

    kind = get_kind(controller.KIND)
    if kind.family != "sliding_mode":  # the analysis is of the sliding-mode gain K1 (+ xi)
        return None
    p = controller.params
    left = int(loop_delay) - int(p.delay_compensation or 0)
    if left <= 0:
        return None
    T = float(controller.control_period)
    n = int(controller.num_joints)
    q0 = np.broadcast_to(np.asarray(scenario.initial_state.q, dtype=float), (n,))
    M = mass_matrix(dataclasses.replace(scenario.plant, masses=None), q0)
    xi0 = float(p.xi0) if kind.uses_adaptive_gain else 0.0  # (SMC and NNSMC have no xi)
    a = sampled_loop_margin(M, np.asarray(p.k1, dtype=float) + xi0, T)
    b = float(np.max(np.asarray(p.lam, dtype=float))) * T
    limit = delayed_gain_limit(b, left)
    if a < limit:
        return None
    path = f"controllers.{controller.KIND}"
    return (
        f"{path}.k1: with {left} sample{'s' if left > 1 else ''} of actuation delay left "
        f"uncompensated ({where}, {path}.delay_compensation: {int(p.delay_compensation or 0)}), "
        f"the spectral radius of T M(q0)^-1 ({'k1 + xi0' if xi0 else 'k1'}) is {a:.3g}, "
        f"beyond the delayed-loop limit {limit:.3g} (docs/ARMS.md): the loop is predicted "
        f"unstable; lower k1 or set delay_compensation: {int(loop_delay)}"
    )


def add_compensation(
    builder: DiagramBuilder, controller: typing.Any, scenario: typing.Any
) -> typing.Optional[System]:
    """Puts the delay compensation of ``controllers.<kind>.delay_compensation`` in front
    of ``controller`` (:func:`add_delay_compensator` with M(q)^-1 of the scenario's URDF,
    without its ``plant.masses`` overrides: the controller's model is the nominal arm),
    or does nothing when it is 0.

    Args:
        builder: the DiagramBuilder holding ``controller``, its inputs connected.
        controller: the controller.
        scenario: the Scenario.

    Returns:
        The DelayCompensator, or None.
    """
    from afsnc_drake.model.plant import make_plant

    d = int(controller.params.delay_compensation or 0)  # (None: built without a loop's delay)
    if d == 0:
        return None
    model = make_plant(dataclasses.replace(scenario.plant, masses=None))
    return add_delay_compensator(builder, controller, d, plant_model=model)
