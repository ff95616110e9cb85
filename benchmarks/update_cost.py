#!/usr/bin/env python3
"""Cost of one controller update inside the paper loop, for each control step.

Not a test: run it by hand (docs/PERFORMANCE.md)::

    python benchmarks/update_cost.py [--repeats 7] [--out FILE.json]

A subclass of AfsncController times its own update (``perf_counter`` around the base
class's update, so the figure includes the three input ``Eval``s, the state views and the
return status) over every update of a 20 s paper run; the median over ``--repeats`` runs
is printed for the compiled step, the numpy step, and the timer alone (an update that
only reads the clock, whose loop diverges: its runs end early, which does not matter for
the timer's own cost). The three loops run interleaved, one run of each per repeat.
"""

import argparse
import json
import time

import numpy as np
from pydrake.systems.analysis import Simulator

import afsnc_drake.loop.parts as P
import afsnc_drake.systems.controllers as C
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import SimulationDiverged
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.systems.controller_base import SUCCEEDED

_clock = time.perf_counter


class _Acc:
    total = 0.0
    count = 0


def _timed(update, context, discrete_state):
    t0 = _clock()
    status = update(context, discrete_state)
    _Acc.total += _clock() - t0
    _Acc.count += 1
    return status


class TimedAfsnc(C.AfsncController):
    """AFSNC whose updates add their own wall time to ``_Acc``."""

    def _update_compiled(self, context, discrete_state):
        return _timed(super()._update_compiled, context, discrete_state)

    def _update_numpy(self, context, discrete_state):
        return _timed(super()._update_numpy, context, discrete_state)


class TimerOnly(C.AfsncController):
    """An update that only reads the clock twice (the timer's own cost) and writes
    nothing (the arm falls: the run ends early, which does not matter here)."""

    def _update_numpy(self, context, discrete_state):
        t0 = _clock()
        _Acc.total += _clock() - t0
        _Acc.count += 1
        return SUCCEEDED


def build(cls, step):
    """The paper loop with ``cls`` as its AFSNC controller."""
    make = P.make_controller
    P.make_controller = lambda kind, n, params, period, _step: cls(n, params, period, step)
    try:
        loop = build_closed_loop(load_scenario("paper"), "afsnc")
    finally:
        P.make_controller = make
    return loop, Simulator(loop.diagram)


def measure(repeats):
    loops = {
        "compiled": build(TimedAfsnc, "compiled"),
        "numpy": build(TimedAfsnc, "numpy"),
        "timer only": build(TimerOnly, "numpy"),
    }
    per_update = {name: [] for name in loops}
    for _ in range(repeats):
        for name, (loop, sim) in loops.items():
            _Acc.total, _Acc.count = 0.0, 0
            try:
                run_loop(loop, sim, true_f=False)
            except SimulationDiverged:
                pass  # the timer-only loop has no controller
            per_update[name].append(_Acc.total / _Acc.count * 1e6)
    return {
        name: {"median_us": float(np.median(v)), "runs_us": v} for name, v in per_update.items()
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per step")
    ap.add_argument("--out", default=None, help="JSON file to write")
    args = ap.parse_args(argv)
    res = measure(args.repeats)
    for name, r in res.items():
        print(f"{name:10s} {r['median_us']:6.2f} us per update (median of {args.repeats} runs)")
    print(f"numpy / compiled: {res['numpy']['median_us'] / res['compiled']['median_us']:.2f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(res, f, indent=2)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
