"""The per-step divergence guard (``run_loop(monitor="step")``): a ``Simulator`` monitor
that checks the plant's true state and the torque at the end of every integrator step
against the limits of :mod:`afsnc_drake.core.limits` (THEORY.md section 6).
"""

import typing

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, EventStatus

from afsnc_drake.core.limits import ANGLE_LIMIT, TORQUE_LIMIT, VELOCITY_LIMIT, first_violation
from afsnc_drake.errors import SimulationDiverged


class DivergenceMonitor:
    """Watches a :class:`~afsnc_drake.loop.parts.ClosedLoop` during a simulation.

    Use :meth:`attach` on a Simulator of ``loop.diagram``; after ``AdvanceTo`` returns,
    call :meth:`raise_if_diverged`. The monitor ends the run with
    ``EventStatus.ReachedTermination`` (so ``AdvanceTo`` returns early, no C++ error)
    and records what it found.

    Args:
        loop: the built ClosedLoop (its ``plant`` and ``controller`` are read).
        angle_limit: |q| limit (rad).
        velocity_limit: |v| limit (rad/s).
        torque_limit: |tau| limit (N m) on the commanded torque.
    """

    def __init__(
        self,
        loop: typing.Any,
        angle_limit: float = ANGLE_LIMIT,
        velocity_limit: float = VELOCITY_LIMIT,
        torque_limit: float = TORQUE_LIMIT,
    ) -> None:
        self._plant = loop.plant
        self._state_port = loop.plant.get_state_output_port()
        self._tau_port = loop.controller.GetOutputPort("generalized_force")
        self._controller = loop.controller
        self._diagram = loop.diagram
        self._n = loop.plant.num_velocities()
        self._limits = (angle_limit, velocity_limit, torque_limit)
        self._state_limit = np.r_[np.full(self._n, angle_limit), np.full(self._n, velocity_limit)]
        self._torque_limit = torque_limit
        self._did_nothing = EventStatus.DidNothing()
        self._root: typing.Optional[Context] = None
        self.diverged: typing.Optional[SimulationDiverged] = None

    def attach(self, simulator: Simulator) -> None:
        """Installs the monitor on ``simulator`` (replacing any other monitor).

        Args:
            simulator: a Simulator of ``loop.diagram``.
        """
        self.diverged = None
        simulator.set_monitor(self)

    def __call__(self, root_context: Context) -> EventStatus:
        """Checks the plant's state and the commanded torque at the end of one integrator
        step (the Simulator calls this).

        Args:
            root_context: the simulator's root context.

        Returns:
            ``EventStatus.DidNothing()``, or ``ReachedTermination`` when a limit is
            exceeded (the finding is kept in :attr:`diverged`).
        """
        # Called at every integrator step: the subsystem contexts are looked up once per
        # root context (the simulator's, for the whole run) instead of at every step.
        if root_context is not self._root:
            self._root = root_context
            self._plant_context = self._plant.GetMyContextFromRoot(root_context)
            self._ctrl_context = self._controller.GetMyContextFromRoot(root_context)
        x = self._state_port.Eval(self._plant_context)
        tau = self._tau_port.Eval(self._ctrl_context)
        # Fast path (NaN compares False, so it falls through to the full check).
        if (np.abs(x) <= self._state_limit).all() and (np.abs(tau) <= self._torque_limit).all():
            return self._did_nothing
        found = first_violation(x[: self._n], x[self._n :], tau, *self._limits)
        if found is None:
            return self._did_nothing
        joint, message = found
        self.diverged = SimulationDiverged(root_context.get_time(), joint, message)
        return EventStatus.ReachedTermination(self._diagram, str(self.diverged))

    def raise_integrator_failure(
        self, error: BaseException, root_context: Context
    ) -> typing.NoReturn:
        """Turns Drake's "step smaller than minimum allowed" integrator failure (a state
        blowing up within one step, faster than the per-step monitor can see) into
        :class:`SimulationDiverged`, naming the joint whose state or torque is largest
        relative to its limit; re-raises any other error unchanged.

        Args:
            error: the RuntimeError raised by ``Simulator.AdvanceTo``.
            root_context: the simulator's root context (at the last step taken).
        """
        text = str(error)
        if "minimum allowed" not in text and "integrator" not in text.lower():
            raise error
        if self.diverged is not None:
            raise self.diverged from None
        x = self._state_port.Eval(self._plant.GetMyContextFromRoot(root_context))
        tau = self._tau_port.Eval(self._controller.GetMyContextFromRoot(root_context))
        n = self._n
        q_lim, v_lim, tau_lim = self._limits
        with np.errstate(invalid="ignore"):
            ratio = np.nan_to_num(
                np.vstack([np.abs(x[:n]) / q_lim, np.abs(x[n:]) / v_lim, np.abs(tau) / tau_lim]),
                nan=np.inf,
            )
        joint = int(np.argmax(ratio.max(axis=0)))
        first = text.split(". ")[0].strip()
        raise SimulationDiverged(
            root_context.get_time(),
            joint,
            f"the integrator failed ({first}); there |v| = {abs(x[n + joint]):.3g} rad/s, "
            f"|tau| = {abs(tau[joint]):.3g} N m",
        ) from None

    def raise_if_diverged(self) -> None:
        """Raises the recorded :class:`SimulationDiverged`, if any."""
        if self.diverged is not None:
            raise self.diverged
