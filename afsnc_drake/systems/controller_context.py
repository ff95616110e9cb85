"""What a controller offers a Drake user besides its ports: its accessors, its gains in a
Context (``set_params``, ``get_params``, ``set_default_params``) and its learned state
(``get_weights``, ``set_weights``, ``get_adaptive_gain``, ``set_adaptive_gain``,
``reset_learned_state``); THEORY.md section 12. A mixin of
:class:`~afsnc_drake.systems.controllers.SlidingModeControllerBase`, which holds the
attributes these read (``_n``, ``_b``, ``_T``, ``_p``, ``_group``, ``_param_index``, ...).
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt
from pydrake.systems.framework import DiscreteStateIndex

from afsnc_drake.config.params import (
    SCALAR_PARAM_FIELDS,
    STRUCTURE_FIELDS,
    ControllerParams,
    ResolvedParams,
    pack_params,
    resolve_params,
    unpack_params,
)
from afsnc_drake.core.rbf import rbf_centers
from afsnc_drake.errors import ConfigError
from afsnc_drake.systems.controller_state import float_values

#: A context of a float or an AutoDiffXd controller, or a root context containing it (Any:
#: pydrake's stubs name the AutoDiffXd Context only by a mangled class name, and the
#: float Context alone would refuse the AutoDiffXd controllers' contexts).
AnyContext = typing.Any


class ControllerContextApi:
    """The accessors and the Context API of the controllers (see the module docstring)."""

    if typing.TYPE_CHECKING:
        # What the host class gives (ControllerBase._build, the family's _prepare_law, its
        # LeafSystem): declared for mypy only, nothing of it exists at run time here.
        KIND: typing.Optional[str]
        USES_ADAPTIVE_GAIN: bool
        _n: int
        _b: int
        _T: float
        _p: ResolvedParams
        _path: str
        _step: str
        _slices: dict[str, typing.Union[slice, int]]
        _layout: dict[str, typing.Union[slice, int]]
        _param_index: int
        _pending_index: int
        _group: DiscreteStateIndex
        _default_vector: npt.NDArray[np.float64]
        _defaults_changed: bool

        def ValidateContext(self, context: AnyContext) -> None: ...
        def GetMyContextFromRoot(self, root_context: AnyContext) -> AnyContext: ...
        def _holds_model_defaults(self, context: AnyContext) -> bool: ...
        def _initial_state(self, xi0: float) -> npt.NDArray[np.float64]: ...

    # --- accessors --------------------------------------------------------------
    @property
    def num_joints(self) -> int:
        """Number of joints n."""
        return self._n

    @property
    def num_centers(self) -> int:
        """Number of RBF nodes b (fixed when the controller is built)."""
        return self._b

    @property
    def control_period(self) -> float:
        """Control period T (s)."""
        return self._T

    @property
    def params(self) -> ResolvedParams:
        """The default parameters (those of new contexts), resolved: gains broadcast to
        n joints. A context's own are :meth:`get_params`."""
        return self._p

    @property
    def step(self) -> str:
        """The control step that runs: ``"compiled"`` or ``"numpy"``."""
        return self._step

    @property
    def centers(self) -> np.ndarray:
        """The (b, 5n) array of RBF centres of the default parameters."""
        return rbf_centers(self._b, self._p.c_span, 5 * self._n)

    def param_slice(self, name: str) -> typing.Union[slice, int]:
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
    def param_index(self) -> int:
        """The index of the controller's numeric parameter in its context."""
        return self._param_index

    def _my_context(self, context: AnyContext) -> AnyContext:
        """This controller's context: ``context`` itself, or found in the root context
        ``context``.

        Args:
            context: the controller's context or a root context containing it.
        """
        try:
            self.ValidateContext(context)
            return context
        except (RuntimeError, ValueError):
            return self.GetMyContextFromRoot(context)

    # --- parameters in the Context (THEORY.md section 12) ------------------------------
    def set_default_params(self, params: ControllerParams) -> ResolvedParams:
        """Sets the default gains: those of contexts Drake creates or resets afterwards
        (``CreateDefaultContext``, ``SetDefaultContext``, ``SetRandomContext``, and so
        Drake's ``RandomSimulation`` / ``MonteCarloSimulation``), of :meth:`get_params`
        (None), :attr:`params` and of scalar-converted copies. Drake's ``SetDefault...``
        convention (e.g. ``MultibodyPlant.SetDefaultPositions``).

        How they reach a context: Drake defaults a context to the parameters given to the
        constructor (pydrake 1.51 lets a Python system override neither
        ``SetDefaultParameters`` nor ``SetRandomParameters``); an initialization event
        (``Simulator.Initialize``, which ``AdvanceTo`` and ``RandomSimulation`` run) then
        replaces them by these defaults, and the learned state by theirs (xi0) if the
        state is still the initial one. :meth:`get_params` of such a context already
        reports the new defaults before that. A context that ``set_params`` wrote keeps its
        gains. A context used without a Simulator (``Linearize``, a forced update) gets
        them with ``set_params(controller.params, context)``.

        Args:
            params: a :class:`~afsnc_drake.config.params.ControllerParams`; the fields that
                shape the controller (``num_centers``, ``delay_compensation``,
                ``initial_weights``) must equal the built ones.

        Returns:
            The resolved parameters.

        Raises:
            ConfigError: bad parameters or a structure field that differs.
        """
        p = self._resolve_same_structure(params)
        self._p = p
        self._default_vector = pack_params(p, self._n)
        self._defaults_changed = True
        return p

    def _resolve_same_structure(self, params: ControllerParams) -> ResolvedParams:
        """``params`` resolved for this controller; ConfigError if a structure field
        differs from the built one.

        Args:
            params: the new parameters.
        """
        p = resolve_params(params, self._n, self._path, self._T)
        if p.delay_compensation is None:  # left to the loop: the one this controller was built with
            p = dataclasses.replace(p, delay_compensation=self._p.delay_compensation)
        for field in STRUCTURE_FIELDS:
            old, new = getattr(self._p, field), getattr(p, field)
            if old != new:
                raise ConfigError(
                    f"{self._path}.{field}",
                    f"cannot change on a built controller ({old!r} -> {new!r}): build a new one",
                )
        return p

    def set_params(
        self, params: ControllerParams, context: typing.Optional[AnyContext] = None
    ) -> ResolvedParams:
        """Sets the gains of ``context`` (the controller's own or the root context of a
        diagram that contains it).

        The defaults of new contexts are the constructor's ``params`` or those of
        :meth:`set_default_params`; a context's parameters can change at any time, so two
        contexts of one diagram can hold different gains, and a context written here
        keeps them through the initialization event of :meth:`set_default_params`. The fields that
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
                "set_params needs the context whose gains change (set_default_params sets "
                "the defaults of new and reset contexts)",
            )
        p = self._resolve_same_structure(params)
        ctx = self._my_context(context)
        ctx.get_mutable_numeric_parameter(self._param_index).SetFromVector(pack_params(p, self._n))
        ctx.get_mutable_numeric_parameter(self._pending_index).SetFromVector([0.0])
        return p

    def get_params(self, context: typing.Optional[AnyContext]) -> ControllerParams:
        """The gains of ``context`` (None: the defaults), as a
        :class:`~afsnc_drake.config.params.ControllerParams` with per-joint arrays (the values of
        AutoDiffXd entries).

        Args:
            context: the controller's context, a root context containing it, or None.
        """
        ctx = None if context is None else self._my_context(context)
        if ctx is None or self._holds_model_defaults(ctx):
            vec = self._default_vector
        else:
            vec = float_values(ctx.get_numeric_parameter(self._param_index).CopyToVector())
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
    def _state(self, context: AnyContext) -> np.ndarray:
        """The float values of the controller's state in ``context`` (a copy).

        Args:
            context: the controller's context or a root context containing it.
        """
        return float_values(
            self._my_context(context).get_discrete_state(self._group).CopyToVector()
        )

    def get_weights(self, context: AnyContext) -> np.ndarray:
        """The weights W the next sample uses, a (b, n) copy.

        Args:
            context: the controller's context or a root context containing it.
        """
        return self._state(context)[self._layout["rbf_weights"]].reshape(self._b, self._n)

    def set_weights(self, context: AnyContext, W: npt.ArrayLike) -> None:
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

    def get_adaptive_gain(self, context: AnyContext) -> float:
        """The adaptive gain xi the next sample uses.

        Args:
            context: the controller's context or a root context containing it.
        """
        return float(self._state(context)[self._layout["xi"]])

    def set_adaptive_gain(self, context: AnyContext, xi: float) -> None:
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

    def reset_learned_state(self, context: AnyContext) -> None:
        """Puts the state of ``context`` where a run starts: zero torque, the initial
        weights (zeros, or the ``initial_weights`` the controller was built with) and
        xi = the context's ``xi0`` (adaptive kinds).

        Args:
            context: the controller's context or a root context containing it.
        """
        xi0 = self.get_params(context).xi0
        self._my_context(context).SetDiscreteState(int(self._group), self._initial_state(xi0))
