"""A stand-in for ``drive`` on an LCM bus, for the fault tests and the kill benchmark of
sim-robot: publishes a fixed torque-only ``lcmt_iiwa_command`` every period (or the bytes
given), and on SIGTERM / SIGINT three zero-torque commands, as ``drive`` does when it
ends; SIGKILL ends it with nothing.

    python tests/helpers/fake_controller.py URL --torque 9.9 7.7 0 0 0 0 0 --period 0.005
"""

import argparse
import signal
import time

from drake import lcmt_iiwa_command
from pydrake.lcm import DrakeLcm


def torque_command(torque, utime=0, num_torques=None):
    """A torque-only lcmt_iiwa_command (``num_torques`` may be given wrong, on purpose)."""
    msg = lcmt_iiwa_command()
    msg.utime = int(utime)
    msg.num_joints = 0
    msg.joint_position = []
    msg.num_torques = len(torque) if num_torques is None else int(num_torques)
    msg.joint_torque = [float(x) for x in torque]
    return msg


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("url")
    parser.add_argument("--torque", type=float, nargs="+", required=True)
    parser.add_argument("--period", type=float, default=0.005)
    args = parser.parse_args()
    lcm = DrakeLcm(args.url)
    stop = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(1))
    print("publishing", flush=True)
    k = 0
    t0 = time.perf_counter()
    while not stop:
        lcm.Publish(
            "IIWA_COMMAND", torque_command(args.torque, utime=k * args.period * 1e6).encode()
        )
        k += 1
        time.sleep(max(t0 + k * args.period - time.perf_counter(), 0.0))
    for _ in range(3):
        lcm.Publish("IIWA_COMMAND", torque_command([0.0] * len(args.torque)).encode())


if __name__ == "__main__":
    main()
