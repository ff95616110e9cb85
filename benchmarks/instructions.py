#!/usr/bin/env python3
"""Instruction counts of the paper run against the all-C++ Drake diagram, per control
sample: a measure of cost that the load of a shared machine does not move.

Not a test: run it by hand, with the package installed (docs/PERFORMANCE.md)::

    python benchmarks/instructions.py [--out benchmarks/instructions-<python>.json]

Needs valgrind (``apt-get install valgrind``). Each case runs in a fresh process under
``valgrind --tool=callgrind`` twice, for 2 s and for 10 s of simulated time; the
difference divided by the 1600 extra samples is the cost per sample, free of the start-up
(imports, building the diagram), which the 2 s run's total minus 400 samples gives. Each
process runs with ``PYTHONHASHSEED=0``, reads compiled .pyc files (written by a first
native run of each case, whatever ``PYTHONDONTWRITEBYTECODE`` says) and freezes the
objects of its imports (``gc.freeze``) before it builds, so that a full garbage
collection of them does not land in one of the two runs (it moved a count by 20k per
sample); what is left varies by about 1 % between repeats. The cases:

- ``loop/<kind>``: the library's closed loop (built once, run with ``run_loop(...,
  true_f=False)``), as the C++ case: the loop alone;
- ``loop/afsnc-numpy``: the AFSNC loop on the numpy control step (``AFSNC_DRAKE_STEP=numpy``:
  what runs without a compiler);
- ``loop/cpp``: the all-C++ diagram of benchmarks/benchmark.py (InverseDynamicsController
  behind a ZeroOrderHold);
- ``simulate/afsnc``: ``simulate`` as a whole (build, run, the true f(x) of eq. (15),
  metrics), against ``simulate/cpp``: the C++ diagram built and run.

The ratio of a case is its count over the C++ count (per sample for the loop; for
``simulate``, a 20 s run's total: its start-up (building, and for ``simulate`` the
metrics) plus 4000 samples, without the imports, which the ``import`` case measures and
both sides pay). The import of the package alone is measured too (``import-package``:
pydrake, then the package).
"""

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from pathlib import Path

CASE_CODE = """
import sys
case, duration = sys.argv[1], float(sys.argv[2])
import os
sys.path.insert(0, {bench!r})
import gc
import pydrake.all  # noqa: F401
if case == "import-pydrake":
    gc.collect()
    gc.freeze()  # as below, so that the two end alike
    sys.exit(0)
import afsnc_drake as ad
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.simulation import run_loop
import benchmark  # both sides import the same modules: the 'import' case
from pydrake.systems.analysis import Simulator
gc.collect()
gc.freeze()  # a full collection of the imports' objects would land in one run of two
if case == "import":
    sys.exit(0)
sc = ad.load_scenario("paper")
sc.duration = duration
kind = case.split("/")[1]
if case.startswith("loop/") and kind != "cpp":
    if kind.endswith("-numpy"):  # the same loop on the numpy control step
        os.environ["AFSNC_DRAKE_STEP"] = "numpy"
        kind = kind[: -len("-numpy")]
    run_loop(build_closed_loop(sc, kind), true_f=False)
elif case == "simulate/afsnc":
    ad.simulate(sc, "afsnc")
else:  # the C++ diagram, built (and run)
    loop = benchmark.CppLoop(sc)
    loop.run(Simulator(loop.diagram))
"""

CASES = (
    "loop/smc",
    "loop/nnsmc",
    "loop/nnsmac",
    "loop/afsnc",
    "loop/afsnc-numpy",
    "loop/cpp",
    "simulate/afsnc",
    "simulate/cpp",
)


# The .pyc files are written (and then read), as on a user's machine.
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
ENV["PYTHONHASHSEED"] = "0"


def count(script, case, duration):
    """Instructions of one run of ``case`` (callgrind's total)."""
    proc = subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            "--callgrind-out-file=/dev/null",
            sys.executable,
            script,
            case,
            str(duration),
        ],
        capture_output=True,
        text=True,
        check=True,
        env=ENV,
    )
    return int(re.search(r"Collected : (\d+)", proc.stderr).group(1))


def measure(log=print, cases=CASES):
    """Per-sample and start-up counts of ``cases``; returns the results dict (ratios
    need ``loop/cpp`` and ``simulate/cpp`` among them)."""
    bench = str(Path(__file__).resolve().parent)
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as f:
        f.write(CASE_CODE.format(bench=bench))
        script = f.name
    # Once natively first: a run that compiles .pyc files (the first after a change of
    # the sources) costs tens of millions of instructions more than the next.
    for case in ("import-pydrake", "import", *cases):
        subprocess.run(
            [sys.executable, script, case, "0.01"], check=True, capture_output=True, env=ENV
        )
    base = count(script, "import", 0.0)
    package = base - count(script, "import-pydrake", 0.0)
    log(f"{'import':16s} the package (and the benchmark's module) {package / 1e6:8.1f} M")
    out = {"import-package": {"instructions": package}}
    for case in cases:
        short, long = count(script, case, 2.0), count(script, case, 10.0)
        per_sample = (long - short) / 1600
        startup = short - 400 * per_sample - base
        out[case] = {
            "per_sample": per_sample,
            "startup": startup,
            "run20s": startup + 4000 * per_sample,
        }
        log(f"{case:16s} {per_sample:10.0f} per sample, start-up {startup / 1e6:8.1f} M")
    Path(script).unlink()
    for case, c in out.items():
        if case == "import-package":
            continue
        cpp = "loop/cpp" if case.startswith("loop/") else "simulate/cpp"
        if cpp not in out:
            continue
        if case.startswith("loop/"):
            c["ratio_to_cpp"] = c["per_sample"] / out["loop/cpp"]["per_sample"]
        else:
            c["ratio_to_cpp"] = c["run20s"] / out["simulate/cpp"]["run20s"]
    return out


def main(argv=None):
    """Measures the cases and writes the JSON file.

    Args:
        argv: the command-line arguments (None: ``sys.argv[1:]``).
    """
    from importlib.metadata import version

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="JSON file to write")
    parser.add_argument(
        "--cases", nargs="+", default=list(CASES), choices=CASES, help="cases to run (all)"
    )
    args = parser.parse_args(argv)
    cases = tuple(args.cases)
    res = {
        "python": platform.python_version(),
        "drake": version("drake"),
        "cases": measure(cases=cases),
    }
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.out}")
    for case, c in res["cases"].items():
        if "ratio_to_cpp" in c:
            print(f"{case:16s} ratio to C++ {c['ratio_to_cpp']:.3f}")


if __name__ == "__main__":
    main()
