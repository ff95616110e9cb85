#!/usr/bin/env python3
"""Real-time figures of ``drive`` on this machine (docs/HARDWARE.md): ``drive`` runs
unchanged against a simulated iiwa on the same in-process ``memq://`` bus
(:class:`~afsnc_drake.hardware.sim_robot.LoopbackRobot`, which wakes the robot every T of wall time
as ``sim-robot`` does), so the figures include the robot's share of the one CPU thread;
no network is used.

Not a test: run it by hand (about 45 s)::

    python benchmarks/drive_timing.py [--duration 20] [--out FILE.json]
"""

import argparse
import json
import os
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# The installed package (pip install . or pip install -e .): it holds the compiled step.

from pydrake.lcm import DrakeLcm

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.hardware.drive import drive
from afsnc_drake.hardware.nodes import SimRobotNode
from afsnc_drake.hardware.sim_robot import LoopbackRobot


def one(duration, disable_gc):
    scenario = load_scenario(str(REPO / "scenarios" / "iiwa14_lcm.yaml"))
    lcm = DrakeLcm("memq://")
    robot = SimRobotNode(scenario, lcm)
    result = drive(
        scenario,
        "afsnc",
        None,
        duration=duration,
        start_guard=0.0,
        lcm=lcm,
        pump=LoopbackRobot(robot, lcm),
        log=None,
        warn=lambda text: None,
        disable_gc=disable_gc,
    )
    return result.metrics["timing"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    runs = {}
    for label, disable_gc in (("gc off (default)", True), ("gc on", False)):
        load = os.getloadavg()
        t0 = time.perf_counter()
        timing = one(args.duration, disable_gc)
        timing["load_average_1_5_15"] = load
        timing["wall_s"] = time.perf_counter() - t0
        runs[label] = timing
        c, j, s = timing["compute_ms"], timing["jitter_ms"], timing["status_jitter_ms"]
        print(
            f"{label}: {timing['samples']} samples, compute p50 {c['p50']:.3f} p99 "
            f"{c['p99']:.3f} max {c['max']:.3f} ms; command jitter p50 {j['p50']:.3f} p99 "
            f"{j['p99']:.3f} max {j['max']:.3f} ms (status jitter p50 {s['p50']:.3f} p99 "
            f"{s['p99']:.3f} max {s['max']:.3f}); {timing['missed_deadlines']} missed; "
            f"load average {load[0]:.2f} on {os.cpu_count()} CPUs",
            flush=True,
        )
    if args.out:
        Path(args.out).write_text(json.dumps(runs, indent=1) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
