"""The base every controller kind shares (THEORY.md sections 4, 9, 10, 12 and 15): its
ports, its gains and state in the Context, its divergence checks and its copies. What a
sample computes is its family's (:mod:`afsnc_drake.systems.controllers` for the
sliding-mode kinds, :mod:`afsnc_drake.systems.model_controllers` for the model-based
ones); :mod:`afsnc_drake.systems.controllers` makes one class per registered kind.
"""

import numpy as np
from pydrake.systems.framework import (
    BasicVector_,
    DiscreteStateIndex,
    EventStatus,
)

from afsnc_drake.config import checks
from afsnc_drake.config.params import (
    default_params,
    pack_params,
    param_slices,
    resolve_params,
)
from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT, first_violation
from afsnc_drake.core.rbf import column_norms
from afsnc_drake.errors import ConfigError
from afsnc_drake.systems.controller_checks import (
    DEFAULT_DIVERGENCE_LIMITS,
    check_divergence_limits,
    check_weights,
    force_to_actuation,
)
from afsnc_drake.systems.controller_context import ControllerContextApi
from afsnc_drake.systems.controller_state import (
    divergence_message,
    float_values,
    load_weights_file,
    state_layout,
)

#: EventStatus is a value type (Drake copies it): one instance serves all updates.
SUCCEEDED = EventStatus.Succeeded()
# The torque and state checks' fast path (csrc/step.c) must agree with monitor.py.
assert min(ANGLE_LIMIT, VELOCITY_LIMIT) ** 2 == 1e6 and TORQUE_LIMIT**2 == 1e12
#: ||[x, xd, qd_ddot]||^2 within this bounds every entry by the state limits.
STATE_SAFE_SQ = 1e6
#: ||tau||^2 within this bounds every entry by the torque limit.
TORQUE_SAFE_SQ = 1e12


def public_name(cls):
    """The name users write: ``AfsncController`` or ``AfsncController_[AutoDiffXd]``."""
    return cls.__name__


class ControllerBase(ControllerContextApi):
    """Shared base of every controller kind (each a LeafSystem of its own scalar type;
    ``isinstance(controller, ControllerBase)`` holds for all of them): the ports, the
    parameters and state in the Context, the checks and the copies. A family's base
    (:class:`~afsnc_drake.systems.controllers.SlidingModeControllerBase`,
    :class:`~afsnc_drake.systems.model_controllers.ModelBasedControllerBase`) adds its
    sample through :meth:`_prepare_law`.

    Subclasses set ``KIND`` (the name) and ``USES_NETWORK`` / ``USES_ADAPTIVE_GAIN``.

    Ports (Drake's names, as InverseDynamicsController):
        inputs: ``estimated_state`` [q, v] (2n); ``desired_state`` [qd, vd] (2n);
            ``desired_acceleration`` (n, optional: zero when unconnected); ``enabled`` (1,
            optional: unconnected or >= 0.5 runs; below 0.5 or NaN a sample commands zero
            torque and keeps W and xi).
        outputs: ``generalized_force`` tau_k (n, held over [t_k, t_(k+1)), no direct
            feedthrough); ``actuation`` u = B^-1 tau_k (n; only with ``plant=``: wire this
            one into the plant's actuation input); ``sliding_surface`` (n);
            ``nn_estimate`` (n); ``adaptive_gain`` (1); ``rbf_weights`` (b n);
            ``weight_norms`` (n); ``diagnostics`` (3n + 1); ``controller_state`` (all).

    Timing (THEORY.md section 12): the sample at t_k = k T is a periodic discrete update at
    offset 0, so the plant integrates tau_k over [t_k, t_(k+1)). A logger of
    ``generalized_force`` sampled at t_k (``LogVectorOutput(..., publish_period=T)``)
    records the value held *before* the update at t_k, i.e. tau_(k-1) (row k of the log is
    the torque computed at t_(k-1)); shift it by one row, or log at the end as ``run_loop``
    does. To model one sample of actuation delay use a ZeroOrderHold(T) (or this
    controller's own hold): Drake's ``DiscreteTimeDelay(T, 1, n)`` between the controller
    and the plant gives *two* samples of delay, since the controller's output is already
    held for one.

    Constructor args (of each controller class, all keywords after ``num_joints``):
        num_joints: n, the number of joints (>= 1).
        params: a :class:`~afsnc_drake.config.params.ControllerParams`; None takes the kind's
            "paper" defaults. They are the default parameters of new contexts (see
            :meth:`set_default_params`).
        control_period: sampling period T in seconds (> 0).
        step: which implementation of the control step runs: ``"auto"`` (the compiled
            one when it is installed and current, else numpy), ``"compiled"`` or
            ``"numpy"`` (see :mod:`afsnc_drake.core.kernel`). Both compute the same values
            (equal to ~1e-15 relative); the compiled one is faster.
        initial_weights: the (b, n) finite weights W of new contexts (None: the file of
            ``params.initial_weights``, else zeros).
        plant: optionally the finalized MultibodyPlant the controller drives; it then also
            has the ``actuation`` output.
        model_instance: with ``plant``, the arm's model instance (None: the whole plant).
        divergence_limits: (|q| rad, |v| rad/s, |tau| N m) beyond which a sample ends the
            simulation (``EventStatus.ReachedTermination``: ``AdvanceTo`` returns early and
            ``status.message()`` says why); default (1e3, 1e3, 1e6); each entry None (off)
            or >= its default; None turns all three off.

    Copies: ``Clone()`` and ``copy.deepcopy`` return a new controller of the same class
    with the same constructor arguments, current default parameters and name (no context
    is copied: contexts of the original do not fit the copy). ``ToAutoDiffXd()`` returns
    the AutoDiffXd controller with the same.
    """

    KIND = None
    USES_NETWORK = False
    USES_ADAPTIVE_GAIN = False

    def _build(
        self,
        T_scalar,
        num_joints,
        params,
        control_period,
        step,
        initial_weights=None,
        plant=None,
        model_instance=None,
        actuation_from_force=None,
        divergence_limits=DEFAULT_DIVERGENCE_LIMITS,
        nominal_plant=None,
    ):
        n = checks.integer(num_joints, "num_joints", low=1)
        self._n = n
        self._limits = check_divergence_limits(divergence_limits)
        if actuation_from_force is None and plant is not None:
            actuation_from_force = force_to_actuation(plant, model_instance, n)
        elif plant is None and model_instance is not None:
            raise ConfigError("model_instance", "needs plant= (the MultibodyPlant it belongs to)")
        self._u_from_tau = actuation_from_force
        # Set by systems.delay.add_delay_compensator, which does delay_compensation.
        self._delay_compensator = None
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
        W0 = np.zeros((b, n)) if initial_weights is None else check_weights(initial_weights, b, n)
        self._W0 = W0
        self._scalar = T_scalar
        self._step_choice = step
        # The family's law: which step runs, what it needs (sets self._step).
        update = self._prepare_law(T_scalar, step, nominal_plant)
        self._slices, self._num_params = param_slices(n)
        self._default_vector = pack_params(p, n)

        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_port = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._accel_port = self.DeclareVectorInputPort("desired_acceleration", n)
        self._enabled_port = self.DeclareVectorInputPort("enabled", 1)
        self._param_index = self.DeclareNumericParameter(
            BasicVector_[T_scalar](self._default_vector)
        )
        # Drake copies the model vector when it is declared and pydrake 1.51 lets a Python
        # system override neither SetDefaultParameters nor SetRandomParameters, so the
        # defaults of set_default_params reach a context through this flag: 1 in every
        # context Drake defaults (SetDefaultContext, SetRandomContext, new contexts), 0
        # once set_params wrote the gains; an initialization event puts the current
        # defaults into a context still holding the model vector with the flag at 1.
        self._model_vector = self._default_vector.copy()
        self._model_state = self._initial_state(p.xi0)
        self._defaults_changed = False
        self._pending_index = self.DeclareNumericParameter(BasicVector_[T_scalar]([1.0]))
        self.DeclareInitializationPublishEvent(self._apply_default_params)

        self._group = self.DeclareDiscreteState(BasicVector_[T_scalar](self._initial_state(p.xi0)))
        # Where each part sits in the state vector.
        self._layout = layout = state_layout(n, b)
        for name in ("generalized_force", "sliding_surface", "nn_estimate", "adaptive_gain"):
            self._declare_slice_port(name, layout[name])
        self._declare_slice_port("rbf_weights", layout["rbf_weights"])
        self._declare_slice_port("weight_norms", layout["weight_norms"])
        self._declare_slice_port("diagnostics", layout["diagnostics"])
        self.DeclareStateOutputPort("controller_state", self._group)
        if self._u_from_tau is not None:
            self._declare_actuation_port()
        self.DeclarePeriodicDiscreteUpdateEvent(self._T, 0.0, update)
        # No name of its own: as for Drake's systems, DiagramBuilder.AddSystem gives an
        # unnamed system a unique one, so two controllers of one kind build; the library's
        # diagrams name theirs (AddNamedSystem(kind, ...): GetSubsystemByName("afsnc")).

    def _prepare_law(self, T_scalar, step, nominal_plant):
        """The family's part of the constructor: sets ``self._step`` and returns the
        periodic update (``update(context, discrete_state) -> EventStatus``)."""
        raise NotImplementedError

    def _law_kwargs(self):
        """The family's constructor keywords that a copy keeps (e.g. the nominal model)."""
        return {}

    def _declare_slice_port(self, name, where):
        start, stop = where.start, where.stop
        group = self._group

        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(group).CopyToVector()[start:stop])

        ticket = self.discrete_state_ticket(DiscreteStateIndex(int(group)))
        self.DeclareVectorOutputPort(name, stop - start, calc, prerequisites_of_calc={ticket})

    def _declare_actuation_port(self):
        """The ``actuation`` output: u = B^-1 tau_k for the plant's actuation input (of
        the model instance), as InverseDynamicsController's ``actuation`` port."""
        n, group, M = self._n, self._group, self._u_from_tau

        def calc(context, output):
            tau = context.get_discrete_state(group).CopyToVector()[:n]
            output.SetFromVector(M @ tau)

        ticket = self.discrete_state_ticket(DiscreteStateIndex(int(group)))
        self.DeclareVectorOutputPort("actuation", n, calc, prerequisites_of_calc={ticket})

    @property
    def actuation_from_force(self):
        """The (n, n) matrix B^-1 of the ``actuation`` output (u = B^-1 tau), or None for a
        controller built without ``plant=``."""
        return None if self._u_from_tau is None else self._u_from_tau.copy()

    def _initial_state(self, xi0):
        """The state where a run starts: zero torque and diagnostics but xi and the
        weight norms, the initial weights and xi0 (adaptive kinds)."""
        n, W0 = self._n, self._W0
        xi = xi0 if self.USES_ADAPTIVE_GAIN else 0.0
        return np.concatenate([np.zeros(3 * n), [xi], column_norms(W0), W0.ravel(), [xi]])

    def _holds_model_defaults(self, context):
        """True when ``context`` (the controller's) holds Drake's model parameters, not
        written by ``set_params`` since it was defaulted, while ``set_default_params``
        changed the defaults."""
        if not self._defaults_changed:
            return False
        if (
            float_values(context.get_numeric_parameter(self._pending_index).CopyToVector())[0]
            != 1.0
        ):
            return False
        vec = float_values(context.get_numeric_parameter(self._param_index).CopyToVector())
        return bool(np.array_equal(vec, self._model_vector))

    def _apply_default_params(self, context):
        """The initialization event: a context that Drake defaulted gets the defaults of
        :meth:`set_default_params` (and, if its state is still the model state, the
        initial state of those defaults: their ``xi0``). It also refuses a
        ``delay_compensation`` that no compensator does."""
        if self._p.delay_compensation and self._delay_compensator is None:
            raise ConfigError(
                f"{self._path}.delay_compensation",
                f"is {self._p.delay_compensation} but this controller has no delay "
                "compensator: call afsnc_drake.systems.delay.add_delay_compensator(builder, "
                "controller, delay, plant_model=...) after connecting its inputs, or use 0",
            )
        if self._holds_model_defaults(context):
            context.get_mutable_numeric_parameter(self._param_index).SetFromVector(
                self._default_vector
            )
            context.get_mutable_numeric_parameter(self._pending_index).SetFromVector([0.0])
            group = int(self._group)
            state = float_values(context.get_discrete_state(group).CopyToVector())
            if np.array_equal(state, self._model_state):
                context.SetDiscreteState(group, self._initial_state(self._p.xi0))
        return SUCCEEDED

    def _copy_args(self):
        """The constructor arguments that rebuild this controller (scalar conversion)."""
        return (self._n, self._p_as_params(), self._T, self._step_choice, self._W0)

    def _copy_kwargs(self):
        """The keyword arguments that rebuild this controller (its actuation matrix, not
        the plant: a converted diagram holds a converted plant)."""
        return {
            "actuation_from_force": self._u_from_tau,
            "divergence_limits": self._limits,
            **self._law_kwargs(),
        }

    @property
    def divergence_limits(self):
        """(|q| rad, |v| rad/s, |tau| N m): the limits beyond which a sample ends the run
        (inf: that limit is off)."""
        return self._limits

    def _copy_compensation(self, other):
        self._delay_compensator = other._delay_compensator

    def _p_as_params(self):
        return self.get_params(None)

    def __repr__(self):
        name = self.get_name()
        extra = ", plant=..." if self._u_from_tau is not None else ""
        return (
            f"{public_name(type(self))}(num_joints={self._n}, control_period={self._T:g}, "
            f"step={self._step!r}{extra}, name={name!r})"
        )

    def Clone(self):
        """A new controller of this class with the same constructor arguments, current
        default parameters (:meth:`set_default_params`), delay-compensation mark and name.
        Contexts are not copied (those of this controller do not fit the copy)."""
        copy = type(self)(*self._copy_args(), **self._copy_kwargs())
        copy._copy_compensation(self)
        copy.set_name(self.get_name())
        return copy

    def __deepcopy__(self, memo):
        """``copy.deepcopy``: the same as :meth:`Clone`."""
        return self.Clone()

    # --- the sample ---------------------------------------------------------------------
    def _accel(self, context):
        """desired_acceleration, or None (zero) when the port is not connected."""
        port = self._accel_port
        return port.Eval(context) if port.HasValue(context) else None

    def _sample_inputs(self, context):
        """The sample's inputs ``(x_state, x_desired, accel, stop)`` in the controller's
        scalar type (``accel`` zeros when its port is not connected); ``stop`` is the status
        that ends the run when the state is beyond the divergence limits, else None. The
        fast path: one sum of squares of the inputs; the exact check only beyond it."""
        x_state = self._state_port.Eval(context)
        x_desired = self._desired_port.Eval(context)
        accel = self._accel(context)
        if accel is None:
            accel = np.zeros(self._n)
        values = np.concatenate(
            [float_values(x_state), float_values(x_desired), float_values(accel)]
        )
        stop = None
        if not values @ values <= STATE_SAFE_SQ:
            stop = self._check_state(context, float_values(x_state))
        return x_state, x_desired, accel, stop

    def _disabled(self, context):
        """True when the ``enabled`` input is connected and below 0.5 (or NaN)."""
        port = self._enabled_port
        return port.HasValue(context) and not port.Eval(context)[0] >= 0.5

    def _hold_zero(self, discrete_state):
        """A sample while disabled: zero torque, weights and xi unchanged."""
        state = discrete_state.get_vector(int(self._group)).CopyToVector()
        state[: self._n] = 0.0
        discrete_state.set_value(int(self._group), state)
        return SUCCEEDED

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
                value = float_values(port.Eval(context))
                if not np.all(np.isfinite(value)):
                    bad = int(np.flatnonzero(~np.isfinite(value))[0])
                    raise ConfigError(
                        port.get_name(),
                        f"input is not finite at t = {context.get_time():.6g} s "
                        f"(element {bad}: {value[bad]})",
                    )
        found = first_violation(x_state[:n], x_state[n:], np.zeros(n), *self._limits)
        return None if found is None else self._stop(context, found)

    def _check_torque(self, context, tau):
        """The exact torque check (the fast path found ||tau||^2 large or not finite)."""
        found = first_violation(np.zeros(self._n), np.zeros(self._n), tau, *self._limits)
        return SUCCEEDED if found is None else self._stop(context, found)
