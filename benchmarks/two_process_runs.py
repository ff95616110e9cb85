#!/usr/bin/env python3
"""Two-process runs of the real-robot path (docs/HARDWARE.md, "Two processes"):
``afsnc-drake sim-robot`` and ``afsnc-drake drive`` as two processes over
``udpm://239.255.76.67:PORT?ttl=0`` on ``scenarios/iiwa14_lcm.yaml``, N runs of D seconds,
each on a port of its own; one line per run: the load averages at its start, drive's
ending, missed deadlines, late commands, the RMS per joint and its ratio to the same
scenario over memq:// (``--memq METRICS.json``, the metrics.json of
``afsnc-drake run scenarios/iiwa14_lcm.yaml``).

Not a test: run it by hand (about D + 4 s a run)::

    python benchmarks/two_process_runs.py --runs 10 --duration 20 --realtime \\
        --memq out/iiwa14_lcm/metrics.json [--busy] --out /tmp/two_process
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCENARIO = str(REPO / "scenarios" / "iiwa14_lcm.yaml")


def _realtime():
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))


def one(i, args, out):
    url = f"udpm://239.255.76.67:{args.port + i}?ttl=0"
    load = os.getloadavg()
    base = [sys.executable, "-m", "afsnc_drake"]
    pre = _realtime if args.realtime else None
    robot = subprocess.Popen(
        [
            *base,
            "sim-robot",
            SCENARIO,
            "--lcm-url",
            url,
            "--duration",
            str(args.duration + 4),
            "--out",
            str(out / "robot"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        preexec_fn=pre,
    )
    time.sleep(0.5)
    drive = [
        *base,
        "drive",
        SCENARIO,
        "--lcm-url",
        url,
        "--duration",
        str(args.duration),
        "--out",
        str(out / "drive"),
    ]
    subprocess.run(
        drive + (["--realtime"] if args.realtime else []),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    robot.terminate()
    robot.wait()
    m = json.loads((out / "drive" / "metrics.json").read_text())
    return load, m


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--realtime", action="store_true", help="both under SCHED_FIFO 20")
    p.add_argument("--busy", action="store_true", help="one busy core beside them")
    p.add_argument("--port", type=int, default=7700)
    p.add_argument("--memq", type=Path, default=None)
    p.add_argument("--out", type=Path, default=Path("/tmp/two_process"))
    args = p.parse_args(argv)
    memq = json.loads(args.memq.read_text())["rms"] if args.memq else None
    busy = None
    if args.busy:
        busy = subprocess.Popen([sys.executable, "-c", "while 1: pass"])
    try:
        for i in range(1, args.runs + 1):
            load, m = one(i, args, args.out / str(i))
            rms = m.get("rms") or []
            ratio = [r / q for r, q in zip(rms, memq)] if memq and rms else []
            print(
                f"{i} load {load[0]:.2f}/{load[1]:.2f}/{load[2]:.2f} {m['ending']['reason']} "
                f"misses {m['timing']['missed_deadlines']} of {m['timing']['samples']} "
                f"late {m['late_commands']} rms_mrad "
                + " / ".join(f"{1e3 * x:.2f}" for x in rms)
                + (" ratio " + " / ".join(f"{x:.2f}" for x in ratio) if ratio else ""),
                flush=True,
            )
    finally:
        if busy is not None:
            busy.terminate()


if __name__ == "__main__":
    main()
