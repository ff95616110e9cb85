"""A controller in your own diagram, fed by your own trajectory: a PiecewisePolynomial
through waypoints, played by Drake's TrajectorySource into AFSNC's ``desired_state`` and
``desired_acceleration`` ports, on the 3-link arm of ``models/three_link_arm.urdf``.

Run: python examples/trajectory_source.py
"""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

import afsnc_drake as ad
from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.model.plant import add_arm

T = 0.005
#: Waypoint times (s) and joint positions (rad), one column per waypoint.
KNOT_TIMES = np.array([0.0, 1.5, 3.0, 4.5, 6.0])
KNOTS = np.array(
    [[0.0, 0.3, 0.1, -0.2, 0.0], [0.0, -0.2, 0.2, 0.1, 0.0], [0.0, 0.2, -0.1, 0.3, 0.0]]
)
#: Per-joint K1 of docs/ARMS.md for this arm (the paper's 15 lets the heavy joint 1
#: oscillate once the network learns its 58.8 N m of gravity).
K1 = [45.0, 25.0, 10.0]


def waypoint_trajectory():
    """A C2 cubic spline through the waypoints, at rest at both ends."""
    zero = np.zeros(3)
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(KNOT_TIMES, KNOTS, zero, zero)


def build(trajectory):
    """The diagram: arm, TrajectorySource -> [qd, vd] and ad, AFSNC, and loggers.

    Args:
        trajectory: a PiecewisePolynomial of joint positions (3 rows).

    Returns:
        (diagram, plant, state_logger, desired_logger).
    """
    builder = DiagramBuilder()
    plant, _ = add_arm(builder, PlantConfig(model="models/three_link_arm.urdf"))
    n = plant.num_velocities()
    # output_derivative_order=2 outputs [q(t), q'(t), q''(t)] (3n).
    source = builder.AddSystem(TrajectorySource(trajectory, output_derivative_order=2))
    split = builder.AddSystem(Demultiplexer([2 * n, n]))
    params = ad.default_params("afsnc")
    params.k1 = np.array(K1)
    ctrl = builder.AddSystem(ad.AfsncController(n, params, control_period=T))
    builder.Connect(source.get_output_port(), split.get_input_port())
    builder.Connect(split.get_output_port(0), ctrl.GetInputPort("desired_state"))
    builder.Connect(split.get_output_port(1), ctrl.GetInputPort("desired_acceleration"))
    builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("estimated_state"))
    builder.Connect(ctrl.GetOutputPort("generalized_force"), plant.get_actuation_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, T)
    desired_log = LogVectorOutput(split.get_output_port(0), builder, T)
    return builder.Build(), plant, state_log, desired_log


def run(duration=KNOT_TIMES[-1]):
    """Simulates ``duration`` seconds from rest at the first waypoint.

    Returns:
        (t, q, qd): sample times (N,), positions and desired positions (N, 3).
    """
    diagram, plant, state_log, desired_log = build(waypoint_trajectory())
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    x = state_log.FindLog(context).data().T
    xd = desired_log.FindLog(context).data().T
    t = state_log.FindLog(context).sample_times()
    n = plant.num_velocities()
    return t, x[:, :n], xd[:, :n]


if __name__ == "__main__":
    t, q, qd = run()
    e = qd - q
    print("RMS of qd - q per joint (rad):", np.sqrt(np.mean(e**2, axis=0)))
    print("RMS of the motion qd - qd(0):  ", np.sqrt(np.mean((qd - qd[0]) ** 2, axis=0)))
