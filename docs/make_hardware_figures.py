#!/usr/bin/env python3
"""The wiring pictures of docs/HARDWARE.md, from the diagrams' own ``GetGraphvizString``
rendered with Graphviz ``dot`` (the SVGs are committed; rerun this after changing the
wiring)::

    python docs/make_hardware_figures.py
"""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.hardware.nodes import ControllerNode, SimRobotNode
from afsnc_drake.loop.assembly import build_closed_loop

OUT = REPO / "docs" / "figures"


def render(diagram, name, depth=1):
    dot = diagram.GetGraphvizString(max_depth=depth)
    svg = subprocess.run(
        ["dot", "-Tsvg"], input=dot.encode(), capture_output=True, check=True
    ).stdout
    path = OUT / f"{name}.svg"
    path.write_bytes(svg)
    print(f"wrote {path} ({len(svg) / 1e3:.0f} kB)")


def main():
    scenario = load_scenario(str(REPO / "scenarios" / "iiwa14_lcm.yaml"))
    render(build_closed_loop(scenario, "afsnc").diagram, "hardware_lcm_loop")
    lcm = DrakeLcm("memq://")
    render(ControllerNode(scenario, "afsnc", lcm).diagram, "hardware_drive")
    render(SimRobotNode(scenario, lcm).diagram, "hardware_sim_robot")


if __name__ == "__main__":
    main()
