"""The four controllers as Drake LeafSystems over one shared base (THEORY.md sections 4,
9, 10 and 12).

Each controller samples its inputs at ``t_k = k T`` with one periodic discrete update at
offset 0 (Drake's ZeroOrderHold pattern: the update at t = 0 is processed at the start of
the first step, so the plant integrates the torque of the sample taken at t = 0). It
computes the torque from the current weights and gain, then updates them (see
:mod:`afsnc_drake.core.update`). Everything it outputs is discrete state, so no output has
direct feedthrough and the torque is held between samples (a true zero-order hold).

Everything mutable lives in the Context (THEORY.md section 12):

- the gains: one numeric parameter vector (the layout of
  :data:`afsnc_drake.config.params.PARAM_VECTOR_FIELDS`), so two contexts of one diagram can hold
  different gains (:meth:`~SlidingModeControllerBase.set_params`,
  :meth:`~SlidingModeControllerBase.get_params`);
- one discrete state group (so that the controller is a difference-equation system, which
  Drake's ``Linearize`` needs): the held torque tau_k (n), the diagnostics of the last
  sample [s_k, f_hat_k, xi_k, ||W_(k+1),:,i||] (3n + 1), and the learned state
  [W_(k+1) (b x n, row-major), xi_(k+1)] for the next sample
  (:meth:`~SlidingModeControllerBase.get_weights`, ``set_weights``,
  ``get_adaptive_gain``, ``set_adaptive_gain``).

Ports:
    inputs: ``estimated_state`` [q, v] (2n), ``desired_state`` [qd, vd] (2n),
        ``desired_acceleration`` qd_ddot (n; optional, zero when unconnected, as in
        Drake's InverseDynamicsController), ``enabled`` (1; optional: unconnected or
        >= 0.5 the controller runs, below 0.5 a sample commands zero torque and leaves the
        weights and xi unchanged; the start-up gate and watchdog of THEORY.md section 11
        drive it).
    outputs: ``generalized_force`` tau_k (n); ``sliding_surface`` s_k (n);
        ``nn_estimate`` f_hat_k (n); ``adaptive_gain`` xi_k (1), the gain used in tau_k;
        ``rbf_weights`` W_(k+1) (b n, row-major (b, n)), the weights the next sample uses;
        ``weight_norms`` ||W_(k+1),:,i||_2 (n); ``diagnostics`` [s, f_hat, xi, weight
        norms] (3n + 1) in one vector; ``controller_state``, the whole state (what the
        closed loop reads, through a Demultiplexer:
        :func:`~afsnc_drake.systems.controller_state.split_controller_state`).

The sample has two implementations: the compiled one (C, :mod:`afsnc_drake.core.kernel`), the
default for float controllers when it is installed, and the numpy one
(:func:`afsnc_drake.core.update.control_update`), which scalar-converted controllers
(``ToAutoDiffXd``) run; float controllers on the numpy step run its fused form,
:func:`afsnc_drake.core.fast_step.step`, equal to it bit for bit.
"""

import sys

import numpy as np
from pydrake.systems.framework import (
    BasicVector_,
    DiscreteStateIndex,
    EventStatus,
    LeafSystem_,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from afsnc_drake.config import checks
from afsnc_drake.config.params import (
    CONTROLLER_KINDS,
    SCALAR_PARAM_FIELDS,
    STRUCTURE_FIELDS,
    ControllerParams,
    check_kind,
    default_params,
    pack_params,
    param_slices,
    resolve_params,
    unpack_params,
)
from afsnc_drake.core import kernel as _kernel
from afsnc_drake.core.fast_step import step as _fast_step
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT, first_violation
from afsnc_drake.core.rbf import column_norms, rbf_centers
from afsnc_drake.core.update import control_update
from afsnc_drake.errors import ConfigError
from afsnc_drake.systems.controller_state import (
    divergence_message,
    load_weights_file,
    state_layout,
)
from afsnc_drake.systems.template_lookup import quick_module_lookup

# EventStatus is a value type (Drake copies it): one instance serves all updates.
_SUCCEEDED = EventStatus.Succeeded()
# The torque and state checks' fast path (csrc/step.c) must agree with monitor.py.
assert min(ANGLE_LIMIT, VELOCITY_LIMIT) ** 2 == 1e6 and TORQUE_LIMIT**2 == 1e12
_STATE_SAFE_SQ = 1e6
_TORQUE_SAFE_SQ = 1e12
#: The scalar types the controllers convert between (``ToAutoDiffXd``; not Symbolic: the
#: sign and clipping of the laws have no symbolic form here).
SCALAR_TYPES = (float, None)


def _values(x):
    """The float values of an array of floats or AutoDiffXd."""
    x = np.asarray(x)
    if x.dtype != object:
        return x
    return np.array([v.value() if hasattr(v, "value") else float(v) for v in x.ravel()])


class SlidingModeControllerBase:
    """Shared base of SMC, NNSMC, NNSMAC and AFSNC (each a LeafSystem of its own scalar
    type; ``isinstance(controller, SlidingModeControllerBase)`` holds for all of them).

    Subclasses set ``KIND`` (the name), ``SURFACE`` (``"linear"`` or ``"fast"``),
    ``USES_NETWORK`` and ``USES_ADAPTIVE_GAIN``.

    Constructor args (of each controller class):
        num_joints: n, the number of joints (>= 1).
        params: a :class:`~afsnc_drake.config.params.ControllerParams`; None takes the kind's
            "paper" defaults. They are the default parameters of new contexts.
        control_period: sampling period T in seconds (> 0).
        step: which implementation of the control step runs: ``"auto"`` (the compiled
            one when it is installed and current, else numpy), ``"compiled"`` or
            ``"numpy"`` (see :mod:`afsnc_drake.core.kernel`). Both compute the same values
            (equal to ~1e-15 relative); the compiled one is faster.
    """

    KIND = None
    SURFACE = "linear"
    USES_NETWORK = False
    USES_ADAPTIVE_GAIN = False

    def _build(self, T_scalar, num_joints, params, control_period, step, initial_weights=None):
        n = checks.integer(num_joints, "num_joints", low=1)
        self._n = n
        self._T = checks.period(control_period, "control_period")
        if params is None:
            params = default_params(self.KIND)
        self._path = f"controllers.{self.KIND}"
        p = resolve_params(params, n, self._path, self._T)
        self._p = p
        self._b = b = p.num_centers
        if initial_weights is None and p.initial_weights is not None and self.USES_NETWORK:
            initial_weights = load_weights_file(
                p.initial_weights, b, n, f"{self._path}.initial_weights"
            )
        W0 = np.zeros((b, n)) if initial_weights is None else np.array(initial_weights, float)
        self._W0 = W0
        self._scalar = T_scalar
        self._step_choice = step
        self._step = _kernel.resolve_step(step) if T_scalar is float else "numpy"
        flags = 0
        if self.SURFACE == "fast":
            flags |= _kernel.FLAG_FAST
        if self.USES_NETWORK:
            flags |= _kernel.FLAG_NETWORK
        if self.USES_ADAPTIVE_GAIN:
            flags |= _kernel.FLAG_ADAPTIVE
        self._flags = flags
        self._slices, self._num_params = param_slices(n)
        self._default_vector = pack_params(p, n)

        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_port = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._accel_port = self.DeclareVectorInputPort("desired_acceleration", n)
        self._enabled_port = self.DeclareVectorInputPort("enabled", 1)
        self._param_index = self.DeclareNumericParameter(
            BasicVector_[T_scalar](self._default_vector)
        )

        self._group = self.DeclareDiscreteState(BasicVector_[T_scalar](self._initial_state(p.xi0)))
        # Where each part sits in the state vector.
        self._layout = layout = state_layout(n, b)
        for name in ("generalized_force", "sliding_surface", "nn_estimate", "adaptive_gain"):
            self._declare_slice_port(name, layout[name])
        self._declare_slice_port("rbf_weights", layout["rbf_weights"])
        self._declare_slice_port("weight_norms", layout["weight_norms"])
        self._declare_slice_port("diagnostics", layout["diagnostics"])
        self.DeclareStateOutputPort("controller_state", self._group)
        update = self._update_compiled if self._step == "compiled" else self._update_numpy
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, update)
        self.set_name(self.KIND)

    def _declare_slice_port(self, name, where):
        start, stop = where.start, where.stop
        group = self._group

        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(group).CopyToVector()[start:stop])

        ticket = self.discrete_state_ticket(DiscreteStateIndex(int(group)))
        self.DeclareVectorOutputPort(name, stop - start, calc, prerequisites_of_calc={ticket})

    def _initial_state(self, xi0):
        """The state where a run starts: zero torque and diagnostics but xi and the
        weight norms, the initial weights and xi0 (adaptive kinds)."""
        n, W0 = self._n, self._W0
        xi = xi0 if self.USES_ADAPTIVE_GAIN else 0.0
        return np.concatenate([np.zeros(3 * n), [xi], column_norms(W0), W0.ravel(), [xi]])

    def _copy_args(self):
        """The constructor arguments that rebuild this controller (scalar conversion)."""
        return (self._n, self._p_as_params(), self._T, self._step_choice, self._W0)

    def _p_as_params(self):
        return self.get_params(None)

    # --- accessors --------------------------------------------------------------
    @property
    def num_joints(self):
        """Number of joints n."""
        return self._n

    @property
    def num_centers(self):
        """Number of RBF nodes b (fixed when the controller is built)."""
        return self._b

    @property
    def control_period(self):
        """Control period T (s)."""
        return self._T

    @property
    def params(self):
        """The default parameters (those of new contexts), resolved: gains broadcast to
        n joints. A context's own are :meth:`get_params`."""
        return self._p

    @property
    def step(self):
        """The control step that runs: ``"compiled"`` or ``"numpy"``."""
        return self._step

    @property
    def centers(self):
        """The (b, 5n) array of RBF centres of the default parameters."""
        return rbf_centers(self._b, self._p.c_span, 5 * self._n)

    def param_slice(self, name):
        """Where the field ``name`` sits in the parameter vector (a slice for per-joint
        fields, an int for the others): for reading or seeding single entries, e.g. an
        AutoDiffXd derivative of K1.

        Args:
            name: a field of :data:`~afsnc_drake.config.params.PARAM_VECTOR_FIELDS`.
        """
        if name not in self._slices:
            raise ConfigError("name", f"not a field of the parameter vector: {name!r}")
        return self._slices[name]

    @property
    def param_index(self):
        """The index of the controller's numeric parameter in its context."""
        return self._param_index

    def _my_context(self, context):
        try:
            self.ValidateContext(context)
            return context
        except (RuntimeError, ValueError):
            return self.GetMyContextFromRoot(context)

    # --- parameters in the Context (THEORY.md section 12) ------------------------------
    def set_params(self, params, context=None):
        """Sets the gains of ``context`` (the controller's own or the root context of a
        diagram that contains it).

        Drake fixes a system's default parameters when it is built (they are the
        ``params`` given to the constructor); a context's parameters can change at any
        time, so two contexts of one diagram can hold different gains. The fields that
        shape the controller (``num_centers``, ``delay_compensation``,
        ``initial_weights``) must stay as built. The state (weights, xi) is not touched:
        ``reset_learned_state`` gives xi the context's ``xi0`` and W the initial weights.

        Args:
            params: a :class:`~afsnc_drake.config.params.ControllerParams`.
            context: the context to change (required).

        Returns:
            The resolved parameters.

        Raises:
            ConfigError: bad parameters, a structure field that differs, or no context.
        """
        if context is None:
            raise ConfigError(
                "context",
                "set_params needs the context whose gains change: Drake fixes a system's "
                "default parameters when it is built (build a new controller for other "
                "defaults)",
            )
        p = resolve_params(params, self._n, self._path, self._T)
        for field in STRUCTURE_FIELDS:
            old, new = getattr(self._p, field), getattr(p, field)
            if old != new:
                raise ConfigError(
                    f"{self._path}.{field}",
                    f"cannot change on a built controller ({old!r} -> {new!r}): build a new one",
                )
        ctx = self._my_context(context)
        ctx.get_mutable_numeric_parameter(self._param_index).SetFromVector(pack_params(p, self._n))
        return p

    def get_params(self, context):
        """The gains of ``context`` (None: the defaults), as a
        :class:`~afsnc_drake.config.params.ControllerParams` with per-joint arrays (the values of
        AutoDiffXd entries).

        Args:
            context: the controller's context, a root context containing it, or None.
        """
        if context is None:
            vec = self._default_vector
        else:
            vec = _values(
                self._my_context(context).get_numeric_parameter(self._param_index).CopyToVector()
            )
        g = unpack_params(vec, self._n)
        fields = {f: getattr(g, f) for f in g.__dataclass_fields__}
        fields.update({f: getattr(self._p, f) for f in STRUCTURE_FIELDS})
        for name in SCALAR_PARAM_FIELDS:
            fields[name] = float(fields[name])
        for name in ("torque_limit", "w_max"):
            if fields[name] is not None:
                fields[name] = np.array(fields[name], dtype=float)
        return ControllerParams(**fields)

    # --- learned state ------------------------------------------------------------------
    def _state(self, context):
        return _values(self._my_context(context).get_discrete_state(self._group).CopyToVector())

    def get_weights(self, context):
        """The weights W the next sample uses, a (b, n) copy.

        Args:
            context: the controller's context or a root context containing it.
        """
        return self._state(context)[self._layout["rbf_weights"]].reshape(self._b, self._n)

    def set_weights(self, context, W):
        """Sets the weights W the next sample uses (a warm start).

        Args:
            context: the controller's context or a root context containing it.
            W: a (b, n) array of finite values.
        """
        W = np.asarray(W, dtype=float)
        if W.shape != (self._b, self._n) or not np.all(np.isfinite(W)):
            raise ConfigError(
                "W", f"must be a finite ({self._b}, {self._n}) array, got shape {W.shape}"
            )
        state = self._state(context).copy()
        state[self._layout["rbf_weights"]] = W.ravel()
        self._my_context(context).SetDiscreteState(int(self._group), state)

    def get_adaptive_gain(self, context):
        """The adaptive gain xi the next sample uses.

        Args:
            context: the controller's context or a root context containing it.
        """
        return float(self._state(context)[self._layout["xi"]])

    def set_adaptive_gain(self, context, xi):
        """Sets the adaptive gain xi the next sample uses (adaptive kinds only).

        Args:
            context: the controller's context or a root context containing it.
            xi: a value in [0, xi_max] of the context's parameters.
        """
        if not self.USES_ADAPTIVE_GAIN:
            raise ConfigError("xi", f"{self.KIND} has no adaptive gain")
        xi_max = self.get_params(context).xi_max
        if not (np.isfinite(xi) and 0.0 <= xi <= xi_max):
            raise ConfigError("xi", f"must be in [0, xi_max = {xi_max:g}], got {xi!r}")
        state = self._state(context).copy()
        state[self._layout["xi"]] = float(xi)
        self._my_context(context).SetDiscreteState(int(self._group), state)

    def reset_learned_state(self, context):
        """Puts the state of ``context`` where a run starts: zero torque, the initial
        weights (zeros, or the ``initial_weights`` the controller was built with) and
        xi = the context's ``xi0`` (adaptive kinds).

        Args:
            context: the controller's context or a root context containing it.
        """
        xi0 = self.get_params(context).xi0
        self._my_context(context).SetDiscreteState(int(self._group), self._initial_state(xi0))

    # --- the sample ---------------------------------------------------------------------
    def _accel(self, context):
        """desired_acceleration, or None (zero) when the port is not connected."""
        port = self._accel_port
        return port.Eval(context) if port.HasValue(context) else None

    def _disabled(self, context):
        """True when the ``enabled`` input is connected and below 0.5."""
        port = self._enabled_port
        return port.HasValue(context) and port.Eval(context)[0] < 0.5

    def _hold_zero(self, discrete_state):
        """A sample while disabled: zero torque, weights and xi unchanged."""
        state = discrete_state.get_vector(int(self._group)).CopyToVector()
        state[: self._n] = 0.0
        discrete_state.set_value(int(self._group), state)
        return _SUCCEEDED

    def _stop(self, context, found):
        """The status that ends the run for the divergence ``found`` = (joint, message)."""
        return EventStatus.ReachedTermination(self, divergence_message(*found))

    def _check_state(self, context, x_state):
        """The exact state check (the fast path found ||x||^2 large or not finite).

        Finite values beyond the divergence limits end the run; a non-finite input raises
        ConfigError naming the port (``run_loop`` turns a non-finite plant state into
        SimulationDiverged).

        Returns:
            None to go on, or the EventStatus that ends the run.
        """
        n = self._n
        for port in (self._state_port, self._desired_port, self._accel_port):
            if port.HasValue(context):
                value = _values(port.Eval(context))
                if not np.all(np.isfinite(value)):
                    bad = int(np.flatnonzero(~np.isfinite(value))[0])
                    raise ConfigError(
                        port.get_name(),
                        f"input is not finite at t = {context.get_time():.6g} s "
                        f"(element {bad}: {value[bad]})",
                    )
        found = first_violation(x_state[:n], x_state[n:], np.zeros(n))
        return None if found is None else self._stop(context, found)

    def _check_torque(self, context, tau):
        """The exact torque check (the fast path found ||tau||^2 large or not finite)."""
        found = first_violation(np.zeros(self._n), np.zeros(self._n), tau)
        return _SUCCEEDED if found is None else self._stop(context, found)

    def _update_compiled(self, context, discrete_state):
        # The compiled step: the whole sample in one C call, on this context's parameter
        # vector and this call's view of the state (the hot path: no helper calls).
        gate, accel = self._enabled_port, self._accel_port
        if gate.HasValue(context) and gate.Eval(context)[0] < 0.5:
            return self._hold_zero(discrete_state)
        args = (
            context.get_numeric_parameter(self._param_index).value(),
            self._state_port.Eval(context),
            self._desired_port.Eval(context),
            accel.Eval(context) if accel.HasValue(context) else None,
            discrete_state.get_mutable_value(self._group),
        )
        code = _kernel.step(self._flags, self._T, *args)
        if code == _kernel.DONE:
            return _SUCCEEDED
        if code == _kernel.CHECK_STATE:
            stop = self._check_state(context, args[1])
            if stop is not None:
                return stop
            code = _kernel.step(self._flags | _kernel.FLAG_NO_STATE_CHECK, self._T, *args)
            if code == _kernel.DONE:
                return _SUCCEEDED
        return self._check_torque(context, args[4][: self._n])

    def _update_numpy(self, context, discrete_state):
        # The numpy step. Float controllers run the fused form of the plain functions
        # (core/fast_step.py, equal to them bit for bit), in place on the state group as
        # the compiled step; AutoDiffXd ones run the plain functions themselves.
        if self._scalar is float:
            return self._update_numpy_float(context, discrete_state)
        if self._disabled(context):
            return self._hold_zero(discrete_state)
        n = self._n
        x_state = self._state_port.Eval(context)
        x_desired = self._desired_port.Eval(context)
        accel = self._accel(context)
        if accel is None:
            accel = np.zeros(n)
        values = np.concatenate([_values(x_state), _values(x_desired), _values(accel)])
        if not values @ values <= _STATE_SAFE_SQ:
            stop = self._check_state(context, _values(x_state))
            if stop is not None:
                return stop
        gains = unpack_params(context.get_numeric_parameter(self._param_index).CopyToVector(), n)
        state = discrete_state.get_vector(int(self._group)).CopyToVector()
        learned = state[self._layout["learned"]]
        sample = control_update(
            gains,
            x_state,
            x_desired,
            accel,
            np.asarray(learned[:-1]).reshape(self._b, n),
            learned[-1],
            self._T,
            fast=self.SURFACE == "fast",
            network=self.USES_NETWORK,
            adaptive=self.USES_ADAPTIVE_GAIN,
        )
        discrete_state.set_value(
            int(self._group),
            np.concatenate(
                [
                    sample.tau,
                    sample.s,
                    sample.f_hat,
                    [sample.xi_used],
                    sample.w_norm,
                    np.asarray(sample.W).ravel(),
                    [sample.xi],
                ]
            ),
        )
        tau = _values(sample.tau)
        if not tau @ tau <= _TORQUE_SAFE_SQ:
            return self._check_torque(context, tau)
        return _SUCCEEDED

    def _update_numpy_float(self, context, discrete_state):
        # The numpy step of a float controller: the same checks as above, the sample by
        # fast_step.step on this context's parameter vector and this call's view of the
        # state group (nothing kept across calls).
        gate, accel = self._enabled_port, self._accel_port
        if gate.HasValue(context) and gate.Eval(context)[0] < 0.5:
            return self._hold_zero(discrete_state)
        x_state = self._state_port.Eval(context)
        x_input = np.concatenate(
            (
                x_state,
                self._desired_port.Eval(context),
                accel.Eval(context) if accel.HasValue(context) else np.zeros(self._n),
            )
        )
        if not x_input @ x_input <= _STATE_SAFE_SQ:
            stop = self._check_state(context, x_state)
            if stop is not None:
                return stop
        state = discrete_state.get_mutable_value(self._group)
        _fast_step(
            self._T,
            context.get_numeric_parameter(self._param_index).value(),
            x_input,
            state,
            fast=self.SURFACE == "fast",
            network=self.USES_NETWORK,
            adaptive=self.USES_ADAPTIVE_GAIN,
        )
        tau = state[: self._n]
        if not tau @ tau <= _TORQUE_SAFE_SQ:
            return self._check_torque(context, tau.copy())
        return _SUCCEEDED


def _no_derivatives(self, context, derivatives):
    """No continuous state: nothing to compute (see ``_NANOBIND``)."""


#: pydrake on drake >= 1.55 binds with nanobind, whose trampoline for a Python system's
#: DoCalcTimeDerivatives throws and catches a C++ exception when the class does not
#: define it: three times per integrator step (the derivative evaluations), which cost
#: more than a whole controller sample (profiled, docs/PERFORMANCE.md). The controllers
#: define it there; with pybind11 (drake 1.51) defining it would cost a Python call each.
_NANOBIND = type(LeafSystem_[float]).__module__ == "nanobind"


def _template(kind, template_name):
    """The TemplateSystem of one registered kind: its law pieces and the first line of its
    docstring come from the kind's registry entry (:mod:`afsnc_drake.core.kinds`)."""
    info = get_kind(kind)
    attributes = dict(
        SURFACE=info.surface,
        USES_NETWORK=info.uses_network,
        USES_ADAPTIVE_GAIN=info.uses_adaptive_gain,
        KIND=kind,
    )

    def instantiate(T):
        def _construct(
            self,
            num_joints,
            params=None,
            control_period=0.005,
            step="auto",
            initial_weights=None,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._build(T, num_joints, params, control_period, step, initial_weights)

        def _construct_copy(self, other, converter=None):
            _construct(self, *other._copy_args(), converter=converter)

        doc = info.summary + "\n\n" + SlidingModeControllerBase.__doc__.split("\n\n", 1)[1]
        body = dict(attributes, _construct=_construct, _construct_copy=_construct_copy, __doc__=doc)
        if _NANOBIND:
            body["DoCalcTimeDerivatives"] = _no_derivatives
        return type(template_name.rstrip("_"), (LeafSystem_[T], SlidingModeControllerBase), body)

    return TemplateSystem.define(
        template_name, T_list=[float, _autodiff()], scope=sys.modules[__name__]
    )(instantiate)


def _autodiff():
    from pydrake.autodiffutils import AutoDiffXd

    return AutoDiffXd


#: The controller template of each registered kind (``AfsncController_``;
#: ``AfsncController_[AutoDiffXd]`` is the AutoDiffXd system), also a module attribute
#: named ``<class_name>_`` after the kind's registry entry.
CONTROLLER_TEMPLATES = {}
#: The float controller class of each kind (``AfsncController``, ``SmcController``, ...),
#: also a module attribute named after the kind's ``class_name``.
CONTROLLER_CLASSES = {}
with quick_module_lookup():
    for _kind in CONTROLLER_KINDS:
        _name = get_kind(_kind).class_name
        _template_system = _template(_kind, _name + "_")
        CONTROLLER_TEMPLATES[_kind] = globals()[_name + "_"] = _template_system
        CONTROLLER_CLASSES[_kind] = globals()[_name] = _template_system[None]
        # Both scalar types instantiated here (Drake instantiates on first use), while the
        # module lookup is quick.
        _template_system[_autodiff()]
del _kind, _name, _template_system


def make_controller(kind, num_joints, params=None, control_period=0.005, step="auto"):
    """Builds the controller of one kind.

    Args:
        kind: a registered kind (:data:`~afsnc_drake.config.params.CONTROLLER_KINDS`).
        num_joints: n.
        params: ControllerParams, or None for the kind's defaults.
        control_period: T in seconds.
        step: ``"auto"``, ``"compiled"`` or ``"numpy"`` (see
            :class:`SlidingModeControllerBase`).
    """
    check_kind(kind)
    return CONTROLLER_CLASSES[kind](num_joints, params, control_period, step)
