"""Faults injected into ``afsnc-drake tune`` and ``evaluate`` (docs/ROBUSTNESS.md section 4,
the tune/evaluate fault table): a full or read-only disk at several writes, a damaged
journal or manifest, an edited training file, SIGTERM; each case run as its own process
against a code root, then resumed without the fault.

Usage::

    python benchmarks/study_faults.py --root . --json benchmarks/study_faults.json
    python benchmarks/study_faults.py --root /path/to/older/checkout --json before.json
    python benchmarks/study_faults.py --table before.json benchmarks/study_faults.json

A write fault replaces ``afsnc_drake.files.outputs._atomic_write`` (every JSON, YAML, PNG
and npz the studies write goes through it) or ``open`` of the journal in append mode, in
the child process only, with one that raises ``OSError(errno)`` from the k-th call on.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TRAIN = """duration: 3.0
initial_state: {q: [0.12, 0.0], v: [0.0, 0.0]}
reference:
  {amplitude: [0.15, 0.08], frequency: [0.8, 0.6], phase: [1.0, 0.3], offset: [0.05, -0.05]}
"""
TUNE = (
    "budget: 3\nbatch: 1\nstartup_trials: 1\nseed: 1\nspace: {smc: [k1]}\n"
    "training:\n  scenarios: [train.yaml]\n  seeds: [0]\n"
)
SUITE = "scenarios: [train.yaml]\nduration: 0.5\ncontrollers: [smc]\n"

#: Child-process prelude: the fault, then the command line.
PRELUDE = """
import builtins, errno, os, sys
from afsnc_drake.files import outputs
FAULT, AFTER = {fault!r}, {after}
if FAULT in ("ENOSPC", "EROFS"):
    real = outputs._atomic_write
    n = [0]
    def write(path, fill):
        n[0] += 1
        if n[0] > AFTER:
            code = getattr(errno, FAULT)
            raise OSError(code, os.strerror(code), str(path))
        return real(path, fill)
    outputs._atomic_write = write
elif FAULT == "journal-ENOSPC":
    real_open = builtins.open
    def guarded(file, mode="r", *a, **k):
        if str(file).endswith("trials.jsonl") and "a" in mode:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(file))
        return real_open(file, mode, *a, **k)
    builtins.open = guarded
from afsnc_drake.cli.app import main
sys.exit(main(sys.argv[1:]))
"""


def _run(root, folder, args, fault=None, after=0, term_after=None):
    env = {**os.environ, "PYTHONPATH": str(root)}
    code = PRELUDE.format(fault=fault, after=after)
    cmd = [sys.executable, "-c", code, *args]
    proc = subprocess.Popen(
        cmd, cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    if term_after is not None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None and not term_after(folder):
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        proc.kill()
        return "hang", ""
    lines = err.decode(errors="replace").strip().splitlines()
    tb = any("Traceback" in line for line in lines)
    shown = [line for line in lines if line.startswith("afsnc-drake: ")]
    last = (shown[-1] if shown else (lines[-1] if lines else "")).replace(str(folder), "DIR")
    return proc.returncode, ("traceback: " if tb else "") + last[:160]


def _trials(out):
    path = out / "trials.jsonl"
    if not path.exists():
        return None
    keys = set()
    for line in path.read_text().splitlines():
        try:
            t = json.loads(line)
            keys.add((t["controller"], t["number"], json.dumps(t["params"])))
        except (ValueError, KeyError, TypeError):
            keys.add(("garbled", line[:20], ""))
    return keys


TUNE_ARGS = ["tune", "tune.yaml", "--out", "out", "--workers", "1", "--no-progress"]
EVAL_ARGS = ["evaluate", "suite.yaml", "--out", "out", "--seeds", "2", "--workers", "1",
             "--no-progress", "--no-figures"]  # fmt: skip


def _garble_line(folder):
    path = folder / "out" / "trials.jsonl"
    lines = path.read_text().splitlines()
    lines[0] = lines[0][:20] + "#" + lines[0][40:]
    path.write_text("\n".join(lines) + "\n")


def _first_round_done(folder):
    return (folder / "out" / "trials.jsonl").is_file()


CASES = [
    # (study, fault description, setup before the faulty run (or None), fault, after, term)
    ("tune", "disk full (ENOSPC) at the first write (tune.json)", None, "ENOSPC", 0, None),
    ("tune", "disk full at the 3rd write (in round 0's sweep)", None, "ENOSPC", 2, None),
    ("tune", "disk full at the 8th write (a later round)", None, "ENOSPC", 7, None),
    ("tune", "read-only (EROFS) at the first write", None, "EROFS", 0, None),
    ("tune", "disk full when a trial is appended to trials.jsonl", None, "journal-ENOSPC", 0, None),
    ("tune", "SIGTERM after the first trial", None, None, 0, _first_round_done),
    ("tune", "a garbled trials.jsonl line, then --resume", "garble", None, 0, None),
    ("tune", "a garbled round.json, then --resume", "round", None, 0, None),
    ("tune", "a garbled tune.json, then --resume", "manifest", None, 0, None),
    ("tune", "trials.jsonl deleted, then --resume", "delete", None, 0, None),
    ("tune", "the training scenario edited, then --resume", "edit", None, 0, None),
    ("evaluate", "disk full (ENOSPC) at the first write (evaluate.json)", None, "ENOSPC", 0, None),
    ("evaluate", "disk full at the 4th write (in a sweep)", None, "ENOSPC", 3, None),
    ("evaluate", "read-only (EROFS) at the first write", None, "EROFS", 0, None),
    ("evaluate", "a garbled evaluate.json, then --resume", "manifest", None, 0, None),
]


def run_case(root, study, setup, fault, after, term, reference):
    folder = Path(tempfile.mkdtemp(prefix="study-faults-"))
    try:
        (folder / "train.yaml").write_text(TRAIN)
        (folder / "tune.yaml").write_text(TUNE)
        (folder / "suite.yaml").write_text(SUITE)
        args = TUNE_ARGS if study == "tune" else EVAL_ARGS
        if setup is not None:  # a finished study, damaged, then resumed
            if setup == "edit":
                _run(root, folder, args, term_after=_first_round_done)
            else:
                _run(root, folder, args)
            out = folder / "out"
            if setup == "garble":
                _garble_line(folder)
            elif setup == "round":
                (out / "rounds" / "r001" / "round.json").write_text("{garbled")
            elif setup == "manifest":
                (out / ("tune.json" if study == "tune" else "evaluate.json")).write_text("{x")
            elif setup == "delete":
                (out / "trials.jsonl").unlink()
            elif setup == "edit":
                (folder / "train.yaml").write_text(TRAIN.replace("0.12", "0.10"))
            status, line = _run(root, folder, [*args, "--resume"])
        else:
            status, line = _run(root, folder, args, fault, after, term)
        left = sorted(str(p.relative_to(folder)) for p in folder.rglob("*.tmp"))
        left += sorted(p.name for p in folder.iterdir() if ".staging-" in p.name)
        resumed, rline = _run(root, folder, [*args, "--resume"])
        if study == "tune":
            same = _trials(folder / "out") == reference
            result = (
                f"resume: exit {resumed}; trials {'= ' if same else '!= '}an undisturbed tune's"
            )
        else:
            ok = (folder / "out" / "table.json").is_file()
            result = f"resume: exit {resumed}; table.json {'written' if ok else 'missing'}"
        if resumed not in (0,):
            result += f" ({rline})"
        return {
            "status": status,
            "line": line,
            "left": left,
            "resume": result,
        }
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _cell(row):
    text = f"exit {row['status']}" if row["status"] != "hang" else "hang"
    if row["line"]:
        text += f": `{row['line'].replace('|', '/')}`"
    if row["left"]:
        text += f"; left {', '.join(row['left'])}"
    return text + f"; {row['resume']}"


def table(before_path, after_path):
    """The Markdown table of docs/ROBUSTNESS.md: fault, before, after."""
    before = {
        (r["study"], r["fault"]): r for r in json.loads(Path(before_path).read_text())["rows"]
    }
    lines = ["| study | fault | before | after |", "| --- | --- | --- | --- |"]
    for row in json.loads(Path(after_path).read_text())["rows"]:
        old = before.get((row["study"], row["fault"]))
        lines.append(
            f"| {row['study']} | {row['fault']} | {_cell(old) if old else '-'} | {_cell(row)} |"
        )
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=str(Path(__file__).resolve().parents[1]))
    parser.add_argument("--json", default=None)
    parser.add_argument("--table", nargs=2, metavar=("BEFORE", "AFTER"), default=None)
    args = parser.parse_args()
    if args.table:
        print(table(*args.table))
        return
    root = Path(args.root).resolve()
    folder = Path(tempfile.mkdtemp(prefix="study-faults-ref-"))
    (folder / "train.yaml").write_text(TRAIN)
    (folder / "tune.yaml").write_text(TUNE)
    _run(root, folder, TUNE_ARGS)
    reference = _trials(folder / "out")
    shutil.rmtree(folder, ignore_errors=True)
    rows = []
    for study, what, setup, fault, after, term in CASES:
        row = {"study": study, "fault": what}
        row.update(run_case(root, study, setup, fault, after, term, reference))
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"root": str(root), "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
