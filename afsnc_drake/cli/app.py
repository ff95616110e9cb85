"""The ``afsnc-drake`` command line (THEORY.md section 9).

Subcommands:
    run [SCENARIO] --controller KIND --out DIR: one controller; writes DIR/log.npz and
        DIR/metrics.json. With --meshcat it is drawn live in Meshcat (loopback only by
        default); with --replay FILE.html it is recorded into a self-contained replay.
    compare [SCENARIO] --out DIR: the four controllers; writes DIR/<kind>/log.npz and
        metrics.json, DIR/table.md and the figures DIR/fig2_position.png ...
        fig6_f_estimate.png. --meshcat and --replay as for run, with the four arms side
        by side in one view.
    sweep SWEEP.yaml --out DIR [--resume] [--workers N] [--backend local|dask]: a
        parallel, resumable Monte Carlo / parameter sweep (see :mod:`afsnc_drake.studies.sweep`).
    drive SCENARIO --lcm-url URL [--controller KIND] [--out DIR]: the controller alone,
        in real time, against a robot on an LCM bus (drake-iiwa-driver in torque-only
        mode, or ``sim-robot``); writes DIR/log.npz, timing.npz and metrics.json
        (:mod:`afsnc_drake.hardware.drive`, :mod:`afsnc_drake.hardware.sim_robot`,
        docs/HARDWARE.md).
    sim-robot SCENARIO --lcm-url URL [--out DIR]: the simulated iiwa alone, in real time
        (Drake's hardware_sim pattern); writes DIR/log.npz and metrics.json.
    tune TUNE.yaml --out DIR: equal-budget tuning of every controller (Optuna); writes
        DIR/best.yaml and DIR/trials.jsonl (see :mod:`afsnc_drake.studies.tune`).
    evaluate SUITE.yaml [--gains BEST.yaml] --seeds N --out DIR: held-out scenarios with
        intervals; writes DIR/table.md, table.json and figures
        (:mod:`afsnc_drake.studies.evaluate`).

The contract, for every subcommand (the handling is in one place, :func:`run_command`, so
that subcommands added later inherit it): exit 0 on success; bad input prints one line
``afsnc-drake: error: <field or option>: <message>`` and exits with 2, before any output
is written; a simulation that diverges prints one line with its time and joint and exits
with 3; a sweep some of whose runs failed exits with 1 (one line saying how many); an
interrupt exits with 130, SIGTERM with 143 (what was being written removed); a closed
stdout costs only the printing. Warnings are one line each (``afsnc-drake: warning: ...``).
Anything else is a bug: one line ``afsnc-drake: internal error: ...`` and exit 1, with
the traceback only when ``AFSNC_DRAKE_TRACEBACK=1`` is set. Nothing is half-written:
outputs are staged and moved into place together (:mod:`afsnc_drake.files.outputs`).

The parts: the parsers in :mod:`afsnc_drake.cli.parser`, the handlers in
:mod:`afsnc_drake.cli.commands` and :mod:`afsnc_drake.cli.real_robot`, the Meshcat options
in :mod:`afsnc_drake.cli.viewer`, the one-line output in :mod:`afsnc_drake.cli.messages`;
this module keeps :func:`main` and :func:`run_command`.
"""

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from afsnc_drake.cli.messages import (
    PROG,
    guarded_stdout,
    interrupted_status,
    one_line,
    one_line_warnings,
    terminate_cleanly,
)
from afsnc_drake.cli.parser import build_parser
from afsnc_drake.errors import ConfigError, SimulationDiverged, Terminated


def run_command(func: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """Runs one subcommand under the command line's contract (see the module docstring):
    the one place where errors become an exit status and one line on stderr.

    Args:
        func: the subcommand, a callable of ``args`` returning the exit status.
        args: the parsed arguments.

    Returns:
        The exit status.
    """
    from afsnc_drake.studies.sweep.config import SweepError

    try:
        with guarded_stdout(), terminate_cleanly(), one_line_warnings():
            return func(args)
    except ConfigError as exc:
        print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)
        return 3
    except SweepError as exc:
        print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)
        return 1
    except Terminated as exc:
        print(
            f"{PROG}: terminated by signal {exc.signum}: stopped; what it was writing was "
            "removed (no output is half-written)",
            file=sys.stderr,
        )
        return interrupted_status(exc)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"{PROG}: error: out of memory", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: one line, the traceback on request
        if os.environ.get("AFSNC_DRAKE_TRACEBACK"):
            raise
        print(
            f"{PROG}: internal error: {type(exc).__name__}: {one_line(exc, 300)} (please "
            "report it; AFSNC_DRAKE_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``afsnc-drake`` console script.

    Args:
        argv: the arguments (None: ``sys.argv[1:]``).

    Returns:
        The exit status (see the module docstring).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_command(args.func, args)


if __name__ == "__main__":
    sys.exit(main())
