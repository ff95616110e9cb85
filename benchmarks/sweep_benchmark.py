#!/usr/bin/env python3
"""Wall time of a sweep, serial against parallel, and a sweep killed midway and resumed.

Not a test: run it by hand (docs/PERFORMANCE.md)::

    python benchmarks/sweep_benchmark.py [--sweep benchmarks/sweep200.yaml]
        [--repeats 3] [--kill-after 2.5] [--no-dask] [--out benchmarks/sweep_results.json]

Each sweep is the ``afsnc-drake sweep`` command in its own process: ``--workers 1``
(serial, in-process) and ``--workers 2`` (the process pool), alternating, ``--repeats``
times each (the machine is shared: the medians are reported, and every time is kept),
then ``--backend dask`` once (a local
Dask cluster with 2 workers; skipped without the ``distributed`` extra or with
``--no-dask``), and one pool sweep killed with SIGKILL after ``--kill-after`` seconds and
then run again with ``--resume``. It prints and writes: the sweep's own wall time and
the process's, the parallel efficiency (serial / (2 x parallel)), how many runs were on
disk after the kill and how many the resume ran, and whether every record of the
parallel, Dask and resumed sweeps has the serial sweep's RMS and every id exactly once.
"""

import argparse
import importlib.util
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DONE = re.compile(r"(\d+) runs done now \((\d+) before\) of (\d+) in ([\d.]+) s")


def loadavg():
    return os.getloadavg()[0]


def sweep(sweep_file, out, *extra):
    """Runs one sweep to the end; returns its record (sweep and process wall times)."""
    cmd = [
        sys.executable,
        "-m",
        "afsnc_drake.cli.app",
        "sweep",
        str(sweep_file),
        "--out",
        str(out),
        "--no-progress",
        *extra,
    ]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"sweep failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stderr}")
    m = DONE.search(proc.stdout)
    return {
        "process_wall_s": wall,
        "sweep_wall_s": float(m.group(4)),
        "done_now": int(m.group(1)),
        "done_before": int(m.group(2)),
        "total": int(m.group(3)),
    }


def records(out):
    lines = (Path(out) / "results.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def compare(recs, reference):
    """Ids unique and complete, and every RMS equal to the reference sweep's."""
    ref = {r["id"]: r["metrics"]["rms"] for r in reference}
    ids = [r["id"] for r in recs]
    return {
        "records": len(recs),
        "unique_ids": len(set(ids)),
        "same_ids_as_serial": set(ids) == set(ref),
        "rms_equal_to_serial": all(r["metrics"]["rms"] == ref[r["id"]] for r in recs),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default=str(REPO / "benchmarks" / "sweep200.yaml"))
    ap.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="serial and pool sweeps, alternating, each this many times",
    )
    ap.add_argument(
        "--kill-after",
        type=float,
        default=2.5,
        help="seconds before the SIGKILL of the interrupted sweep",
    )
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask backend")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "sweep_results.json"))
    args = ap.parse_args(argv)
    res = {
        "sweep": args.sweep,
        "nproc": os.cpu_count(),
        "load_before": loadavg(),
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
    }
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs = {"serial": [], "pool": []}
        for rep in range(args.repeats):
            for name, workers in (("serial", "1"), ("pool", "2")):
                out = tmp / f"{name}{rep}"
                runs[name].append(sweep(args.sweep, out, "--workers", workers))
                print(
                    f"{name} ({workers} worker(s)) {rep + 1}/{args.repeats}: "
                    f"{runs[name][-1]['sweep_wall_s']:.1f} s sweep, "
                    f"{runs[name][-1]['process_wall_s']:.1f} s process",
                    flush=True,
                )
        serial = records(tmp / "serial0")
        for name in runs:
            res[name] = {
                key: statistics.median(r[key] for r in runs[name])
                for key in ("sweep_wall_s", "process_wall_s")
            }
            res[name]["runs"] = runs[name]
        res["pool"].update(compare(records(tmp / "pool0"), serial))
        res["serial"]["repeat_runs_equal"] = all(
            compare(records(tmp / f"serial{r}"), serial)["rms_equal_to_serial"]
            for r in range(args.repeats)
        )
        res["efficiency"] = {
            "sweep": res["serial"]["sweep_wall_s"] / (2 * res["pool"]["sweep_wall_s"]),
            "process": res["serial"]["process_wall_s"] / (2 * res["pool"]["process_wall_s"]),
        }
        if not args.no_dask and importlib.util.find_spec("distributed"):
            res["dask"] = sweep(args.sweep, tmp / "dask", "--backend", "dask", "--workers", "2")
            res["dask"].update(compare(records(tmp / "dask"), serial))
            print(
                f"dask, 2 workers: {res['dask']['sweep_wall_s']:.1f} s sweep, "
                f"{res['dask']['process_wall_s']:.1f} s process",
                flush=True,
            )
        kill_dir = tmp / "killed"
        cmd = [
            sys.executable,
            "-m",
            "afsnc_drake.cli.app",
            "sweep",
            args.sweep,
            "--out",
            str(kill_dir),
            "--no-progress",
            "--workers",
            "2",
        ]
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(args.kill_after)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        time.sleep(1.0)  # the orphaned workers notice and exit
        on_disk = len(records(kill_dir))
        left = subprocess.run(
            ["pgrep", "-f", str(kill_dir)], capture_output=True, text=True
        ).stdout.split()
        resumed = sweep(args.sweep, kill_dir, "--workers", "2", "--resume")
        res["killed"] = {
            "kill_after_s": args.kill_after,
            "records_after_kill": on_disk,
            "processes_left_after_kill": len(left),
            "resume": resumed,
            **compare(records(kill_dir), serial),
        }
        print(
            f"killed after {args.kill_after:g} s: {on_disk} runs on disk, "
            f"{len(left)} processes left; --resume ran {resumed['done_now']} "
            f"({resumed['done_before']} before)",
            flush=True,
        )
    res["load_after"] = loadavg()
    e = res["efficiency"]
    print(
        f"medians: serial {res['serial']['sweep_wall_s']:.1f} s sweep "
        f"({res['serial']['process_wall_s']:.1f} s process), pool "
        f"{res['pool']['sweep_wall_s']:.1f} s ({res['pool']['process_wall_s']:.1f} s)"
    )
    print(f"parallel efficiency on 2 cores: {e['sweep']:.2f} (sweep), {e['process']:.2f} (process)")
    for name in ("pool", "dask", "killed"):
        if name in res:
            r = res[name]
            print(
                f"{name}: {r['records']} records, {r['unique_ids']} unique ids, "
                f"same ids as serial: {r['same_ids_as_serial']}, "
                f"RMS equal to serial: {r['rms_equal_to_serial']}"
            )
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
