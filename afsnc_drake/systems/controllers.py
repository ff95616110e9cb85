"""The controllers as Drake LeafSystems, one class per registered kind over its family's
base (THEORY.md sections 4, 9, 10, 12 and 15): the sliding-mode kinds here
(:class:`SlidingModeControllerBase`), the model-based ones in
:mod:`afsnc_drake.systems.model_controllers`, both over
:class:`~afsnc_drake.systems.controller_base.ControllerBase`.

Each controller samples its inputs at ``t_k = k T`` with one periodic discrete update at
offset 0 (Drake's ZeroOrderHold pattern: the update at t = 0 is processed at the start of
the first step, so the plant integrates the torque of the sample taken at t = 0). It
computes the torque from the current weights and gain, then updates them (see
:mod:`afsnc_drake.core.update`). Everything it outputs is discrete state, so no output has
direct feedthrough and the torque is held between samples (a true zero-order hold).

Everything mutable lives in the Context (THEORY.md section 12):

- the gains: one numeric parameter vector (the layout of
  :data:`afsnc_drake.config.params.PARAM_VECTOR_FIELDS`), so two contexts of one diagram can hold
  different gains (:meth:`~ControllerBase.set_params`,
  :meth:`~ControllerBase.get_params`);
- one discrete state group (so that the controller is a difference-equation system, which
  Drake's ``Linearize`` needs): the held torque tau_k (n), the diagnostics of the last
  sample [s_k, f_hat_k, xi_k, ||W_(k+1),:,i||] (3n + 1), and the learned state
  [W_(k+1) (b x n, row-major), xi_(k+1)] for the next sample
  (:meth:`~ControllerBase.get_weights`, ``set_weights``,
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
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from afsnc_drake.config.params import CONTROLLER_KINDS, check_kind, unpack_params
from afsnc_drake.core import kernel as _kernel
from afsnc_drake.core.fast_step import step as _fast_step
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.core.update import control_update
from afsnc_drake.errors import ConfigError
from afsnc_drake.systems.controller_base import (
    STATE_SAFE_SQ,
    SUCCEEDED,
    TORQUE_SAFE_SQ,
    ControllerBase,
)
from afsnc_drake.systems.controller_checks import DEFAULT_DIVERGENCE_LIMITS
from afsnc_drake.systems.controller_state import float_values
from afsnc_drake.systems.model_controllers import ModelBasedControllerBase
from afsnc_drake.systems.template_lookup import quick_module_lookup

#: The scalar types the controllers convert between (``ToAutoDiffXd``; not Symbolic: the
#: sign and clipping of the laws have no symbolic form here).
SCALAR_TYPES = (float, None)
#: The base class of each family of kinds (:data:`afsnc_drake.core.kinds.FAMILIES`).
FAMILY_BASES = {}


class SlidingModeControllerBase(ControllerBase):
    """Shared base of the sliding-mode kinds, SMC, NNSMC, NNSMAC and AFSNC
    (``isinstance(controller, SlidingModeControllerBase)`` holds for all of them): the
    sample of :mod:`afsnc_drake.core.update`, compiled or numpy.

    Subclasses set ``KIND`` (the name), ``SURFACE`` (``"linear"`` or ``"fast"``),
    ``USES_NETWORK`` and ``USES_ADAPTIVE_GAIN``. Everything else is
    :class:`~afsnc_drake.systems.controller_base.ControllerBase`'s.
    """

    SURFACE = "linear"

    def _prepare_law(self, T_scalar, step, nominal_plant):
        if nominal_plant is not None:
            raise ConfigError(
                "nominal_plant",
                f"only the model-based kinds take a nominal model; {self.KIND} has none",
            )
        self._step = _kernel.resolve_step(step) if T_scalar is float else "numpy"
        flags = 0
        if self.SURFACE == "fast":
            flags |= _kernel.FLAG_FAST
        if self.USES_NETWORK:
            flags |= _kernel.FLAG_NETWORK
        if self.USES_ADAPTIVE_GAIN:
            flags |= _kernel.FLAG_ADAPTIVE
        self._flags = flags
        return self._update_compiled if self._step == "compiled" else self._update_numpy

    def _update_compiled(self, context, discrete_state):
        # The compiled step: the whole sample in one C call, on this context's parameter
        # vector and this call's view of the state (the hot path: no helper calls).
        gate, accel = self._enabled_port, self._accel_port
        if gate.HasValue(context) and not gate.Eval(context)[0] >= 0.5:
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
            return SUCCEEDED
        if code == _kernel.CHECK_STATE:
            stop = self._check_state(context, args[1])
            if stop is not None:
                return stop
            code = _kernel.step(self._flags | _kernel.FLAG_NO_STATE_CHECK, self._T, *args)
            if code == _kernel.DONE:
                return SUCCEEDED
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
        x_state, x_desired, accel, stop = self._sample_inputs(context)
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
        tau = float_values(sample.tau)
        if not tau @ tau <= TORQUE_SAFE_SQ:
            return self._check_torque(context, tau)
        return SUCCEEDED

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
        if not x_input @ x_input <= STATE_SAFE_SQ:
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
        if not tau @ tau <= TORQUE_SAFE_SQ:
            return self._check_torque(context, tau.copy())
        return SUCCEEDED


FAMILY_BASES.update(sliding_mode=SlidingModeControllerBase, model_based=ModelBasedControllerBase)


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
    base = FAMILY_BASES[info.family]
    attributes = dict(
        SURFACE=info.surface,
        USES_NETWORK=info.uses_network,
        USES_ADAPTIVE_GAIN=info.uses_adaptive_gain,
        MODEL_LAW=info.model_law,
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
            plant=None,
            model_instance=None,
            converter=None,
            actuation_from_force=None,
            divergence_limits=DEFAULT_DIVERGENCE_LIMITS,
            nominal_plant=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._build(
                T,
                num_joints,
                params,
                control_period,
                step,
                initial_weights,
                plant,
                model_instance,
                actuation_from_force,
                divergence_limits,
                nominal_plant,
            )

        def _construct_copy(self, other, converter=None):
            _construct(self, *other._copy_args(), converter=converter, **other._copy_kwargs())
            self._copy_compensation(other)

        doc = info.summary + "\n\n" + ControllerBase.__doc__.split("\n\n", 1)[1]
        body = dict(attributes, _construct=_construct, _construct_copy=_construct_copy, __doc__=doc)
        # LeafSystem_ comes first in the bases: these must win over its own.
        for method in ("Clone", "__deepcopy__", "__repr__"):
            body[method] = getattr(base, method)
        if _NANOBIND:
            body["DoCalcTimeDerivatives"] = _no_derivatives
        return type(template_name.rstrip("_"), (LeafSystem_[T], base), body)

    return TemplateSystem.define(
        template_name, T_list=[float, _autodiff()], scope=sys.modules[__name__]
    )(instantiate)


def _publish_names(template, name):
    """Gives the instantiations of ``template`` the names and signature a user reads:
    ``AfsncController`` (float) and ``AfsncController_[AutoDiffXd]`` instead of Drake's
    mangled ``AfsncController_𝓣float𝓤``, and the constructor's keyword parameters instead
    of ``(*args, **kwargs)``."""
    import inspect

    for param, suffix in ((float, ""), (_autodiff(), "_[AutoDiffXd]")):
        cls = template[param]
        cls.__name__ = cls.__qualname__ = name + suffix
        sig = inspect.signature(cls._construct)
        hidden = ("self", "converter", "actuation_from_force")
        if get_kind(cls.KIND).family != "model_based":
            hidden += ("nominal_plant",)
        keep = [p for p in sig.parameters.values() if p.name not in hidden]
        cls.__signature__ = sig.replace(parameters=keep)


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
        _publish_names(_template_system, _name)
del _kind, _name, _template_system


def make_controller(
    kind,
    num_joints,
    params=None,
    control_period=0.005,
    step="auto",
    *,
    plant=None,
    model_instance=None,
    divergence_limits=DEFAULT_DIVERGENCE_LIMITS,
    nominal_plant=None,
):
    """Builds the controller of one kind.

    Args:
        kind: a registered kind (:data:`~afsnc_drake.config.params.CONTROLLER_KINDS`).
        num_joints: n.
        params: ControllerParams, or None for the kind's defaults.
        control_period: T in seconds.
        step: ``"auto"``, ``"compiled"`` or ``"numpy"`` (see
            :class:`~afsnc_drake.systems.controller_base.ControllerBase`).
        plant: optionally the finalized MultibodyPlant the controller drives: it then
            also has the ``actuation`` output (u = B^-1 tau).
        model_instance: with ``plant``, the arm's model instance (None: the whole plant).
        divergence_limits: see :class:`~afsnc_drake.systems.controller_base.ControllerBase`.
        nominal_plant: a model-based kind's nominal model, a finalized float
            MultibodyPlant of the arm (None: the file of ``params.nominal_model``); see
            :class:`~afsnc_drake.systems.model_controllers.ModelBasedControllerBase`.
    """
    check_kind(kind)
    extra = {} if nominal_plant is None else {"nominal_plant": nominal_plant}
    return CONTROLLER_CLASSES[kind](
        num_joints,
        params,
        control_period,
        step,
        plant=plant,
        model_instance=model_instance,
        divergence_limits=divergence_limits,
        **extra,
    )
