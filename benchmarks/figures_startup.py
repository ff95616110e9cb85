#!/usr/bin/env python3
"""What the figures and the start-up cost: ``afsnc-drake compare`` with and without its
figures, ``make_figures`` alone, ``afsnc-drake --help`` and ``import afsnc_drake``.

Not a test: run it by hand (docs/PERFORMANCE.md, "Figures and start-up")::

    python benchmarks/figures_startup.py [--runs 7] [--root DIR ...] [--out FILE.json]

Every measurement is a fresh process (``python -m afsnc_drake.cli.app ...``, wall time)
(and its CPU time, user + system, which the load of a shared machine moves less) with
``PYTHONPATH`` set to a code root, by default this checkout; with several ``--root``
the roots are measured interleaved, one run of each per repeat, so that a before/after
comparison sees the same load. Within a repeat ``compare`` runs with and without figures
back to back, in alternating order, and the ratio is taken per pair. ``make_figures`` is
timed in one process on the logs of the first ``compare`` (its first call, which imports
matplotlib, apart). Medians, minima and maxima are printed and written to the JSON file
with the 1-minute load average before and after.
"""

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

#: Times ``make_figures`` on the logs of a ``compare`` output folder (run with -c).
_MAKE_FIGURES = """
import json, sys, time
from pathlib import Path
import numpy as np
src, out, runs = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
kinds = [p.parent.name for p in sorted(src.glob("*/log.npz"))]
order = ["smc", "nnsmc", "nnsmac", "afsnc"]
kinds.sort(key=lambda k: order.index(k) if k in order else len(order))
logs = {k: dict(np.load(src / k / "log.npz")) for k in kinds}
from afsnc_drake.views import plots
times, cpu = [], []
for i in range(runs + 1):
    t, c = time.perf_counter(), time.process_time()
    plots.make_figures(logs, out)
    times.append(time.perf_counter() - t)
    cpu.append(time.process_time() - c)
print(json.dumps([times, cpu]))
"""


def _stats(values):
    return {
        "median": statistics.median(values),
        "min": min(values),
        "max": max(values),
        "runs": values,
    }


def _run(cmd, env):
    """Runs ``cmd``; returns its wall time and its CPU time (user + system, s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _env(root):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(root)
    env.pop("PYTHONSTARTUP", None)
    return env


def _commit(root):
    try:
        return subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def _loadavg():
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def measure(roots, runs, scenario, work):
    """Runs every measurement ``runs`` times per root, interleaved.

    Args:
        roots: dict label -> code root (a folder holding ``afsnc_drake``).
        runs: repeats of each measurement.
        scenario: the scenario ``compare`` runs (a preset name or a YAML file).
        work: a scratch folder for the outputs.

    Returns:
        dict label -> the results of that root (see the module docstring).
    """
    py = sys.executable
    keys = ("figures", "no_figures", "ratio", "help", "import", "python")
    raw = {label: {k + c: [] for k in keys for c in ("", "_cpu")} for label in roots}
    first_out = {}
    for i in range(runs):
        for label, root in roots.items():
            env = _env(root)
            r = raw[label]
            out = Path(work) / label / f"fig{i}"
            figs = [py, "-m", "afsnc_drake.cli.app", "compare", scenario, "--out", str(out)]
            bare = [*figs[:-1], str(Path(work) / label / f"nofig{i}"), "--no-figures"]
            if i % 2 == 0:
                a, b = _run(figs, env), _run(bare, env)
            else:
                b, a = _run(bare, env), _run(figs, env)
            first_out.setdefault(label, out)
            timed = {
                "figures": a,
                "no_figures": b,
                "ratio": (a[0] / b[0], a[1] / b[1]),
                "help": _run([py, "-m", "afsnc_drake.cli.app", "--help"], env),
                "import": _run([py, "-c", "import afsnc_drake"], env),
                "python": _run([py, "-c", "pass"], env),
            }
            for key, (wall, cpu) in timed.items():
                r[key].append(wall)
                r[key + "_cpu"].append(cpu)
    results = {}
    for label, root in roots.items():
        out = subprocess.run(
            [
                py,
                "-c",
                _MAKE_FIGURES,
                str(first_out[label]),
                str(Path(work) / label / "mf"),
                str(runs),
            ],
            env=_env(root),
            capture_output=True,
            text=True,
            check=True,
        )
        times, cpu = json.loads(out.stdout)
        res = {k: _stats(v) for k, v in raw[label].items()}
        res["make_figures_first_call"] = times[0]
        res["make_figures"] = _stats(times[1:])
        res["make_figures_cpu"] = _stats(cpu[1:])
        res["root"] = str(root)
        res["commit"] = _commit(root)
        results[label] = res
    return results


def report(results):
    """The results as a Markdown table (median, and min-max, per root)."""

    def cell(s):
        return f"{s['median']:.3f} ({s['min']:.3f}-{s['max']:.3f})"

    rows = [
        ("compare with figures (s)", "figures"),
        ("compare --no-figures (s)", "no_figures"),
        ("ratio, per pair", "ratio"),
        ("make_figures (s)", "make_figures"),
        ("--help (s)", "help"),
        ("python -c 'import afsnc_drake' (s)", "import"),
        ("python -c pass (s)", "python"),
    ]
    rows += [
        (f"{name[:-4]}, CPU (s)" if name.endswith(" (s)") else f"{name}, CPU", key + "_cpu")
        for name, key in rows
    ]
    labels = list(results)
    lines = [
        "| | "
        + " | ".join(
            lab + (f" ({results[lab]['commit']})" if results[lab]["commit"] else "")
            for lab in labels
        )
        + " |",
        "| --- |" + " --- |" * len(labels),
    ]
    for name, key in rows:
        lines.append(f"| {name} | " + " | ".join(cell(results[lab][key]) for lab in labels) + " |")
    return "\n".join(lines)


def main(argv=None):
    """Parses the options, measures, prints the table and writes the JSON file."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="repeats of each measurement")
    ap.add_argument(
        "--root",
        action="append",
        default=None,
        metavar="[LABEL=]DIR",
        help="a code root to measure (repeatable; default: this checkout, labelled 'after')",
    )
    ap.add_argument("--scenario", default="paper", help="the scenario compare runs")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "figures_startup.json"))
    args = ap.parse_args(argv)
    roots = {}
    for spec in args.root or [f"after={REPO}"]:
        label, _, path = spec.rpartition("=")
        roots[label or Path(path).name] = Path(path).resolve()
    load_before = _loadavg()
    with tempfile.TemporaryDirectory(prefix="figures_startup_") as work:
        results = measure(roots, args.runs, args.scenario, work)
    doc = {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "runs": args.runs,
        "scenario": args.scenario,
        "loadavg": [load_before, _loadavg()],
        "roots": results,
    }
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(report(results))
    print(f"1-minute load average {doc['loadavg'][0]} before, {doc['loadavg'][1]} after")
    return doc


if __name__ == "__main__":
    main()
