"""Mutation testing of the modules whose output people read (docs/TESTING.md).

Run from the repository root, after ``pip install -e ".[test,mutation]"``::

    python tests/mutation.py                  # a fresh run: about 22 minutes on 2 cores
    python tests/mutation.py --keep           # reuse build/mutants (only changed code reruns)
    python tests/mutation.py --report-only    # print the last run's score again
    python tests/mutation.py --diffs          # also print each surviving mutant's diff

mutmut's settings (the modules it mutates, what it leaves out, the test files each
mutant may run) are in ``[tool.mutmut]`` of pyproject.toml; this script adds the scope
below (which functions of loop/simulation.py and sweep/summary.py count) and prints the score
per module: killed / (all mutants in scope), where a timeout counts as killed and a mutant no
selected test reaches ("no tests") as survived.
"""

import argparse
import fnmatch
import json
import os
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MUTANTS = REPO / "build" / "mutants"

#: module -> glob patterns of mutmut's mutant names that count. mutmut names a mutant of
#: function f of module m ``m.x_f__mutmut_K`` and of method C.f ``m.xǁCǁf__mutmut_K``.
SCOPE = {
    # The plain functions of the math (its only Python form; the compiled step is C).
    "surfaces": [
        "afsnc_drake.core.surfaces.x_sig__mutmut_*",
        "afsnc_drake.core.surfaces.x_sig_rate__mutmut_*",
        "afsnc_drake.core.surfaces.x_linear_surface__mutmut_*",
        "afsnc_drake.core.surfaces.x_fast_surface__mutmut_*",
    ],
    "rbf": [
        "afsnc_drake.core.rbf.x_rbf_centers__mutmut_*",
        "afsnc_drake.core.rbf.x_rbf_features__mutmut_*",
        "afsnc_drake.core.rbf.x_network_input__mutmut_*",
        "afsnc_drake.core.rbf.x_weight_update__mutmut_*",
    ],
    "laws": [
        "afsnc_drake.core.laws.x_switching__mutmut_*",
        "afsnc_drake.core.laws.x_sliding_torque__mutmut_*",
        "afsnc_drake.core.laws.x_xi_update__mutmut_*",
    ],
    "metrics": ["afsnc_drake.core.metrics.*"],
    "outputs": ["afsnc_drake.files.outputs.*"],
    # The log writing: SimulationResult (arrays, save) and _collect.
    "simulation": [
        "afsnc_drake.loop.simulation.xǁSimulationResultǁ*",
        "afsnc_drake.loop.simulation.x__collect__mutmut_*",
    ],
    # The sweep summary.
    "sweep": [
        "afsnc_drake.studies.sweep.summary.x_summarize__mutmut_*",
        "afsnc_drake.studies.sweep.summary.x_write_summary__mutmut_*",
        "afsnc_drake.studies.sweep.summary.x__fmt__mutmut_*",
    ],
}

KILLED = {1: "killed", 3: "killed", 36: "timeout", 24: "timeout", -24: "timeout", 152: "timeout"}


def _status(code):
    if code in KILLED:
        return KILLED[code]
    return {0: "survived", 5: "no tests", 33: "no tests", None: "not checked"}.get(
        code, f"exit {code}"
    )


def _patterns():
    return [p for patterns in SCOPE.values() for p in patterns]


def collect():
    """Mutant name -> status, over the scope, from mutmut's .meta files."""
    out = {}
    for meta in sorted((MUTANTS / "afsnc_drake").glob("*.py.meta")):
        data = json.loads(meta.read_text())
        for name, code in data["exit_code_by_key"].items():
            if any(fnmatch.fnmatchcase(name, p) for p in _patterns()):
                out[name] = _status(code)
    return out


def module_of(name):
    for module, patterns in SCOPE.items():
        if any(fnmatch.fnmatchcase(name, p) for p in patterns):
            return module
    return None


def report(statuses, diffs=False):
    """Prints the score per module and the surviving mutants; returns the table rows."""
    rows = []
    print("| module | mutants | killed | survived | no tests | other | score |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for module in SCOPE:
        c = Counter(s for n, s in statuses.items() if module_of(n) == module)
        total = sum(c.values())
        killed = c["killed"] + c["timeout"]
        other = total - killed - c["survived"] - c["no tests"]
        score = 100.0 * killed / total if total else float("nan")
        rows.append((module, total, killed, c["survived"], c["no tests"], other, score))
        print(
            f"| {module} | {total} | {killed} | {c['survived']} | {c['no tests']} | {other} "
            f"| {score:.1f} % |"
        )
    alive = sorted(n for n, s in statuses.items() if s not in ("killed", "timeout"))
    print(f"\n{len(alive)} mutants not killed:")
    for name in alive:
        print(f"  {name}: {statuses[name]}")
        if diffs:
            shown = subprocess.run(
                [sys.executable, "-m", "mutmut", "show", name],
                cwd=REPO,
                capture_output=True,
                text=True,
            ).stdout
            lines = [ln for ln in shown.splitlines() if ln[:1] in "+-" and ln[:3] not in "+++---"]
            for ln in lines:
                print(f"      {ln}")
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", action="store_true", help="reuse build/mutants")
    parser.add_argument("--report-only", action="store_true", help="do not run mutmut")
    parser.add_argument("--diffs", action="store_true", help="print survivors' diffs")
    parser.add_argument("--max-children", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    os.chdir(REPO)
    if not args.report_only:
        if not args.keep:
            shutil.rmtree(MUTANTS, ignore_errors=True)
        cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(args.max_children)]
        done = subprocess.run(cmd + _patterns(), stdout=subprocess.DEVNULL)
        if done.returncode != 0:
            print(f"mutmut run failed (exit {done.returncode})", file=sys.stderr)
            return done.returncode
    report(collect(), diffs=args.diffs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
