#!/usr/bin/env python3
"""The numbers of docs/ARMS.md "Actuation delay" and docs/HARDWARE.md: the delayed loop's
limit measured on the 1-link arm, the compensation methods compared on the iiwa, and the
iiwa through LCM.

Not a test: run it by hand (about two minutes)::

    python benchmarks/delay_study.py [--out benchmarks/delay_study.json]

It prints markdown tables and writes every number to the JSON file.
"""

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))  # the 1-link arm of tests/helpers/one_link.py
# The installed package (pip install . or pip install -e .): it holds the compiled step.

from helpers.one_link import one_link_scenario, write_one_link

import afsnc_drake as ad
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.loop.assembly import add_closed_loop
from afsnc_drake.loop.lcm_loop import STATUS_LEAD, add_lcm_closed_loop
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.model.gains import mass_matrix
from afsnc_drake.model.plant import make_plant, moving_bodies
from afsnc_drake.systems.delay import (
    add_delay_compensator,
    compensated_loop_radius,
    delayed_gain_limit,
)

IIWA = str(REPO / "scenarios" / "iiwa14.yaml")


def one_link(path, a, delay, compensation=0, duration=4.0):
    scenario = one_link_scenario(path, a, delay, compensation, duration)
    try:
        r = ad.simulate(scenario, "smc")
    except ad.SimulationDiverged as exc:
        return f"diverges (t = {exc.time:.2f} s)"
    return f"{np.abs(r.q[-20:, 0]).max():.1e}"


def iiwa_run(kind="afsnc", delay=0, method=None, scale=1.0, lcm=None, masses=None):
    """One 20 s iiwa run; ``method``: None, "model" (M(q)^-1 per sample), "constant"
    (M(q(0))^-1), "diagonal" (its diagonal), "kinematic" (no inertia)."""
    scenario = load_scenario(IIWA)
    scenario.faults.actuation_delay = delay
    model = make_plant(scenario.plant)
    if masses is not None:
        scenario.plant.masses = np.asarray(masses)
    p = getattr(scenario.controllers, kind)
    for gain in ("k1", "k2", "q_gain"):
        setattr(p, gain, np.asarray(getattr(p, gain)) * scale)
    builder = DiagramBuilder()
    if lcm is not None:
        scenario.interface.kind = "lcm"
        p.delay_compensation = 1 if method == "model" else 0
        loop = add_lcm_closed_loop(builder, scenario, kind, gravity_compensation=lcm)
    else:
        loop = add_closed_loop(builder, scenario, kind)
        if method is not None:
            Minv = np.linalg.inv(
                mass_matrix(
                    dataclasses.replace(scenario.plant, masses=None), scenario.initial_state.q
                )
            )
            if method == "model":
                add_delay_compensator(builder, loop.controller, delay, plant_model=model)
            else:
                inv = {"constant": Minv, "diagonal": np.diag(Minv), "kinematic": np.zeros(7)}
                add_delay_compensator(builder, loop.controller, delay, inverse_inertia=inv[method])
    applied = None
    if lcm is not None:  # what the robot applies: the command plus its gravity compensation
        applied = LogVectorOutput(loop.robot.driver.GetOutputPort("actuation"), builder, 0.005)
    loop.diagram = builder.Build()
    simulator = Simulator(loop.diagram)
    t0 = time.perf_counter()
    try:
        r = run_loop(loop, simulator, true_f=False)
    except ad.SimulationDiverged as exc:
        return {"diverged": str(exc)}
    out = {k: r.metrics[k] for k in ("rms", "rms_late", "peak_tau")}
    out["wall_s"] = time.perf_counter() - t0
    if applied is not None:
        data = applied.FindLog(simulator.get_context()).data()
        out["peak_tau_applied"] = np.abs(data).max(axis=1).tolist()
        out["gravity_compensation"] = lcm
    return out


def round_trip(status_lead):
    """Which state the controller sees at t_k and which torque acts over [t_k, t_(k+1))
    in the one-diagram LCM loop (no gravity compensation, no delay compensation)."""
    scenario = load_scenario(IIWA)
    scenario.duration = 0.1
    scenario.interface.kind = "lcm"
    builder = DiagramBuilder()
    loop = add_lcm_closed_loop(
        builder, scenario, "afsnc", gravity_compensation=False, status_lead=status_lead
    )
    received = LogVectorOutput(loop.io.measured_state, builder, 0.005)
    probe = builder.AddSystem(_MidPeriod(7, 0.005))
    builder.Connect(loop.robot.driver.GetOutputPort("actuation"), probe.get_input_port())
    loop.diagram = builder.Build()
    simulator = Simulator(loop.diagram)
    r = run_loop(loop, simulator, true_f=False)
    got = received.FindLog(simulator.get_context()).data().T[: r.t.size, :7]
    state = r.q
    ages = {}
    for age in (0, 1, 2):
        k = np.arange(5 + age, r.t.size)
        ages[age] = float(np.abs(got[k] - state[k - age]).max())
    applied = np.array(probe.rows)[: r.t.size]
    lags = {}
    for lag in (0, 1, 2):
        k = np.arange(5 + lag, r.t.size - 1)
        lags[lag] = float(np.abs(applied[k] - r.tau[k - lag]).max())
    return {"state_age_error": ages, "torque_lag_error": lags}


class _MidPeriod(LeafSystem):
    """Records a vector input half-way through each period."""

    def __init__(self, n, T):
        LeafSystem.__init__(self)
        self.rows = []
        self._in = self.DeclareVectorInputPort("u", n)
        self.DeclarePeriodicPublishEvent(T, T / 2, self._record)

    def _record(self, context):
        self.rows.append(self._in.Eval(context).copy())


def fmt_row(values, scale=1e3, digits=2):
    return " / ".join(f"{v * scale:.{digits}f}" for v in values)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(REPO / "benchmarks" / "delay_study.json"))
    args = parser.parse_args()
    results = {}

    # 1. the limit, derived and measured on the 1-link arm (b = Lambda T = 0.1)
    print("## limits (b = 0.1)")
    limits = {d: delayed_gain_limit(0.1, d) for d in (0, 1, 2, 3)}
    print({d: round(v, 4) for d, v in limits.items()})
    results["limits_b0.1"] = limits
    with tempfile.TemporaryDirectory() as tmp:
        path = write_one_link(Path(tmp))
        measured = {}
        for d, grid in ((1, (0.9, 0.93, 0.955, 0.98)), (2, (0.5, 0.53, 0.555, 0.58))):
            measured[d] = {a: one_link(path, a, d) for a in grid}
        measured["compensated d=1"] = {a: one_link(path, a, 1, 1) for a in (1.5, 1.9, 2.1)}
        measured["compensated d=2"] = {a: one_link(path, a, 2, 2) for a in (1.5, 1.9, 2.1)}
    print("## 1-link |q| over the last 0.1 s of 4 s (from 0.1 rad)")
    for key, row in measured.items():
        print(f"| {key} | " + " | ".join(f"a = {a}: {v}" for a, v in row.items()) + " |")
    results["one_link"] = {str(k): v for k, v in measured.items()}

    # 2. the compensated loop's margin against the model's inertia error (1 joint)
    ratios = (0.5, 0.8, 1.0, 1.25, 2.0, 0.0)
    margin = {}
    for d in (1, 2):
        row = {}
        for rho in ratios:
            lo, hi = 1e-3, 4.0
            if compensated_loop_radius(lo, 0.1, d, rho) >= 1:
                row[rho] = 0.0
                continue
            for _ in range(50):
                mid = (lo + hi) / 2
                lo, hi = (mid, hi) if compensated_loop_radius(mid, 0.1, d, rho) < 1 else (lo, mid)
            row[rho] = lo
        margin[d] = row
    print("## compensated limit on a vs I / I_model (b = 0.1)")
    for d, row in margin.items():
        print(f"| d = {d} | " + " | ".join(f"{r}: {v:.3f}" for r, v in row.items()) + " |")
    results["compensated_limit"] = {
        str(d): {str(r): v for r, v in row.items()} for d, row in margin.items()
    }

    # 3. the iiwa: methods compared (AFSNC, 20 s)
    cases = {
        "direct": dict(),
        "delay 1, no compensation": dict(delay=1),
        "delay 1, gain scheduling x0.47": dict(delay=1, scale=delayed_gain_limit(0.1, 1) / 2),
        "delay 1, gain scheduling x0.3": dict(delay=1, scale=0.3),
        "delay 1, prediction, no inertia (kinematic)": dict(delay=1, method="kinematic"),
        "delay 1, prediction, diagonal of M(q0)^-1": dict(delay=1, method="diagonal"),
        "delay 1, prediction, M(q0)^-1": dict(delay=1, method="constant"),
        "delay 1, prediction, M(q)^-1 (chosen)": dict(delay=1, method="model"),
        "delay 2, no compensation": dict(delay=2),
        "delay 2, prediction, M(q)^-1": dict(delay=2, method="model"),
        "LCM, no compensation (no gravity comp.)": dict(lcm=False),
        "LCM, prediction (no gravity comp.)": dict(lcm=False, method="model"),
        "LCM, prediction (robot compensates gravity)": dict(lcm=True, method="model"),
    }
    iiwa = {}
    print("## iiwa, AFSNC, 20 s: RMS (mrad) and peak |tau| (N m), joints 1..7")
    for name, kw in cases.items():
        iiwa[name] = r = iiwa_run(**kw)
        if "diverged" in r:
            print(f"| {name} | {r['diverged']} |")
        else:
            print(f"| {name} | {fmt_row(r['rms'])} | {fmt_row(r['peak_tau'], 1, 1)} |", flush=True)
    results["iiwa_afsnc"] = iiwa

    # 4. the other controllers, direct and compensated
    others = {}
    for kind in ("smc", "nnsmc"):
        others[kind] = {
            "direct": iiwa_run(kind),
            "delay 1, no compensation": iiwa_run(kind, delay=1),
            "delay 1, prediction": iiwa_run(kind, delay=1, method="model"),
        }
    print("## iiwa, other controllers (RMS mrad)")
    for kind, rows in others.items():
        for name, r in rows.items():
            text = r.get("diverged") or fmt_row(r["rms"])
            print(f"| {kind} | {name} | {text} |")
    results["iiwa_others"] = others

    # 5. an unknown 2 kg payload on the flange (the model does not know it)
    plant = make_plant(load_scenario(IIWA).plant)
    masses = np.array([b.default_mass() for b in moving_bodies(plant)])
    masses[-1] += 2.0
    payload = {
        "direct": iiwa_run(masses=masses),
        "delay 1, prediction": iiwa_run(delay=1, method="model", masses=masses),
    }
    print("## iiwa + 2 kg on the flange, AFSNC (RMS mrad)")
    for name, r in payload.items():
        print(f"| {name} | {r.get('diverged') or fmt_row(r['rms'])} |")
    results["iiwa_payload"] = payload

    # 6. the LCM round trip in one diagram: the status age and the torque lag, by the
    # smallest error against the plant's state k samples earlier / the torque k earlier
    trips = {
        "status lead 1 us (shipped)": round_trip(STATUS_LEAD),
        "status at t_k": round_trip(0.0),
    }
    print("## LCM round trip in one diagram: max error against state(t_(k-age)), tau_(k-lag)")
    for name, r in trips.items():
        print(f"| {name} | ages {r['state_age_error']} | lags {r['torque_lag_error']} |")
    results["lcm_round_trip"] = trips

    Path(args.out).write_text(json.dumps(results, indent=1, default=float) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
