"""The model-based controllers (THEORY.md section 15): computed torque (``ctc``) and PD
with gravity compensation (``pd``), each a LeafSystem over
:class:`~afsnc_drake.systems.controller_base.ControllerBase`, so with the ports, Context
parameters, state layout, checks, copies and scalar conversion of the sliding-mode kinds.

The law is :mod:`afsnc_drake.core.model_laws`'s, evaluated on the controller's own
nominal model: Drake's inverse dynamics (``CalcInverseDynamics``,
``CalcGravityGeneralizedForces``) on a MultibodyPlant of the nominal arm, inside the
controller's sample, so that the torque is held by the same zero-order hold as the
others'. The nominal plant and its context are the controller's scratch space (written
at the start of every sample, nothing kept across samples); the gains Kp, Kd and the
torque limit are in the Context's parameter vector as everyone's.

What the outputs hold for these kinds: ``generalized_force`` tau_k; ``sliding_surface``
the error filter ``edot + Kd^-1 Kp e`` (:func:`~afsnc_drake.core.model_laws.error_filter`;
no sliding mode); ``nn_estimate`` the nominal model's part of the torque
(:attr:`~afsnc_drake.core.model_laws.ModelTorque.model_term`); ``adaptive_gain`` 0;
``rbf_weights`` and ``weight_norms`` zeros (there is no network).
"""

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_

from afsnc_drake.config.params import unpack_params
from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.core import kernel as _kernel
from afsnc_drake.core.laws import clip_torque
from afsnc_drake.core.model_laws import MODEL_LAWS, error_filter
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.nominal import make_nominal_plant
from afsnc_drake.model.plant import check_fully_actuated, moving_bodies
from afsnc_drake.systems.controller_base import (
    SUCCEEDED,
    TORQUE_SAFE_SQ,
    ControllerBase,
)
from afsnc_drake.systems.controller_state import float_values


class DrakeNominalDynamics:
    """The nominal dynamics of :mod:`afsnc_drake.core.model_laws` on a MultibodyPlant (of
    the controller's scalar type) and a context of it that this object owns.

    Args:
        plant: a finalized MultibodyPlant of scalar type ``scalar``.
        scalar: float or AutoDiffXd.
        mass_scale: the factor on every moving body's mass in the context (the file's
            masses times it).
    """

    def __init__(self, plant, scalar, mass_scale=1.0):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        for body in moving_bodies(plant):
            body.SetMass(self.context, scalar(mass_scale * body.default_mass()))
        self.forces = MultibodyForces_[scalar](plant)

    def inverse_dynamics(self, q, v, a):
        """``M(q) a + C(q, v) v - tau_g(q)``: Drake's ``CalcInverseDynamics`` with the
        plant's force elements (gravity) as the applied forces, which it otherwise leaves
        out (``CalcForceElementsContribution``)."""
        plant, context, forces = self.plant, self.context, self.forces
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        plant.CalcForceElementsContribution(context, forces)
        return plant.CalcInverseDynamics(context, a, forces)

    def gravity(self, q):
        """``g(q) = -tau_g(q)`` (minus Drake's ``CalcGravityGeneralizedForces``)."""
        self.plant.SetPositions(self.context, q)
        return -self.plant.CalcGravityGeneralizedForces(self.context)


class ModelBasedControllerBase(ControllerBase):
    """Shared base of the model-based kinds, CTC and PD (``isinstance(controller,
    ModelBasedControllerBase)`` holds for both): ``MODEL_LAW`` (a name of
    :data:`afsnc_drake.core.model_laws.MODEL_LAWS`) on the nominal model.

    The nominal model (constructor keyword ``nominal_plant``): a finalized float
    MultibodyPlant of the arm with n fully actuated joints, or None for the file of
    ``params.nominal_model`` under the default gravity (``plant.gravity``'s default);
    the closed loop passes the scenario's (:func:`~afsnc_drake.loop.parts.add_controller`:
    ``plant.model`` as written, with the scenario's gravity). ``params.nominal_mass_scale``
    scales its masses. ``step`` is checked as for every kind; these kinds have one step,
    in Python (``step`` reads ``"numpy"``).
    """

    MODEL_LAW = None

    def _prepare_law(self, T_scalar, step, nominal_plant):
        _kernel.resolve_step(step)  # a valid choice (there is only one step here)
        self._step = "numpy"
        if nominal_plant is None:
            if self._p.nominal_model is None:
                raise ConfigError(
                    f"{self._path}.nominal_model",
                    "a model-based controller needs a nominal model: set nominal_model (a "
                    "URDF), or pass nominal_plant= (the closed loop gives it plant.model)",
                )
            nominal_plant = make_nominal_plant(
                self._p.nominal_model, PlantConfig().gravity, f"{self._path}.nominal_model"
            )
        if not isinstance(nominal_plant, MultibodyPlant) or not nominal_plant.is_finalized():
            raise ConfigError(
                "nominal_plant", "must be a finalized float MultibodyPlant of the arm"
            )
        if nominal_plant.num_velocities() != self._n:
            raise ConfigError(
                "nominal_plant",
                f"has {nominal_plant.num_velocities()} velocities; this controller has "
                f"{self._n} joints",
            )
        check_fully_actuated(nominal_plant, "nominal_plant")
        self._nominal_float = nominal_plant
        plant_t = nominal_plant if T_scalar is float else nominal_plant.ToAutoDiffXd()
        self._dynamics = DrakeNominalDynamics(plant_t, T_scalar, self._p.nominal_mass_scale)
        self._law = MODEL_LAWS[self.MODEL_LAW]
        return self._update_model

    def _law_kwargs(self):
        return {"nominal_plant": self._nominal_float}

    @property
    def nominal_plant(self):
        """The float nominal MultibodyPlant (its masses scaled in the controller's own
        context by ``nominal_mass_scale``)."""
        return self._nominal_float

    def _update_model(self, context, discrete_state):
        if self._disabled(context):
            return self._hold_zero(discrete_state)
        n = self._n
        x_state, x_desired, accel, stop = self._sample_inputs(context)
        if stop is not None:
            return stop
        gains = unpack_params(context.get_numeric_parameter(self._param_index).CopyToVector(), n)
        q, v = x_state[:n], x_state[n:]
        e, edot = x_desired[:n] - q, x_desired[n:] - v
        out = self._law(self._dynamics, q, v, accel, e, edot, gains.kp, gains.kd)
        tau = clip_torque(out.tau, gains.torque_limit)
        state = discrete_state.get_vector(int(self._group)).CopyToVector()
        state[:n] = tau
        state[n : 2 * n] = error_filter(e, edot, gains.kp, gains.kd)
        state[2 * n : 3 * n] = out.model_term
        discrete_state.set_value(int(self._group), state)
        tau_f = float_values(tau)
        if not tau_f @ tau_f <= TORQUE_SAFE_SQ:
            return self._check_torque(context, tau_f)
        return SUCCEEDED
