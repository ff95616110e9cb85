"""What sim-robot applies after the controller commanding it is killed (docs/HARDWARE.md,
"Faults on the wire").

Two processes over UDP multicast (ttl=0, a port of its own): ``sim-robot`` on the iiwa
scenario for ``--duration`` s, and a commander: ``tests/helpers/fake_controller.py``
(a fixed torque every 5 ms, three zero commands on SIGTERM as ``drive`` sends, nothing on
SIGKILL; the default, since ``drive`` itself over udpm trips its watchdog at t = 0.06 s on
this machine, issue 21 item 1) or ``drive`` (``--commander drive``, with
``interface.watchdog`` raised to ``--watchdog``). ``--kill-after`` s after sim-robot's
first command the commander gets SIGTERM or SIGKILL. Printed: sim-robot's torque from the
commands (log.npz ``tau``, before gravity compensation) before and after the kill.

    python benchmarks/sim_robot_after_kill.py --signal KILL
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TORQUE = ["9.9", "7.7", "0", "0", "0", "0", "0"]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--signal", choices=("TERM", "KILL"), default="KILL")
    parser.add_argument("--commander", choices=("fake", "drive"), default="fake")
    parser.add_argument("--kill-after", type=float, default=1.0)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--port", type=int, default=7000 + os.getpid() % 2000)
    parser.add_argument("--watchdog", type=float, default=0.5)
    parser.add_argument("--extra", nargs="*", default=[], help="extra sim-robot options")
    args = parser.parse_args()
    url = f"udpm://239.255.76.67:{args.port}?ttl=0"
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    out = Path(tempfile.mkdtemp(prefix="kill_"))
    text = (REPO / "scenarios" / "iiwa14_lcm.yaml").read_text()
    text = text.replace("watchdog: 0.05", f"watchdog: {args.watchdog}")
    text = text.replace("model: models/", f"model: {REPO}/models/")
    scenario = out / "scenario.yaml"
    scenario.write_text(text)
    cli = [sys.executable, "-m", "afsnc_drake"]
    robot = subprocess.Popen(
        [
            *cli,
            "sim-robot",
            str(scenario),
            "--lcm-url",
            url,
            "--duration",
            str(args.duration),
            "--out",
            str(out / "robot"),
            *args.extra,
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert robot.stdout is not None
    robot.stdout.readline()  # sim-robot is up
    if args.commander == "fake":
        command = [
            sys.executable,
            str(REPO / "tests" / "helpers" / "fake_controller.py"),
            url,
            "--torque",
            *TORQUE,
        ]
    else:
        command = [
            *cli,
            "drive",
            str(scenario),
            "--lcm-url",
            url,
            "--duration",
            "inf",
            "--out",
            str(out / "drive"),
        ]
    commander = subprocess.Popen(
        command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    first = robot.stdout.readline()  # "sim-robot: first command at t = ..."
    time.sleep(args.kill_after)
    commander.send_signal(getattr(signal, f"SIG{args.signal}"))
    commander.wait(timeout=30)
    r_out, r_err = robot.communicate(timeout=120)
    with np.load(out / "robot" / "log.npz") as log:
        t, tau, v = log["t"], log["tau"], log["v"]
    metrics = json.loads((out / "robot" / "metrics.json").read_text())
    print(
        f"{args.commander} {args.signal}ed {args.kill_after:g} s (wall) after sim-robot's "
        f"first command ({first.strip()}); url {url}; sim-robot exit {robot.returncode}; "
        f"load {os.getloadavg()[0]:.1f}"
    )
    commanded = np.flatnonzero(np.all(tau == [float(x) for x in TORQUE], axis=1))
    if args.commander != "fake" or commanded.size == 0:
        print("  (no row of the fake's torque)")
        return
    last = commanded[-1]
    print(
        f"  the fake's torque {' / '.join(TORQUE)} N m applied over {commanded.size} ticks, "
        f"the last at t = {t[last]:.3f} s (simulated); the run ends at t = {t[-1]:.3f} s"
    )
    for lo, hi in ((last + 1, last + 41), (last + 41, t.size)):
        if hi <= lo or lo >= t.size:
            print(f"  ticks {lo - last}.. after it: none (the run ended)")
            continue
        print(
            f"  ticks {lo - last}..{hi - last - 1} after it: max |tau| per joint (N m) "
            + " / ".join(f"{x:.3g}" for x in np.max(np.abs(tau[lo:hi]), axis=0))
        )
    zeros = np.flatnonzero(np.all(tau[last + 1 :] == 0.0, axis=1))
    print(f"  zero-torque ticks after it: {zeros.size}")
    print(
        "  last row:",
        " / ".join(f"{x:.3g}" for x in tau[-1]),
        f"N m; max |v| over the last 0.5 s {np.abs(v[t >= t[-1] - 0.5]).max():.3g} rad/s",
    )
    print(
        "  sim-robot:",
        " | ".join(r_out.strip().splitlines()[-2:]),
        "| stderr:",
        " | ".join(r_err.strip().splitlines()[-3:]),
    )
    print("  " + json.dumps({k: metrics[k] for k in metrics if k.startswith("command")}))


if __name__ == "__main__":
    main()
