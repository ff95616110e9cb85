"""Watch the arm track its reference in Meshcat, then save a replay.

    python examples/watch_in_meshcat.py                      # AFSNC, 20 s, real time
    python examples/watch_in_meshcat.py --controllers smc nnsmc nnsmac afsnc --duration 5
    python examples/watch_in_meshcat.py --replay out/watch.html --no-wait

Open the printed URL (http://localhost:7000 or the next free port) in a browser. The
solid arm is the simulated one, the translucent gold ghost behind it is where it should be
(qd(t)); the lines are the desired and actual tip paths. With several controllers the arms
are side by side, coloured, and run one after the other; the replay shows them together.

The viewer listens on localhost only. To watch from another machine, forward the port
(``ssh -L 7000:localhost:7000 host``) rather than passing ``--host '*'``.
"""

import argparse
import dataclasses
import sys
import time

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.views.meshcat import simulate_in_meshcat, start_meshcat, write_replay


def main(argv=None):
    """Runs the example; returns the list of MeshcatRun.

    Args:
        argv: command-line arguments (None: sys.argv[1:]).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--controllers", nargs="+", default=["afsnc"], help="controller kinds (default: afsnc)"
    )
    parser.add_argument("--scenario", default="paper", help="preset or YAML file")
    parser.add_argument("--duration", type=float, default=None, help="seconds to simulate")
    parser.add_argument("--rate", type=float, default=1.0, help="target real-time rate")
    parser.add_argument("--host", default="localhost", help="interface to listen on")
    parser.add_argument("--port", type=int, default=None, help="TCP port")
    parser.add_argument("--replay", default=None, help="write the replay to this .html file")
    parser.add_argument(
        "--no-wait",
        action="store_true",
        help="start at once instead of waiting (up to 60 s) for a browser",
    )
    args = parser.parse_args(argv)

    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = dataclasses.replace(scenario, duration=args.duration)
    meshcat = start_meshcat(args.host, args.port)
    print(f"Open {meshcat.web_url()} in a browser.", flush=True)
    if not args.no_wait:
        deadline = time.time() + 60
        while meshcat.GetNumActiveConnections() == 0 and time.time() < deadline:
            time.sleep(0.2)

    def report(kind, result):
        rms = " / ".join(f"{x:.4f}" for x in result.metrics["rms"])
        print(f"{kind}: rms {rms} rad", flush=True)

    runs = simulate_in_meshcat(
        scenario, args.controllers, meshcat, rate=args.rate, on_result=report
    )
    if args.replay:
        write_replay(meshcat, args.replay)
        print(f"wrote {args.replay}: open it in any browser, no network needed")
    if sys.stdin is not None and sys.stdin.isatty() and not args.no_wait:
        input("The recording is in the viewer too (Animations > play). Enter to quit. ")
    return runs


if __name__ == "__main__":
    runs = main()
