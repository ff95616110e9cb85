"""The four controllers as Drake LeafSystems over one shared base (THEORY.md sections 4, 9).

Each controller samples its inputs at ``t_k = k T`` (an initialization update at t = 0
and a periodic update from T on), computes the torque from the current weights and gain,
then updates the weights and the gain. Everything it outputs is discrete state, published
with ``DeclareStateOutputPort``, so no output has direct feedthrough and the torque is held
between updates (a true zero-order hold).

Ports:
    inputs: ``estimated_state`` [q, v] (2n), ``desired_state`` [qd, vd] (2n),
        ``desired_acceleration`` ad (n).
    outputs: ``generalized_force`` tau_k (n); ``sliding_surface`` s_k (n);
        ``nn_estimate`` f_hat_k (n); ``adaptive_gain`` xi_k (1), the gain used in tau_k;
        ``rbf_weights`` W_(k+1) (b n, row-major (b, n)), the weights the next update uses.

The update has two implementations of the same sample (``step``): the compiled one (C,
:mod:`afsnc_drake.kernel`), the default when it is installed, and the numpy one
(``_update_numpy``); both are tested against the plain functions of surfaces.py, rbf.py
and laws.py.
"""

import math
import warnings

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from . import kernel as _kernel
from .errors import ConfigError, SimulationDiverged
from .laws import TorqueMap, switching_into, xi_update
from .monitor import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT, first_violation
from .params import check_kind, default_params, resolve_params
from .rbf import RbfFeatureMap, rbf_centers, weight_update_into
from .surfaces import SurfaceMap, fast_surface, linear_surface

# EventStatus is a value type (Drake copies it): one instance of each serves all updates
# and saves a pybind construction per sample.
_SUCCEEDED = EventStatus.Succeeded()
_DID_NOTHING = EventStatus.DidNothing()
# The divergence check at each sample (see ``SlidingModeControllerBase._update_numpy``): a sum
# of squares within the square of the smallest limit bounds every element by that limit,
# so the exact per-element check runs only when the sum is larger (or not finite).
_STATE_SAFE_SQ = min(ANGLE_LIMIT, VELOCITY_LIMIT) ** 2
_TORQUE_SAFE_SQ = TORQUE_LIMIT**2
# Those sums of squares overflow (to inf, which the exact check then reports) only for
# values beyond 1e154, in a run that is ending anyway: no warning for that.
warnings.filterwarnings(
    "ignore", message="overflow encountered in dot", category=RuntimeWarning, module=__name__
)


def _check_positive_int(value, field):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(field, f"must be an integer >= 1, got {value!r}")
    return int(value)


def _check_period(value, field="control_period"):
    try:
        T = float(value)
    except (TypeError, ValueError):
        raise ConfigError(field, f"must be a number of seconds > 0, got {value!r}") from None
    if not np.isfinite(T) or T <= 0:
        raise ConfigError(field, f"must be a finite number of seconds > 0, got {value!r}")
    return T


class SlidingModeControllerBase(LeafSystem):
    """Shared base of SMC, NNSMC, NNSMAC and AFSNC.

    Subclasses set three class attributes: ``KIND`` (the name), ``SURFACE``
    (``"linear"`` or ``"fast"``), ``USES_NETWORK`` and ``USES_ADAPTIVE_GAIN``.

    Args:
        num_joints: n, the number of joints (>= 1).
        params: a :class:`~afsnc_drake.params.ControllerParams`; None takes the kind's
            "paper" defaults.
        control_period: sampling period T in seconds (> 0).
        step: which implementation of the control step runs: ``"auto"`` (the compiled
            one when it is installed and current, else numpy), ``"compiled"`` or
            ``"numpy"`` (see :mod:`afsnc_drake.kernel`). Both compute the same values
            (equal to ~1e-15 relative); the compiled one is faster.
    """

    KIND = None
    SURFACE = "linear"
    USES_NETWORK = False
    USES_ADAPTIVE_GAIN = False

    def __init__(self, num_joints, params=None, control_period=0.005, step="auto"):
        LeafSystem.__init__(self)
        n = _check_positive_int(num_joints, "num_joints")
        self._n = n
        self._T = _check_period(control_period)
        self._step = _kernel.resolve_step(step)
        # Class constants looked up once (the update is the hot path).
        self._fast = self.SURFACE == "fast"
        self._network = self.USES_NETWORK
        self._adaptive = self.USES_ADAPTIVE_GAIN
        if params is None:
            params = default_params(self.KIND)
        p = resolve_params(params, n, f"controllers.{self.KIND}")
        b = p.num_centers
        self._b = b
        self._set_resolved(p, params)

        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_port = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._accel_port = self.DeclareVectorInputPort("desired_acceleration", n)
        # Optional gate (THEORY.md section 11): unconnected or >= 0.5, the controller runs;
        # below 0.5 a sample commands zero torque and leaves the weights and xi unchanged.
        self._enabled_port = self.DeclareVectorInputPort("enabled", 1)
        self._zeros_accel = np.zeros(n)
        self.set_name(self.KIND)

        xi_init = p.xi0 if self.USES_ADAPTIVE_GAIN else 0.0
        self._tau_group = self.DeclareDiscreteState(n)
        self._s_group = self.DeclareDiscreteState(n)
        self._fhat_group = self.DeclareDiscreteState(n)
        self._xi_used_group = self.DeclareDiscreteState(BasicVector([xi_init]))
        self._w_group = self.DeclareDiscreteState(b * n)
        # Internal (unpublished) state: [xi_(k+1), time of the last sample]. The time lets
        # the periodic event at the start time skip the sample the initialization event
        # has just taken (see below); it shares the group with xi so that the update
        # reads one group instead of two.
        self._xi_group = self.DeclareDiscreteState(BasicVector([xi_init, -np.inf]))

        self.DeclareStateOutputPort("generalized_force", self._tau_group)
        self.DeclareStateOutputPort("sliding_surface", self._s_group)
        self.DeclareStateOutputPort("nn_estimate", self._fhat_group)
        self.DeclareStateOutputPort("adaptive_gain", self._xi_used_group)
        self.DeclareStateOutputPort("rbf_weights", self._w_group)

        # One update at the start (initialization) and then at 0, T, 2T, ... The periodic
        # event has offset 0 so that its times are exactly k*T, the times of Drake's
        # periodic loggers and ZeroOrderHolds: with offset T its times T + (k-1) T differ
        # from k T by one rounding step for about a third of the k, which adds a tiny
        # integrator step at each of them and, where the update falls just before a
        # logger, logs the next sample's values. The periodic event at the start time
        # would repeat the initialization update; the sample-time state skips it.
        #: The :class:`~afsnc_drake.errors.SimulationDiverged` found by the divergence
        #: check of the last sample that stopped a run, else None (``run_loop`` clears
        #: it before a run and raises it after).
        self.divergence = None
        self._set_view_cache(False)
        # The step is chosen once (set_params keeps it): the event calls it directly.
        update = self._update_compiled if self._step == "compiled" else self._update_numpy
        self.DeclareInitializationDiscreteUpdateEvent(update)
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, update)

    def _set_resolved(self, p, params):
        """Stores resolved parameters and precomputes what the update needs."""
        n, b = self._n, self._b
        self._p = p
        self._params = params
        self._centers = rbf_centers(p.num_centers, p.c_span, 5 * n)
        self._features = RbfFeatureMap(self._centers, p.width)
        # Scratch buffers of the update: x = [q, v, qd, vd, ad] lives in the feature map.
        self._x = self._features.x
        self._x_parts = (self._x[: 2 * n], self._x[2 * n : 4 * n], self._x[4 * n :])
        # s and tau as matrix-vector products; s, sw(s) and f_hat are computed into the
        # torque map's buffer and copied into the state.
        self._surface_map = SurfaceMap(n, self.SURFACE, lam=p.lam, phi1=p.phi1, phi2=p.phi2, r=p.r)
        self._torque_map = TorqueMap(n, p.k1, p.k2)
        self._zeros_n = np.zeros(n)
        self._work_row = np.zeros((1, n))
        self._work_bn = np.zeros((b, n))
        self._q_period = p.q_gain * self._T
        self._xi_constant = p.gamma_xi == 0.0 and p.sigma_xi == 0.0
        # The compiled step holds a copy of these parameters and maps: a new one for new
        # parameters (it binds the state views again at the next update).
        self._views = None
        self._kernel = None
        if self._step == "compiled":
            self._kernel = _kernel.make_kernel(
                n,
                b,
                p,
                self._surface_map,
                self._features,
                self._torque_map,
                self._q_period,
                self._T,
                fast=self._fast,
                network=self._network,
                adaptive=self._adaptive,
                xi_constant=self._xi_constant,
                state_safe_sq=_STATE_SAFE_SQ,
                torque_safe_sq=_TORQUE_SAFE_SQ,
            )

    def set_params(self, params):
        """Replaces the controller's parameters without rebuilding the diagram.

        The parameters belong to the system (like a Gain's gain), not to a context: the
        change applies to every context from the next update on. Only parameters that
        keep the state layout and defaults may change: ``num_centers`` (and ``xi0`` for
        the adaptive kinds, the default of the xi state) must stay the same. The state
        (weights, xi) is not touched; reset the context for a fresh run (``run_loop``
        does). Use this to reuse one diagram across the runs of a sweep.

        Args:
            params: a :class:`~afsnc_drake.params.ControllerParams`.

        Raises:
            ConfigError: bad parameters, or a different ``num_centers``.
        """
        p = resolve_params(params, self._n, f"controllers.{self.KIND}")
        if p.num_centers != self._b:
            raise ConfigError(
                f"controllers.{self.KIND}.num_centers",
                f"cannot change on a built controller ({self._b} -> "
                f"{p.num_centers}): build a new one",
            )
        if self.USES_ADAPTIVE_GAIN and p.xi0 != self._p.xi0:
            raise ConfigError(
                f"controllers.{self.KIND}.xi0",
                f"cannot change on a built controller ({self._p.xi0:g} -> "
                f"{p.xi0:g}): it is the default state; build a new one",
            )
        self._set_resolved(p, params)
        return p

    # --- accessors --------------------------------------------------------------
    @property
    def num_joints(self):
        """Number of joints n."""
        return self._n

    @property
    def control_period(self):
        """Control period T (s)."""
        return self._T

    @property
    def params(self):
        """The resolved parameters (gains broadcast to n joints)."""
        return self._p

    @property
    def step(self):
        """The control step that runs: ``"compiled"`` or ``"numpy"``."""
        return self._step

    @property
    def centers(self):
        """The (b, 5n) array of RBF centres."""
        return self._centers

    # --- the math of one sample ---------------------------------------------------
    def surface(self, e, edot):
        """The controller's sliding surface s(e, edot)."""
        p = self._p
        if self.SURFACE == "fast":
            return fast_surface(e, edot, p.phi1, p.phi2, p.r)
        return linear_surface(e, edot, p.lam)

    def _read_input(self, port, context):
        value = port.Eval(context)
        if not np.all(np.isfinite(value)):
            bad = int(np.flatnonzero(~np.isfinite(value))[0])
            raise ConfigError(
                port.get_name(),
                f"input is not finite at t = "
                f"{context.get_time():.6g} s (element {bad}: {value[bad]})",
            )
        return value

    def _accel(self, context):
        """desired_acceleration, zero when the port is not connected."""
        if self._accel_port.HasValue(context):
            return self._accel_port.Eval(context)
        return self._zeros_accel

    def _disabled(self, context):
        """True when the ``enabled`` input is connected and below 0.5."""
        return self._enabled_port.HasValue(context) and self._enabled_port.Eval(context)[0] < 0.5

    def _check_inputs(self, context):
        for port in (self._state_port, self._desired_port, self._accel_port):
            if port.HasValue(context):
                self._read_input(port, context)

    def _stop(self, context, found):
        """Records the divergence ``found`` = (joint, message) at this sample and
        returns the status that ends the simulation."""
        joint, message = found
        self.divergence = SimulationDiverged(context.get_time(), joint, message)
        return EventStatus.ReachedTermination(self, str(self.divergence))

    def _check_sample(self, context, x_state, xx):
        """The slow path of the input checks (``||x||^2`` is large or not finite).

        The measured state is checked against the divergence limits of
        :mod:`~afsnc_drake.monitor`; finite values beyond them end the run. Non-finite
        inputs raise ConfigError naming the port, as before (``run_loop`` turns a
        non-finite ``estimated_state`` into SimulationDiverged).

        Returns:
            None to go on, or the EventStatus that ends the run.
        """
        n = self._n
        found = first_violation(x_state[:n], x_state[n:], np.zeros(n))
        if found is not None:
            if np.all(np.isfinite(x_state)):
                return self._stop(context, found)
            joint, message = found
            self.divergence = SimulationDiverged(context.get_time(), joint, message)
        if not math.isfinite(xx):
            self._check_inputs(context)
        return None

    # --- state views --------------------------------------------------------------
    def _set_view_cache(self, enabled):
        """Lets the update keep the numpy views of the state groups of the
        ``DiscreteValues`` it is handed, instead of asking Drake for six views at every
        sample (about 1 us each inside the loop).

        Only safe while the ``DiscreteValues`` the views point into stays alive: a
        Simulator hands the same object (its ``discrete_updates_``, verified by identity)
        to every update, so ``run_loop`` enables the cache for the span of one
        ``Initialize`` + ``AdvanceTo`` of a Simulator it holds, and disables it (dropping
        the views) afterwards. While enabled, an update handed another object builds
        fresh views for it (and caches those). Disabled (the default), every update asks
        Drake for its views.

        Args:
            enabled: True to keep views (until the next call), False to drop them.
        """
        self._cache_views = bool(enabled)
        self._views = None
        if self._kernel is not None:
            self._kernel.unbind()

    def _state_views(self, discrete_state):
        """The mutable numpy views (discrete_state, internal [xi, t_last], s, W as
        (b, n), f_hat, xi used, tau) of one ``DiscreteValues``."""
        get = discrete_state.get_mutable_value
        views = (
            discrete_state,
            get(self._xi_group),
            get(self._s_group),
            get(self._w_group).reshape(self._b, self._n),
            get(self._fhat_group),
            get(self._xi_used_group),
            get(self._tau_group),
        )
        if self._cache_views:
            self._views = views
        if self._kernel is not None:
            self._kernel.bind(*views[1:])
        return views

    def _update_compiled(self, context, discrete_state):
        # The compiled step (afsnc_drake.kernel): the same sample as _update_numpy
        # below, in one C call; its return code says when the slow paths of the
        # divergence check must run here.
        views = self._views
        if views is None or views[0] is not discrete_state:
            views = self._state_views(discrete_state)
        if self._disabled(context):
            return self._hold_zero(context, views)
        code = self._kernel.step(
            context.get_time(),
            self._state_port.Eval(context),
            self._desired_port.Eval(context),
            self._accel(context),
        )
        if code == _kernel.DONE:
            return _SUCCEEDED
        if code == _kernel.DUPLICATE:
            return _DID_NOTHING
        if code == _kernel.CHECK_STATE:
            # ||x||^2 is large or not finite: nothing is done yet. The exact checks
            # decide; then the sample is taken without the state check.
            x_state = self._state_port.Eval(context)
            x = np.concatenate([x_state, self._desired_port.Eval(context), self._accel(context)])
            stop = self._check_sample(context, x_state, float(np.dot(x, x)))
            if stop is not None:
                return stop
            code = self._kernel.step(
                context.get_time(),
                x_state,
                self._desired_port.Eval(context),
                self._accel(context),
                False,
            )
            if code == _kernel.DONE:
                return _SUCCEEDED
        return self._check_torque(context, views[6])

    def _hold_zero(self, context, views):
        """A sample while disabled: zero torque, weights and xi unchanged."""
        internal, tau = views[1], views[6]
        t = context.get_time()
        if internal[1] == t:
            return _DID_NOTHING
        internal[1] = t
        tau[...] = 0.0
        return _SUCCEEDED

    def _check_torque(self, context, tau):
        """The slow path of the torque check (``||tau||^2`` is large or not finite)."""
        found = first_violation(self._zeros_n, self._zeros_n, tau)
        if found is not None:
            return self._stop(context, found)
        return _SUCCEEDED

    def _update_numpy(self, context, discrete_state):
        # The numpy step, the hot path without the compiled one: every array below is
        # preallocated, the state is written through mutable views of ``discrete_state``
        # (which Drake fills with the current state before calling this; the views are
        # kept across updates while ``run_loop`` allows it, see _set_view_cache), and the
        # math is the precomputed matrix forms (SurfaceMap, RbfFeatureMap, TorqueMap) and
        # in-place variants of the functions in surfaces.py, rbf.py and laws.py, tested
        # against the plain functions.
        views = self._views
        if views is None or views[0] is not discrete_state:
            views = self._state_views(discrete_state)
        if self._disabled(context):
            return self._hold_zero(context, views)
        _, internal, s, W, f_hat, xi_used, tau = views
        t = context.get_time()
        if internal[1] == t:
            return _DID_NOTHING
        internal[1] = t
        p = self._p
        x = self._x
        x_state = self._state_port.Eval(context)
        x_desired = self._desired_port.Eval(context)
        x_s, x_d, x_a = self._x_parts  # x = [q, v, qd, vd, ad]
        x_s[...] = x_state
        x_d[...] = x_desired
        x_a[...] = self._accel(context)
        # Divergence check of the measured state, and the input check: ||x||^2 <= the
        # square of the smallest state limit bounds every |q_i|, |v_i| by the limits
        # (and is finite); otherwise (large, infinite or NaN) the exact checks decide.
        xx = np.dot(x, x)
        if not xx <= _STATE_SAFE_SQ:
            stop = self._check_sample(context, x_state, xx)
            if stop is not None:
                return stop
        surface, torque = self._surface_map, self._torque_map
        s_k = torque.s
        np.subtract(x_desired, x_state, out=surface.err)  # [e, edot]
        surface.evaluate(s_k)
        switching_into(s_k, p.switching, p.boundary, torque.sw)
        s[...] = s_k

        if self._network:
            phi = self._features.evaluate(xx)
            f_k = torque.f_hat
            np.dot(phi, W, out=f_k)  # W_k^T phi
            f_hat[...] = f_k
            weight_update_into(
                W, self._features.phi_col, s_k, self._q_period, self._work_row, self._work_bn
            )
        if self._adaptive:
            xi = float(internal[0])
            xi_used[0] = xi
            if not (self._xi_constant and 0.0 <= xi <= p.xi_max):
                internal[0] = xi_update(xi, s_k, p.gamma_xi, p.sigma_xi, p.xi0, p.xi_max, self._T)
        else:
            xi = 0.0
        torque.evaluate(xi, tau)
        # Divergence check of the torque (the sum of squares bounds every |tau_i|).
        if not np.dot(tau, tau) <= _TORQUE_SAFE_SQ:
            return self._check_torque(context, tau)
        return _SUCCEEDED


class SmcController(SlidingModeControllerBase):
    """Sliding-mode control: ``tau = K1 s + K2 sw(s)`` on the linear surface."""

    KIND = "smc"


class NnsmcController(SlidingModeControllerBase):
    """Neural-network SMC: ``tau = f_hat + K1 s + K2 sw(s)`` on the linear surface."""

    KIND = "nnsmc"
    USES_NETWORK = True


class NnsmacController(SlidingModeControllerBase):
    """Neural-network sliding-mode adaptive control:
    ``tau = f_hat + (K1 + xi) s + K2 sw(s)`` on the linear surface."""

    KIND = "nnsmac"
    USES_NETWORK = True
    USES_ADAPTIVE_GAIN = True


class AfsncController(SlidingModeControllerBase):
    """Adaptive fast sliding neural control (the paper's method):
    ``tau = f_hat + (K1 + xi) s + K2 sw(s)`` on the fast surface of eq. (6)."""

    KIND = "afsnc"
    SURFACE = "fast"
    USES_NETWORK = True
    USES_ADAPTIVE_GAIN = True


CONTROLLER_CLASSES = {
    cls.KIND: cls for cls in (SmcController, NnsmcController, NnsmacController, AfsncController)
}


def make_controller(kind, num_joints, params=None, control_period=0.005, step="auto"):
    """Builds the controller of one kind.

    Args:
        kind: ``smc``, ``nnsmc``, ``nnsmac`` or ``afsnc``.
        num_joints: n.
        params: ControllerParams, or None for the kind's defaults.
        control_period: T in seconds.
        step: ``"auto"``, ``"compiled"`` or ``"numpy"`` (see
            :class:`SlidingModeControllerBase`).
    """
    check_kind(kind)
    return CONTROLLER_CLASSES[kind](num_joints, params, control_period, step)
