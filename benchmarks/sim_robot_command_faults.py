"""What sim-robot's node does with one bad IIWA_COMMAND between good ones (docs/HARDWARE.md,
"Faults on the wire"): in process, on memq://; one case per process (before issue 21 a bad
message aborted the process inside Drake).

    python benchmarks/sim_robot_command_faults.py "NaN torque"   # one case (all: no argument)
"""

import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from drake import lcmt_iiwa_command
from helpers.fake_controller import torque_command
from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.hardware.nodes import SimRobotNode

G = [9.9, 7.7, 0, 0, 0, 0, 0]
good = torque_command(G).encode()
wp = lcmt_iiwa_command()
wp.num_joints = 3
wp.joint_position = [0.0] * 3
wp.num_torques = 7
wp.joint_torque = G
cases = {
    "random bytes": bytes(range(7, 200)),
    "cut short": good[:-5],
    "one byte too many": good + b"\0",
    "6 torques": torque_command(G[:6]).encode(),
    "num_torques 0": torque_command([]).encode(),
    "3 positions": wp.encode(),
    "NaN torque": torque_command([math.nan] + G[1:]).encode(),
    "inf torque": torque_command(G[:6] + [math.inf]).encode(),
}
sc = load_scenario(str(REPO / "scenarios" / "iiwa14_lcm.yaml"))
only = sys.argv[1] if len(sys.argv) > 1 else None
for name, data in cases.items():
    if only is not None and name != only:
        continue
    lcm = DrakeLcm("memq://")
    node = SimRobotNode(sc, lcm)
    try:
        node.sample()
        for _ in range(3):
            lcm.Publish("IIWA_COMMAND", good)
            lcm.HandleSubscriptions(0)
            node.sample()
        lcm.Publish("IIWA_COMMAND", data)
        lcm.HandleSubscriptions(0)
        node.sample()
        for _ in range(3):
            lcm.HandleSubscriptions(0)
            node.sample()
        tau = node.logs()["tau"]
        report = getattr(node, "command_report", lambda: None)()
        print(f"{name}: no error; torque after it: {np.round(tau[4], 3).tolist()}; {report}")
    except Exception as e:
        print(f"{name}: {type(e).__name__}: {str(e).splitlines()[0][:150]}")
