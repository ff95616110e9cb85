#!/usr/bin/env python3
"""Wall-time benchmark of the paper run against an all-C++ Drake diagram.

Not a test: run it by hand (see docs/PERFORMANCE.md)::

    python benchmarks/benchmark.py                 # full (a few minutes)
    python benchmarks/benchmark.py --repeats 3 --duration 5   # quick look

Cases (each diagram is built once and its Simulator reused; every run resets the
context, exactly as ``run_loop`` does):

- ``paper/<kind>``: the paper scenario (20 s, T = 5 ms) with each controller, built by
  ``build_closed_loop``.
- ``paper/cpp``: the same task in an all-C++ diagram: the same continuous plant, the same
  reference and disturbance sources and external-force Gain, six 5 ms VectorLogSinks
  (state, desired state, torque, desired acceleration, disturbance, raw controller
  output: as many as the Python loop logs), and as the controller Drake's
  InverseDynamicsController (kp = 100, kd = 20, ki = 0, with the reference
  acceleration) behind a 5 ms ZeroOrderHold.
- ``paper/afsnc-step-monitor``: the AFSNC loop run with ``monitor="step"``, the Python
  DivergenceMonitor at every integrator step (``run_loop``'s default before the
  per-sample check).
- ``paper/afsnc-no-monitor``: the AFSNC loop run with ``monitor="off"``: no minimum-step
  guard and no per-step monitor (only the controller's own per-sample check).
- ``paper/afsnc-numpy-step``: the AFSNC loop with the numpy control step
  (``step="numpy"``) instead of the compiled one that every other library case runs.
- ``paper/replay-no-monitor``: the floor of a Python controller of this structure: the
  AFSNC LeafSystem (same ports, groups, events) whose update only writes the torque a
  real AFSNC run computed at that sample.
- ``joints=<n>/afsnc`` and ``joints=<n>/cpp`` for n = 2, 3, 7: planar n-link point-mass
  arms written by ``models_gen.write_point_mass_arm`` into a temporary folder (1 m links
  with 1 kg tip masses, so n = 2 is the paper's arm), same reference and disturbance on every joint.
- ``centres=<b>/afsnc`` for b = 12, 48, 192 RBF centres on the paper scenario.
- ``simulate/afsnc``: ``simulate`` as a whole (build, run, the true f(x) of eq. (15),
  metrics; a new diagram each time) against ``simulate/cpp``, the all-C++ diagram built
  and run. Every other library case is the loop alone: built once, its Simulator reused,
  f not computed (``run_loop(..., true_f=False)``), against the C++ diagram's run.

All cases run interleaved: each repeat runs every case once, in a freshly shuffled order,
so that a change of machine load hits all cases alike. The ratio of a case is the median
over repeats of (its time / the C++ case's time in the same repeat).
"""

import argparse
import json
import os
import platform
import random
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
# The installed package (pip install . or pip install -e .): it holds the compiled step.

from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, ZeroOrderHold

from afsnc_drake.config.scenario import Sinusoidal, load_scenario
from afsnc_drake.loop.assembly import build_closed_loop, set_initial_conditions
from afsnc_drake.loop.parts import num_samples
from afsnc_drake.loop.simulation import run_loop
from afsnc_drake.model.models_gen import write_point_mass_arm
from afsnc_drake.model.plant import add_arm, add_external_force, make_plant
from afsnc_drake.systems.sources import make_disturbance, make_reference

KINDS = ("smc", "nnsmc", "nnsmac", "afsnc")
JOINTS = (2, 3, 7)
CENTRES = (12, 48, 192)


# --- the all-C++ reference diagram ------------------------------------------------------
class CppLoop:
    """The paper task with InverseDynamicsController + ZeroOrderHold as the controller.

    Args:
        scenario: a Scenario (plant, sources, initial state, period, duration).
        kp: position gain of the inverse-dynamics controller.
        kd: velocity gain.
    """

    def __init__(self, scenario, kp=100.0, kd=20.0):
        self.scenario = scenario
        T = float(scenario.control_period)
        builder = DiagramBuilder()
        self.plant, _ = add_arm(builder, scenario.plant)
        n = self.plant.num_velocities()
        reference = builder.AddSystem(make_reference(scenario.reference, n))
        dist_diagram, self.random_sources = make_disturbance(scenario.disturbance, n)
        disturbance = builder.AddSystem(dist_diagram)
        add_external_force(builder, self.plant, disturbance.get_output_port(), scenario.plant)
        # InverseDynamicsController keeps a reference to its model plant but not the plant
        # itself (pydrake does not extend its lifetime): keep it here.
        self.model = make_plant(scenario.plant)
        idc = builder.AddSystem(
            InverseDynamicsController(self.model, np.full(n, kp), np.zeros(n), np.full(n, kd), True)
        )
        zoh = builder.AddSystem(ZeroOrderHold(T, n))
        builder.Connect(self.plant.get_state_output_port(), idc.get_input_port_estimated_state())
        builder.Connect(
            reference.GetOutputPort("desired_state"), idc.get_input_port_desired_state()
        )
        builder.Connect(
            reference.GetOutputPort("desired_acceleration"),
            idc.get_input_port_desired_acceleration(),
        )
        builder.Connect(idc.get_output_port_generalized_force(), zoh.get_input_port())
        builder.Connect(zoh.get_output_port(), self.plant.get_actuation_input_port())
        self.loggers = [
            LogVectorOutput(self.plant.get_state_output_port(), builder, T),
            LogVectorOutput(reference.GetOutputPort("desired_state"), builder, T),
            LogVectorOutput(zoh.get_output_port(), builder, T),
            LogVectorOutput(reference.GetOutputPort("desired_acceleration"), builder, T),
            LogVectorOutput(disturbance.get_output_port(), builder, T),
            LogVectorOutput(idc.get_output_port_generalized_force(), builder, T),
        ]
        self.diagram = builder.Build()
        self.num_joints = n
        self.kind = "cpp"

    def run(self, simulator):
        """Resets the context and runs the scenario; returns (wall seconds, rms)."""
        sc = self.scenario
        T = float(sc.control_period)
        N = num_samples(sc)
        context = simulator.get_mutable_context()
        context.SetTime(0.0)
        self.diagram.SetDefaultContext(context)
        set_initial_conditions(self, context)
        for logger in self.loggers:
            logger.FindMutableLog(context).Clear()
        wall0 = time.perf_counter()
        simulator.Initialize()
        simulator.AdvanceTo((N + 1.5) * T)
        wall = time.perf_counter() - wall0
        x = self.loggers[0].FindLog(context).data()[:, : N + 1]
        xd = self.loggers[1].FindLog(context).data()[:, : N + 1]
        e = xd[: self.num_joints] - x[: self.num_joints]
        return wall, np.sqrt(np.mean(e * e, axis=1)).tolist()


# --- n-link arms --------------------------------------------------------------------------
def n_link_scenario(n, folder, duration):
    """The paper scenario on the n-link arm: the paper's reference, disturbance and
    initial state repeated over the joints (alternating between joint 1's and 2's)."""
    sc = load_scenario("paper")
    path = Path(folder) / f"arm{n}.urdf"
    # 1 m links with 1 kg tip masses, like the paper's arm (lighter distal links make
    # the 5 ms sampled loop unstable with the paper's gains).
    write_point_mass_arm(path, n, masses=1.0, lengths=1.0)
    sc.name = f"paper-{n}link"
    sc.duration = duration
    sc.plant.model = str(path)
    sc.plant.viscous_friction = np.zeros(n)
    sc.plant.coulomb_friction = np.zeros(n)

    def alt(pair):
        return np.array([pair[i % 2] for i in range(n)], dtype=float)

    sc.initial_state.q = alt(sc.initial_state.q)
    sc.initial_state.v = alt(sc.initial_state.v)
    ref = sc.reference
    ref.amplitude, ref.frequency = alt(ref.amplitude), alt(ref.frequency)
    ref.phase, ref.offset = alt(ref.phase), alt(ref.offset)
    d = sc.disturbance
    assert isinstance(d, Sinusoidal)
    d.amplitude, d.frequency = alt(d.amplitude), alt(d.frequency)
    d.phase, d.offset = alt(d.phase), alt(d.offset)
    return sc


# --- cases ----------------------------------------------------------------------------------
class PyCase:
    """A closed loop with one of the library's controllers, run without the true f(x) of
    eq. (15) after it (the C++ diagram does not compute it either): the loop alone."""

    def __init__(self, scenario, kind, step="auto"):
        self.loop = build_closed_loop(scenario, kind, step)
        self.simulator = Simulator(self.loop.diagram)

    def run(self):
        r = run_loop(self.loop, self.simulator, true_f=False)
        return r.metrics["wall_time_s"], r.metrics["rms"]


class SimulateCase:
    """``simulate(scenario, kind)`` as a whole: validation, building the diagram, the
    run, the true f(x) of eq. (15) and the metrics; a new diagram every time."""

    def __init__(self, scenario, kind):
        self.scenario, self.kind = scenario, kind
        self.loop = None
        self.simulator = None

    def run(self):
        wall0 = time.perf_counter()
        loop = build_closed_loop(self.scenario, self.kind)
        simulator = Simulator(loop.diagram)
        r = run_loop(loop, simulator)
        wall = time.perf_counter() - wall0
        self.loop, self.simulator = loop, simulator
        return wall, r.metrics["rms"]


class CppBuildCase:
    """The all-C++ diagram built and run: the reference of :class:`SimulateCase`."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.loop = None
        self.simulator = None

    def run(self):
        wall0 = time.perf_counter()
        loop = CppLoop(self.scenario)
        simulator = Simulator(loop.diagram)
        _, rms = loop.run(simulator)
        self.loop, self.simulator = loop, simulator
        return time.perf_counter() - wall0, rms


class CppCase:
    """The all-C++ diagram of a scenario."""

    def __init__(self, scenario):
        self.loop = CppLoop(scenario)
        self.simulator = Simulator(self.loop.diagram)

    def run(self):
        return self.loop.run(self.simulator)


class NoMonitorCase(PyCase):
    """A library closed loop run by ``run_loop(..., monitor="off")``: without the
    integrator's minimum-step guard (and without the per-step DivergenceMonitor), to
    separate their cost; the controller's per-sample check stays (it is part of the
    controller's update)."""

    def run(self):
        r = run_loop(self.loop, self.simulator, monitor="off", true_f=False)
        return r.metrics["wall_time_s"], r.metrics["rms"]


class StepMonitorCase(PyCase):
    """A library closed loop run by ``run_loop(..., monitor="step")``: with the Python
    DivergenceMonitor at every integrator step (the default before the per-sample
    check)."""

    def run(self):
        r = run_loop(self.loop, self.simulator, monitor="step", true_f=False)
        return r.metrics["wall_time_s"], r.metrics["rms"]


def replay_case(scenario):
    """The floor of a Python controller with this structure: the AFSNC LeafSystem (same
    ports, state groups and events) whose update only writes the torque a real AFSNC run
    computed at that sample (no monitor)."""
    import afsnc_drake.loop.parts as P
    from afsnc_drake.systems import controllers as C
    from afsnc_drake.systems.controller_base import SUCCEEDED

    ref = run_loop(build_closed_loop(scenario, "afsnc"))
    table = np.vstack([ref.tau, ref.tau[-1:], ref.tau[-1:]])
    T = float(scenario.control_period)

    class ReplayController(C.AfsncController):
        def _update_numpy(self, context, discrete_state):
            k = int(round(context.get_time() / T))
            discrete_state.get_mutable_value(self._group)[: self._n] = table[k]
            return SUCCEEDED

    make = P.make_controller
    P.make_controller = lambda kind, n, params, period, step: ReplayController(
        n, params, period, "numpy"
    )
    try:
        return NoMonitorCase(scenario, "afsnc")
    finally:
        P.make_controller = make


def integrator_counts(simulator):
    integ = simulator.get_integrator()
    return {
        "steps": simulator.get_num_steps_taken(),
        "derivative_evaluations": integ.get_num_derivative_evaluations(),
        "step_shrinkages_from_error_control": integ.get_num_step_shrinkages_from_error_control(),
    }


def make_cases(duration, folder, joints=JOINTS, centres=CENTRES):
    """Returns {name: (case, group)}; each group's C++ case is named ``<group>/cpp``."""
    cases = {}
    paper = load_scenario("paper")
    paper.duration = duration
    for kind in KINDS:
        cases[f"paper/{kind}"] = (PyCase(paper, kind), "paper")
    cases["paper/cpp"] = (CppCase(paper), "paper")
    cases["paper/afsnc-step-monitor"] = (StepMonitorCase(paper, "afsnc"), "paper")
    cases["paper/afsnc-no-monitor"] = (NoMonitorCase(paper, "afsnc"), "paper")
    cases["paper/afsnc-numpy-step"] = (PyCase(paper, "afsnc", "numpy"), "paper")
    cases["paper/replay-no-monitor"] = (replay_case(paper), "paper")
    cases["simulate/afsnc"] = (SimulateCase(paper, "afsnc"), "simulate")
    cases["simulate/cpp"] = (CppBuildCase(paper), "simulate")
    for n in joints:
        sc = n_link_scenario(n, folder, duration)
        cases[f"joints={n}/afsnc"] = (PyCase(sc, "afsnc"), f"joints={n}")
        cases[f"joints={n}/cpp"] = (CppCase(sc), f"joints={n}")
    for b in centres:
        sc = load_scenario("paper")
        sc.duration = duration
        sc.controllers.afsnc.num_centers = b
        cases[f"centres={b}/afsnc"] = (PyCase(sc, "afsnc"), "paper")
    return cases


def machine_info():
    from importlib.metadata import version

    import drake  # noqa: F401  (version below)

    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "drake": version("drake"),
        "numpy": np.__version__,
    }


def loadavg():
    try:
        return os.getloadavg()
    except OSError:
        return None


def quantiles(values):
    v = sorted(values)
    q = statistics.quantiles(v, n=4) if len(v) >= 2 else [v[0]] * 3
    return {"median": statistics.median(v), "p25": q[0], "p75": q[2], "min": v[0]}


def run_benchmark(repeats, duration, seed=0, joints=JOINTS, centres=CENTRES, log=print, only=None):
    """Runs every case ``repeats`` times, interleaved; returns the results dict."""
    with tempfile.TemporaryDirectory() as folder:
        cases = make_cases(duration, folder, joints, centres)
        if only:
            cases = {k: v for k, v in cases.items() if k.split("/")[0] in only}
        names = list(cases)
        times = {name: [] for name in names}
        rms = {}
        rng = random.Random(seed)
        load = [loadavg()]
        log(f"warm-up: {len(names)} cases")
        for name in names:  # warm-up run, not timed
            rms[name] = cases[name][0].run()[1]
        t_start = time.perf_counter()
        for rep in range(repeats):
            order = names[:]
            rng.shuffle(order)
            for name in order:
                times[name].append(cases[name][0].run()[0])
            load.append(loadavg())
            log(
                f"repeat {rep + 1}/{repeats} done ({time.perf_counter() - t_start:.0f} s, "
                f"load {load[-1][0]:.2f})"
            )
        counts = {name: integrator_counts(cases[name][0].simulator) for name in names}
        steps = {
            name: getattr(getattr(cases[name][0].loop, "controller", None), "step", None)
            for name in names
        }
    results = {}
    for name in names:
        group = cases[name][1]
        ref = times[f"{group}/cpp"]
        paired = [t / c for t, c in zip(times[name], ref)]
        results[name] = {
            "group": group,
            "wall_s": quantiles(times[name]),
            "ratio_to_cpp": quantiles(paired),
            "rms": rms[name],
            "integrator": counts[name],
            "control_step": steps[name],
            "raw_wall_s": times[name],
        }
    return {
        "machine": machine_info(),
        "loadavg": load,
        "repeats": repeats,
        "duration_s": duration,
        "control_period_s": 0.005,
        "cases": results,
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
    }


def format_table(res):
    lines = [
        "| case | median wall (s) | IQR (s) | ratio to C++ (median, IQR) | steps | rms (rad) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, c in res["cases"].items():
        w, r = c["wall_s"], c["ratio_to_cpp"]
        rms = ", ".join(f"{x:.4f}" for x in c["rms"][:3]) + (" ..." if len(c["rms"]) > 3 else "")
        lines.append(
            f"| {name} | {w['median']:.3f} | {w['p25']:.3f}-{w['p75']:.3f} | "
            f"{r['median']:.3f} ({r['p25']:.3f}-{r['p75']:.3f}) | "
            f"{c['integrator']['steps']} | {rms} |"
        )
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed runs per case")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument(
        "--out", default=str(REPO / "benchmarks" / "results.json"), help="JSON file to write"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the shuffling")
    parser.add_argument(
        "--only",
        nargs="*",
        default=None,
        help="case groups to run (e.g. paper joints=7); default: all",
    )
    args = parser.parse_args(argv)
    res = run_benchmark(args.repeats, args.duration, args.seed, only=args.only)
    table = format_table(res)
    print(table)
    res["table_markdown"] = table
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
