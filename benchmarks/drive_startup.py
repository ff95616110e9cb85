#!/usr/bin/env python3
"""The start-up of ``drive`` (docs/HARDWARE.md, "drive's start"): the first 10 commanded
torques and the peak joint speeds over the first second of control, the controller node
and the simulated iiwa node stepped against each other (no wall clock), the robot
publishing from t = 0 and the gate opening after 0.3 s, on ``scenarios/iiwa14_lcm.yaml``.

The controller starts at the gate's status with its soft start
(``ControllerNode(..., start_delay=0, soft_start=True)``, as ``drive`` builds it). The
"before" column of docs/HARDWARE.md is the same procedure on the parent commit of
issue 21's change (8f4735d), whose ``drive`` built ``ControllerNode(..., start_delay=0.3)``
from the first status: ``--before`` builds that node here, but this code's safety
supervisor then stops the start at t = 0.31 s (joint 4 at 1.91 rad/s), which is the point.

Not a test: run it by hand (a few seconds)::

    python benchmarks/drive_startup.py [--before]
"""

import argparse

import numpy as np
from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.hardware.nodes import ControllerNode, SimRobotNode
from afsnc_drake.systems.safety import JointLimits

GUARD_TICKS = 60  # 0.3 s at 5 ms


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", action="store_true", help="the start before issue 21")
    args = parser.parse_args(argv)
    scenario = load_scenario("scenarios/iiwa14_lcm.yaml")
    lcm = DrakeLcm("memq://")
    robot = SimRobotNode(scenario, lcm)
    if args.before:
        node = ControllerNode(scenario, "afsnc", lcm, start_delay=0.3)
        ticks = GUARD_TICKS + 200
    else:
        node = ControllerNode(scenario, "afsnc", lcm, start_delay=0.0, soft_start=True)
        for _ in range(GUARD_TICKS):  # the guard: status, no controller, zero torque
            robot.sample()
        lcm.HandleSubscriptions(0)
        ticks = 200
    commands, speeds = [], []
    for _ in range(ticks):
        robot.publish_status()
        lcm.HandleSubscriptions(0)  # the status to the controller, its last command to the robot
        node.sample()
        if node.violation() is not None:
            print("safety stop:", node.violation().describe())
            break
        if node.armed:
            commands.append(node.command())
        robot.advance()
        speeds.append(robot.state()[node.num_joints :])
    speeds = np.abs(np.array(speeds)[-200:])
    limit = JointLimits.from_plant(robot.plant).velocity
    np.set_printoptions(precision=2, suppress=True, linewidth=200)
    print("before" if args.before else "after")
    print("first 10 commands (N m), joints 1 ... 7:")
    print(np.array(commands[:10]))
    print("peak |v| over the first 1 s of control (rad/s):", speeds.max(axis=0))
    print("as a fraction of the velocity limit:", speeds.max(axis=0) / limit)


if __name__ == "__main__":
    main()
