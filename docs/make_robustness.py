"""The robustness study of docs/ROBUSTNESS.md: the bad inputs tried (and the message each
gets from the command line), the same inputs classified before and after issue #12, the
divergence of the paper-printed gains, a fault study (each controller under each fault,
with the paper's laws and with the robust adaptation of THEORY.md section 10), the sweep
fault injection and worker memory, and the generated test's counts.

Regenerate the tables of the doc with::

    python docs/make_robustness.py --doc docs/ROBUSTNESS.md [--jobs 2]

which replaces the text between the ``<!-- begin:NAME -->`` / ``<!-- end:NAME -->``
markers of the doc (``bad-inputs``, ``cli-mistakes``, ``fuzz``, ``divergence``,
``faults``, ``faults-robust``, ``faults-ablation``, ``leakage-bound``, ``noise-seeds``,
``survey``, ``sweep-faults``, ``sweep-memory``, ``generated-test``) and leaves the rest.
Three sections are read from files that their own commands write (they take minutes and
use both cores): ``sweep-faults`` and ``sweep-memory`` from
``benchmarks/sweep_faults.json`` (``python benchmarks/sweep_faults.py --json
benchmarks/sweep_faults.json``), ``generated-test`` from ``benchmarks/fuzz_results.json``
(``python benchmarks/fuzz_cli.py --json benchmarks/fuzz_results.json``); their "before"
columns, and the survey's, come from ``benchmarks/robustness_before.json`` (the same
commands on the code before issue #12). The long-horizon drift study has its own script
(docs/make_drift_study.py).
"""

import argparse
import concurrent.futures
import contextlib
import dataclasses
import io
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# The bad inputs are the test suite's own (tests/helpers/bad_inputs.py).
sys.path.insert(0, str(ROOT / "tests"))

from helpers.bad_inputs import (
    BAD_INPUTS,
    CLI_MISTAKES,
    FUZZ_FIELDS,
    FUZZ_VALUES,
    _nested_yaml,
    try_bad_input,
)

from afsnc_drake.core.kinds import paper_kinds
from afsnc_drake.errors import ConfigError, SimulationDiverged

#: The paper's four kinds, in its order (the registry's other kinds are not in these studies).
PAPER_KINDS = paper_kinds()

#: A run "held" when it did not diverge and, over the last :data:`FINAL_WINDOW` seconds,
#: the RMS tracking error of every joint is <= this (rad): 20% of the 0.1 rad amplitude of
#: the reference (above it the arm is not tracking).
HOLD_TOLERANCE = 0.02
#: Length (s) of the final window that decides "held".
FINAL_WINDOW = 5.0


def cli_mistake_table():
    """The markdown table of :data:`CLI_MISTAKES`: command, exit status, message."""
    from afsnc_drake.cli.app import main

    rows = ["| mistake | command | exit | message (stderr) |", "| --- | --- | --- | --- |"]
    for what, argv in CLI_MISTAKES:
        with tempfile.TemporaryDirectory() as folder:
            (Path(folder) / "taken").write_text("a file")
            args = [a.replace("{dir}", folder) for a in argv]
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                try:
                    status = main(args)
                except SystemExit as exc:
                    status = exc.code
            text = err.getvalue().strip().replace(folder, "DIR")
        shown = " ".join(argv).replace("{dir}", "DIR")
        rows.append(
            f"| {what} | `afsnc-drake {shown}` | {status} | `{text.replace('|', chr(92) + '|')}` |"
        )
    return "\n".join(rows)


#: The fuzz of :func:`fuzz_table`: scenario fields and the YAML values tried on each.


def fuzz_table(fields=FUZZ_FIELDS, values=FUZZ_VALUES, duration=0.05):
    """Every value of ``values`` in every field of ``fields`` (one at a time, runs of
    ``duration`` s), through ``afsnc-drake run``: how many were refused (exit 2) naming
    the field, ran (0), diverged (3), or escaped as an exception (a traceback).

    Args:
        fields: dotted scenario field paths.
        values: YAML texts of the values.
        duration: simulated time of each run (s).

    Returns:
        (markdown summary, list of the scenarios whose exit-2 message does not name the
        field, list of those that raised).
    """
    from afsnc_drake.cli.app import main

    counts = {0: 0, 2: 0, 3: 0, "exception": 0}
    unnamed, raised = [], []
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.yaml"
        for field, value in ((f, v) for f in fields for v in values):
            text = _nested_yaml(field, value)
            if field != "duration":
                text = f"duration: {duration}\n" + text
            path.write_text(text)
            err = io.StringIO()
            try:
                with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                    status = main(["run", str(path), "--out", f"{folder}/out"])
            except Exception as exc:  # a traceback would have escaped
                counts["exception"] += 1
                raised.append(f"{field} = {value}: {type(exc).__name__}: {exc}"[:200])
                continue
            counts[status] = counts.get(status, 0) + 1
            line = err.getvalue().strip()
            if status == 2 and f" {field}: " not in line and ": scenario: " not in line:
                unnamed.append(f"{field} = {value}: `{line}`")
    total = sum(counts.values())
    summary = (
        f"{len(fields)} fields x {len(values)} values = {total} scenarios "
        f"(values: {', '.join(f'`{v}`' for v in values)}): "
        f"**{counts[2]} refused** with exit 2, **{counts[0]} ran**, "
        f"**{counts[3]} diverged** (exit 3), **{counts['exception']} tracebacks**. "
        f"Refusals whose message names another field: {len(unnamed)}."
    )
    if unnamed:
        summary += "\n\n" + "\n".join(f"- {u}" for u in unnamed)
    if raised:
        summary += "\n\nTracebacks:\n\n" + "\n".join(f"- {r}" for r in raised)
    return summary, unnamed, raised


#: What a bad input's outcome is called in the survey (:func:`survey_bad_inputs`).
OUTCOMES = (
    "refused, names the field",  # exit 2, one line naming the field (the contract)
    "warned, names the field",  # exit 0 with a one-line warning (cases that may run)
    "refused, misleading",  # exit 2, but another field or more than one line
    "ran silently",  # exit 0 where the contract asks for a refusal or a warning
    "reported as diverged",  # exit 3 for an input the checks should have refused
    "traceback",  # an exception escaped (or an exit status outside 0, 2, 3)
    "hang",  # still running after the timeout
)


def classify(case, status, err, timed_out):
    """The outcome of one bad input (one of :data:`OUTCOMES`).

    Args:
        case: the ``BadInput``.
        status: the exit status (None if it timed out).
        err: its stderr.
        timed_out: whether it was stopped at the timeout.
    """
    if timed_out:
        return "hang"
    if "Traceback" in err or status not in (0, 2, 3):
        return "traceback"
    lines = [line for line in err.splitlines() if line.strip()]
    names = f"afsnc-drake: error: {case.field}: "
    if status == 3:
        return "reported as diverged"
    if case.expect == 0 and status == 0:
        warned = [line for line in lines if line.startswith("afsnc-drake: warning: ")]
        ok = len(warned) == 1 and f" {case.field}: " in warned[0]
        return "warned, names the field" if ok else "ran silently"
    if status == 0:
        return "ran silently"
    if len(lines) == 1 and lines[0].startswith(names):
        return "refused, names the field"
    return "refused, misleading"


def survey_bad_inputs(cases=None, timeout=60.0, pythonpath=None, memory_limit=4 << 30):
    """Runs every bad input as its own ``python -m afsnc_drake`` process (so that a hang
    is stopped at ``timeout`` and a run that allocates without bound is stopped by an
    address-space limit) and classifies the outcome.

    Args:
        cases: the ``BadInput`` list (default: ``BAD_INPUTS``).
        timeout: seconds after which a case counts as a hang and is killed.
        pythonpath: the folder ``afsnc_drake`` is imported from (default: the installed
            package); pointing it at a checkout of older code measures that code.
        memory_limit: RLIMIT_AS of each process (bytes).

    Returns:
        A list of dicts: ``what``, ``field``, ``status``, ``outcome``, ``stderr`` (its
        last line, folder names replaced by DIR), ``seconds``.
    """
    import os
    import resource
    import subprocess
    import time

    from helpers.bad_inputs import bad_input_argv

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
        os.setsid()

    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    rows = []
    for case in cases if cases is not None else BAD_INPUTS:
        with tempfile.TemporaryDirectory() as folder:
            argv = bad_input_argv(case, folder)
            t0 = time.perf_counter()
            proc = subprocess.Popen(
                [sys.executable, "-m", "afsnc_drake", *argv],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                env=env,
                cwd=folder,
                preexec_fn=limit,
            )
            try:
                _, err = proc.communicate(timeout=timeout)
                timed_out = False
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, 9)
                _, err = proc.communicate()
                timed_out = True
            seconds = time.perf_counter() - t0
            text = err.decode(errors="replace")
            lines = [line for line in text.splitlines() if line.strip()]
            last = lines[-1] if lines else ""
            last = last.replace(str(Path(folder).resolve()), "DIR").replace(folder, "DIR")
            rows.append(
                {
                    "what": case.what,
                    "field": case.field,
                    "status": None if timed_out else proc.returncode,
                    "outcome": classify(case, proc.returncode, text, timed_out),
                    "stderr": last[:300],
                    "seconds": round(seconds, 2),
                }
            )
            print(f"{rows[-1]['outcome']:26s} {case.what}", file=sys.stderr, flush=True)
    return rows


def _shown_input(case, limit=90):
    """The input column of a bad input: its YAML (cut when long) and extra arguments."""
    yaml = case.yaml.strip().replace("\n", " ↵ ")
    if len(yaml) > limit:
        yaml = yaml[: limit - 25] + f"... ({len(case.yaml)} characters)"
    text = f"`{yaml}`" if yaml else "(empty file)"
    if case.command != "run":
        text = f"{case.command}: {text}"
    if case.args:
        shown = " ".join(a if a else "''" for a in case.args).replace("{dir}", "DIR")
        text += f" with `{shown}`"
    return text.replace("|", "\\|")


def bad_input_table():
    """The markdown table of :data:`BAD_INPUTS`: input, exit status, message (run in this
    process)."""
    rows = [
        "| bad input | input (scenario YAML, or sweep YAML; options) | exit | message "
        "(stderr, one line) |",
        "| --- | --- | --- | --- |",
    ]
    for case in BAD_INPUTS:
        with tempfile.TemporaryDirectory() as folder:
            status, err, _ = try_bad_input(case, folder)
            err = err.strip().replace(str(Path(folder).resolve()), "DIR")
            err = err.replace(folder, "DIR").replace(str(Path.cwd()), ".")
        err = " ↵ ".join(line[:300] for line in err.splitlines())
        rows.append(
            f"| {case.what} | {_shown_input(case)} | {status} | "
            f"`{err.replace('|', chr(92) + '|')}` |"
        )
    return "\n".join(rows)


def _counts(rows):
    from collections import Counter

    counts = Counter(r["outcome"] for r in rows)
    return ", ".join(f"{counts[o]} {o}" for o in OUTCOMES if counts[o])


def survey_table(before_rows, after_rows):
    """Before / after of every bad input whose outcome changed (the survey's classes), and
    the counts of each outcome over all of them.

    Args:
        before_rows: :func:`survey_bad_inputs` of the code before issue #12.
        after_rows: the same of the current code.
    """
    before = {r["what"]: r for r in before_rows}
    lines = [
        f"All {len(after_rows)} bad inputs, each in its own process (timeout 60 s):",
        "",
        f"- before: {_counts(before_rows)};",
        f"- after: {_counts(after_rows)}.",
        "",
        "| bad input | before | after |",
        "| --- | --- | --- |",
    ]
    for row in after_rows:
        old = before.get(row["what"])
        if old is None or old["outcome"] == row["outcome"] == "refused, names the field":
            continue
        detail = f" (`{old['stderr'][:120]}`)" if old["outcome"] != "hang" and old["stderr"] else ""
        lines.append(
            f"| {row['what']} | {old['outcome']}{detail.replace('|', chr(92) + '|')} | "
            f"{row['outcome']} |"
        )
    return "\n".join(lines)


def sweep_fault_table(before, after):
    """Before / after of each sweep fault of benchmarks/sweep_faults.py.

    Args:
        before: its JSON on the code before issue #12.
        after: its JSON on the current code.
    """

    def cell(row):
        if row is None:
            return "-"
        text = f"{row['outcome']}; runs on disk {row.get('runs_on_disk')} ({row.get('records')})"
        if row.get("stderr"):
            text += f": `{row['stderr'][:160]}`"
        return text.replace("|", "\\|")

    lines = ["| fault | before | after |", "| --- | --- | --- |"]
    for name, row in after.items():
        if name == "memory":
            continue
        lines.append(f"| {row['doc']} | {cell(before.get(name))} | {cell(row)} |")
    return "\n".join(lines)


def memory_table(before, after):
    """The worker memory over the structure-changing sweep, before and after."""
    lines = [
        "| code | runs | worker processes | peak RSS of a worker (MB) | largest RSS at 25 / 50 / "
        "75 / 100% of the runs (MB) | wall (s) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for label, data in (("before", before), ("after", after)):
        row = data.get("memory")
        if row is None:
            continue
        quarters = " / ".join(f"{q:.0f}" for q in row["rss_at_quarters_mb"] if q is not None)
        lines.append(
            f"| {label} | {row['runs_on_disk']} | {row['worker_processes']} | "
            f"{row['peak_worker_rss_mb']:.0f} | {quarters} | {row['wall_s']:.0f} |"
        )
    return "\n".join(lines)


def generated_test_summary(result):
    """The generated test's counts (benchmarks/fuzz_cli.py's JSON)."""
    outcomes = result["outcomes"]
    lines = [
        f"{result['documents']} documents (seed {result['seed']}, {result['wall_s']:.0f} s):",
        "",
        "| command | outcome | documents |",
        "| --- | --- | --- |",
    ]
    for key, count in outcomes.items():
        command, outcome = key.split(" ", 1)
        lines.append(f"| {command} | {outcome} | {count} |")
    broken = result.get("broken", [])
    lines += ["", f"Documents that broke the contract: {len(broken)}."]
    for b in broken[:10]:
        lines.append(f"- {b['command']} {b['outcome']}: `{b['detail'][:200]}`")
    return "\n".join(lines)


# --- divergence ---------------------------------------------------------------------------
def divergence_table():
    """The paper-printed gains (r = 5/3, phi2 = 3000) at their 0.5 ms and at 5 ms."""
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.loop.simulation import simulate

    rows = ["| scenario | T | result |", "| --- | --- | --- |"]
    for T in (0.0005, 0.005):
        scenario = load_scenario("paper-printed")
        scenario.control_period = T
        scenario.duration = 5.0
        try:
            result = simulate(scenario, "afsnc")
            m = result.metrics
            text = (
                f"ran 5 s: rms_late {_fmt(m['rms_late'])} rad, peak tau "
                f"{_fmt(m['peak_tau'], '.1f')} N m"
            )
        except SimulationDiverged as exc:
            text = f"`{str(exc).replace('|', chr(92) + '|')}`"
        rows.append(f"| paper-printed, afsnc | {T * 1e3:g} ms | {text} |")
    return "\n".join(rows)


# --- the discrete-time bound of the leak -------------------------------------------------
#: The cases of :func:`leakage_bound_table`: (controller, leakage, sigma_w, the actuator
#: limit or None, duration in s). With T = 5 ms and q = 20, T q rho < 2 means rho < 20.
LEAKAGE_BOUND_CASES = (
    ("nnsmac", "sigma", 19.0, None, 5.0),
    ("nnsmac", "sigma", 21.0, None, 5.0),
    ("afsnc", "sigma", 19.0, None, 5.0),
    ("afsnc", "sigma", 21.0, None, 5.0),
    ("afsnc", "e", 1.0, None, 5.0),
    ("afsnc", "e", 0.1, (25.0, 8.0), 20.0),
    ("afsnc", "e", 1.0, (25.0, 8.0), 20.0),
    ("afsnc", "e", 20.0, None, 5.0),
)


def leakage_bound_table(cases=LEAKAGE_BOUND_CASES):
    """Runs of the paper scenario with leakage near the discrete-time bound T q_i rho < 2
    of THEORY.md section 10: the largest T q_i rho of the run, or where it diverged.

    Args:
        cases: (controller, leakage, sigma_w, limit, duration) tuples.
    """
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.loop.simulation import simulate

    rows = [
        "| controller | leakage | sigma_w | torque limit (N m) | run | T q sigma_w (sigma) or "
        "max T q sigma_w norm(s) (e) | result |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind, leakage, sigma_w, limit, duration in cases:
        scenario = load_scenario("paper")
        scenario.duration = duration
        if limit is not None:
            scenario.faults.torque_limit = np.array(limit)
        p = getattr(scenario.controllers, kind)
        p.leakage, p.sigma_w = leakage, sigma_w
        Tq = scenario.control_period * float(np.max(p.q_gain))
        try:
            r = simulate(scenario, kind)
            s = np.linalg.norm(r.s, axis=1)
            rate = Tq * sigma_w * (s.max() if leakage == "e" else 1.0)
            peak = _fmt(r.metrics["w_norm_peak"], ".2f")
            result = f"ran: rms {_fmt(r.metrics['rms'])} rad, peak w_norm {peak}"
            shown = f"{rate:.2f}"
        except SimulationDiverged as exc:
            result = f"`{str(exc).replace('|', chr(92) + '|')}`"
            shown = f"{Tq * sigma_w:.2f}" if leakage == "sigma" else "-"
        except ConfigError as exc:  # refused before the run (the sigma leak's bound)
            result = f"refused: `{exc.field}: {exc.message}`"
            shown = f"{Tq * sigma_w:.2f}"
        lim = "none" if limit is None else " / ".join(f"{x:g}" for x in limit)
        rows.append(
            f"| {kind} | {leakage} | {sigma_w:g} | {lim} | paper, {duration:g} s | {shown} | "
            f"{result} |"
        )
    return "\n".join(rows)


# --- the fault study ----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Fault:
    """One fault of the study.

    Attributes:
        name: short name (the table's column).
        description: what it does.
        faults: fields of ``faults`` to set.
        masses: ``plant.masses`` to set, or None.
    """

    name: str
    description: str
    faults: tuple = ()
    masses: tuple = None


#: The faults studied, each on the paper scenario (20 s, T = 5 ms). Holding the arm
#: against gravity near q = 0 needs about 29.4 N m on joint 1 and 9.8 N m on joint 2,
#: plus the disturbance (< 0.9 N m).
FAULTS = (
    Fault("none", "the paper scenario"),
    Fault(
        "saturation 40/15",
        "torque_limit [40, 15] N m: clips only the initial transient",
        (("torque_limit", [40.0, 15.0]),),
    ),
    Fault(
        "saturation 25/8",
        "torque_limit [25, 8] N m: below the torque that holds the arm against gravity",
        (("torque_limit", [25.0, 8.0]),),
    ),
    Fault(
        "effectiveness 50% at 5 s",
        "effectiveness [0.5, 0.5] from fault_time 5 s on",
        (("effectiveness", [0.5, 0.5]), ("fault_time", 5.0)),
    ),
    Fault(
        "sensor noise",
        "Gaussian noise std 1 mrad on q, 10 mrad/s on v (seed 0), redrawn every period",
        (("sensor_noise_std", [1e-3, 1e-3, 1e-2, 1e-2]),),
    ),
    Fault(
        "payload 2 kg",
        "plant.masses [1, 2]: twice the distal mass the gains were chosen for",
        masses=(1.0, 2.0),
    ),
)


def fault_scenario(fault, base="paper"):
    """The scenario ``base`` with ``fault`` applied.

    Args:
        fault: a :class:`Fault`.
        base: a preset name or YAML path.
    """
    from afsnc_drake.config.scenario import load_scenario

    scenario = load_scenario(base)
    for field, value in fault.faults:
        setattr(
            scenario.faults,
            field,
            np.asarray(value, dtype=float) if isinstance(value, list) else value,
        )
    if fault.masses is not None:
        scenario.plant.masses = np.asarray(fault.masses, dtype=float)
    scenario.name = f"{scenario.name}+{fault.name}"
    return scenario


# --- the robust variants (THEORY.md section 10) -----------------------------------------
#: The network controllers, the ones the robust fields of section 10 change.
NETWORK_KINDS = ("nnsmc", "nnsmac", "afsnc")
#: The preset whose controller settings are the "robust" variant.
ROBUST_PRESET = "robust"
#: The e-modification's coefficient tried in the ablation: the largest decade whose
#: bound on the estimate, ||phi||^2 / sigma_w (about 290 N m here), is well above the
#: torques the arm needs (0.1 caps f_hat near 29 N m, below the 30 N m of gravity).
E_SIGMA_W = 0.01
#: The dead zone tried in the ablation: about twice the std of the noise in s of the
#: sensor-noise fault (0.022 for the linear surface), i.e. a residual error of ~2.5 mrad.
DEAD_ZONE = 0.05


def robust_settings():
    """The controller fields of the ``robust`` preset for each network kind: the fields of
    THEORY.md section 10 it sets (``anti_windup``, ``leakage``, ``sigma_w``, ``w_max``,
    ``dead_zone``), as a dict kind -> {field: value}."""
    from afsnc_drake.config.scenario import load_scenario

    preset = load_scenario(ROBUST_PRESET)
    fields = ("anti_windup", "leakage", "sigma_w", "w_max", "dead_zone")
    return {
        k: {f: getattr(getattr(preset.controllers, k), f) for f in fields} for k in NETWORK_KINDS
    }


def variant_settings(variant, kind):
    """The controller fields a variant of the fault study sets on controller ``kind``.

    Variants: ``plain`` (the paper's laws), ``anti-windup``, ``robust`` (the ``robust``
    preset's settings) and, for the ablation, ``anti-windup + sigma`` (the preset's
    sigma-modification), ``anti-windup + e`` (e-modification, :data:`E_SIGMA_W`),
    ``anti-windup + projection`` (the preset's ``w_max``) and ``anti-windup + dead
    zone`` (:data:`DEAD_ZONE`). SMC has no network: every variant leaves it unchanged.

    Args:
        variant: one of :data:`VARIANTS` or :data:`ABLATION`.
        kind: the controller kind.

    Returns:
        A dict field -> value (``anti_windup`` is dropped by :func:`run_fault` where the
        scenario has no torque limit: there is nothing to freeze, and validation refuses
        it).
    """
    if kind not in NETWORK_KINDS or variant == "plain":
        return {}
    preset = robust_settings()[kind]
    settings = {"anti_windup": True}
    if variant == "anti-windup":
        return settings
    if variant == "robust":
        return dict(preset)
    if variant == "anti-windup + sigma":
        settings.update(leakage="sigma", sigma_w=preset["sigma_w"])
    elif variant == "anti-windup + e":
        settings.update(leakage="e", sigma_w=E_SIGMA_W)
    elif variant == "anti-windup + projection":
        settings.update(w_max=preset["w_max"])
    elif variant == "anti-windup + dead zone":
        settings.update(dead_zone=np.array(DEAD_ZONE))
    else:
        raise ValueError(f"unknown variant {variant!r}")
    return settings


#: The variants of the robust fault table, side by side.
VARIANTS = ("plain", "anti-windup", "robust")
#: The variants of the ablation (each modification on top of anti-windup).
ABLATION = (
    "plain",
    "anti-windup",
    "anti-windup + sigma",
    "anti-windup + e",
    "anti-windup + projection",
    "anti-windup + dead zone",
    "robust",
)


def has_limit(scenario, kind):
    """Whether controller ``kind`` of ``scenario`` has a torque limit (its own or the
    actuator's)."""
    own = getattr(scenario.controllers, kind).torque_limit
    return own is not None or scenario.faults.torque_limit is not None


def run_fault(fault, controller, base="paper", settings=None):
    """Runs one controller under one fault.

    Args:
        fault: a :class:`Fault`.
        controller: the controller kind.
        base: the scenario the fault is applied to (preset name or YAML path).
        settings: controller fields to set (:func:`variant_settings`); ``anti_windup`` is
            left off when the scenario has no torque limit.

    Returns:
        A dict: ``diverged`` (the exception text or None), ``rms_late``, ``rms_final``
        (RMS error over the last :data:`FINAL_WINDOW` s), ``peak_tau`` (commanded),
        ``max_f_hat`` (max |f_hat|, N m), ``tv_per_s`` (chattering, THEORY.md section 5),
        ``w_norm_peak``, ``w_norm_final`` (per joint; None without a network), ``held``
        and ``anti_windup`` (whether it was on).
    """
    from afsnc_drake.core.metrics import rms_after
    from afsnc_drake.loop.simulation import simulate

    scenario = fault_scenario(fault, base)
    params = getattr(scenario.controllers, controller)
    settings = dict(settings or {})
    if settings.get("anti_windup") and not has_limit(scenario, controller):
        settings.pop("anti_windup")
    for field, value in settings.items():
        setattr(params, field, np.asarray(value, dtype=float) if isinstance(value, list) else value)
    try:
        result = simulate(scenario, controller)
    except SimulationDiverged as exc:
        return {"diverged": str(exc), "held": False}
    m = result.metrics
    final = rms_after(result.t, result.qd - result.q, scenario.duration - FINAL_WINDOW)
    return {
        "diverged": None,
        "rms_late": m["rms_late"],
        "rms_final": final.tolist(),
        "peak_tau": m["peak_tau"],
        "max_f_hat": float(np.max(np.abs(result.f_hat))),
        "tv_per_s": m.get("tv_per_s"),
        "w_norm_peak": m["w_norm_peak"] if controller in NETWORK_KINDS else None,
        "w_norm_final": m["w_norm_final"] if controller in NETWORK_KINDS else None,
        "held": bool(np.max(final) <= HOLD_TOLERANCE),
        "anti_windup": bool(params.anti_windup),
    }


def _effective_settings(fault, kind, variant, base):
    """The fields a variant really sets on ``kind`` under ``fault`` (anti-windup dropped
    without a torque limit), as a hashable key."""
    settings = variant_settings(variant, kind)
    if settings.get("anti_windup") and not has_limit(fault_scenario(fault, base), kind):
        settings.pop("anti_windup")
    return tuple(sorted((f, repr(np.asarray(v).tolist())) for f, v in settings.items()))


def _run_job(job):
    fault, kind, variant, base = job
    return run_fault(fault, kind, base, variant_settings(variant, kind))


def study_runs(faults=FAULTS, controllers=PAPER_KINDS, variants=ABLATION, base="paper", jobs=1):
    """Runs every (fault, controller, variant) of the study, each distinct configuration
    once (SMC is the same in every variant, and anti-windup is off without a limit).

    Args:
        faults: the :class:`Fault` list.
        controllers: the controller kinds.
        variants: variant names (:func:`variant_settings`).
        base: the scenario the faults are applied to.
        jobs: worker processes (1: in this process).

    Returns:
        A dict (fault name, kind, variant) -> the dict of :func:`run_fault`.
    """
    wanted = [(f, k, v) for f in faults for k in controllers for v in variants]
    keys = {(f.name, k, v): (f.name, k, _effective_settings(f, k, v, base)) for f, k, v in wanted}
    todo = {}
    for f, k, v in wanted:
        todo.setdefault(keys[(f.name, k, v)], (f, k, v, base))
    if jobs <= 1:
        results = list(map(_run_job, todo.values()))
    else:
        with concurrent.futures.ProcessPoolExecutor(jobs) as pool:
            results = list(pool.map(_run_job, todo.values()))
    by_key = dict(zip(todo, results))
    return {name: by_key[key] for name, key in keys.items()}


def _fmt(values, spec=".4f"):
    return " / ".join(format(v, spec) for v in values)


def fault_table(base="paper", controllers=PAPER_KINDS, faults=FAULTS, runs=None):
    """The markdown table of the fault study with the paper's laws (one row per fault and
    controller).

    Args:
        base: the scenario the faults are applied to (preset name or YAML path).
        controllers: the controller kinds.
        faults: the :class:`Fault` list.
        runs: results of :func:`study_runs` holding the ``plain`` variant (None: run them).
    """
    if runs is None:
        runs = study_runs(faults, controllers, ("plain",), base)
    rows = [
        "| fault | controller | rms_late j1 / j2 (rad) | rms last 5 s j1 / j2 (rad) | "
        "peak commanded tau j1 / j2 (N m) | max abs f_hat (N m) | peak w_norm j1 / j2 | "
        "tv_per_s j1 / j2 (N m/s) | held |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for fault in faults:
        for kind in controllers:
            r = runs[(fault.name, kind, "plain")]
            if r["diverged"]:
                text = r["diverged"].replace("|", "\\|")
                rows.append(f"| {fault.name} | {kind} | diverged: {text} | | | | | | no |")
                continue
            tv = _fmt(r["tv_per_s"], ".0f") if r["tv_per_s"] else "-"
            w = _fmt(r["w_norm_peak"], ".1f") if r["w_norm_peak"] else "-"
            rows.append(
                f"| {fault.name} | {kind} | {_fmt(r['rms_late'])} | "
                f"{_fmt(r['rms_final'])} | {_fmt(r['peak_tau'], '.1f')} | "
                f"{r['max_f_hat']:.1f} | {w} | {tv} | {'yes' if r['held'] else 'no'} |"
            )
    legend = "\n".join(f"- **{f.name}**: {f.description}." for f in faults)
    return legend + "\n\n" + "\n".join(rows)


def _cells(results, get, spec=".4f"):
    """One cell per variant joined by " / ": the value ``get(r)`` or "diverged"; an
    anti-windup variant that could not be on (no limit) is "-"."""
    out = []
    for variant, r in results:
        if r["diverged"]:
            out.append("diverged")
        elif variant == "anti-windup" and not r["anti_windup"]:
            out.append("-")
        else:
            value = get(r)
            out.append("-" if value is None else format(value, spec))
    return " / ".join(out)


def robust_fault_table(runs, controllers=PAPER_KINDS, faults=FAULTS, variants=VARIANTS):
    """The fault study side by side: each cell holds the variants' values, in the order of
    ``variants`` (plain / anti-windup / robust).

    Args:
        runs: results of :func:`study_runs` holding ``variants``.
        controllers: the controller kinds.
        faults: the :class:`Fault` list.
        variants: the variant names.
    """
    order = " / ".join(variants)
    rows = [
        f"| fault | controller | rms last 5 s j1 (mrad): {order} | rms last 5 s j2 (mrad) | "
        "rms_late j1 (mrad) | rms_late j2 (mrad) | max abs f_hat (N m) | peak w_norm j1 | "
        "peak w_norm j2 | tv_per_s j1 (N m/s) | tv_per_s j2 (N m/s) | held |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for fault in faults:
        for kind in controllers:
            res = [(v, runs[(fault.name, kind, v)]) for v in variants]
            cells = [
                _cells(res, lambda r: 1e3 * r["rms_final"][0], ".2f"),
                _cells(res, lambda r: 1e3 * r["rms_final"][1], ".2f"),
                _cells(res, lambda r: 1e3 * r["rms_late"][0], ".2f"),
                _cells(res, lambda r: 1e3 * r["rms_late"][1], ".2f"),
                _cells(res, lambda r: r["max_f_hat"], ".1f"),
                _cells(res, lambda r: r["w_norm_peak"] and r["w_norm_peak"][0], ".1f"),
                _cells(res, lambda r: r["w_norm_peak"] and r["w_norm_peak"][1], ".1f"),
                _cells(res, lambda r: r["tv_per_s"][0], ".0f"),
                _cells(res, lambda r: r["tv_per_s"][1], ".0f"),
            ]
            held = " / ".join(
                "-"
                if v == "anti-windup" and not r["diverged"] and not r["anti_windup"]
                else ("yes" if r["held"] else "no")
                for v, r in res
            )
            rows.append(f"| {fault.name} | {kind} | " + " | ".join(cells) + f" | {held} |")
    return "\n".join(rows)


def ablation_table(runs, controllers=NETWORK_KINDS, faults=FAULTS, variants=ABLATION):
    """Each modification on top of anti-windup, for the network controllers: the RMS error
    over the last :data:`FINAL_WINDOW` s (j1 / j2, mrad), "(not held)" where it is above
    :data:`HOLD_TOLERANCE`.

    Args:
        runs: results of :func:`study_runs` holding ``variants``.
        controllers: the controller kinds.
        faults: the :class:`Fault` list.
        variants: the variant names.
    """
    rows = [
        "| fault | controller | " + " | ".join(variants) + " |",
        "| --- | --- | " + " | ".join("---" for _ in variants) + " |",
    ]
    for fault in faults:
        for kind in controllers:
            cells = []
            for v in variants:
                r = runs[(fault.name, kind, v)]
                if r["diverged"]:
                    cells.append("diverged")
                elif v == "anti-windup" and not r["anti_windup"]:
                    cells.append("-")
                else:
                    rms = _fmt(1e3 * np.asarray(r["rms_final"]), ".2f")
                    cells.append(rms + ("" if r["held"] else " (not held)"))
            rows.append(f"| {fault.name} | {kind} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def noise_seed_table(seeds=range(5), base="paper", controllers=PAPER_KINDS, variants=VARIANTS[::2]):
    """The sensor-noise fault over several noise seeds: rms_late per controller (mean and
    range over the seeds), so that the fault table's single seed can be judged.

    Args:
        seeds: the ``faults.seed`` values.
        base: the scenario the fault is applied to.
        controllers: the controller kinds.
        variants: the variants (:func:`variant_settings`), one row each.
    """
    noise = next(f for f in FAULTS if f.name == "sensor noise")
    rows = [
        f"| controller | variant | rms_late j1 (rad), mean [min, max] over seeds "
        f"{', '.join(map(str, seeds))} | rms_late j2 (rad) |",
        "| --- | --- | --- | --- |",
    ]
    for kind in controllers:
        for variant in variants:
            values = []
            for seed in seeds:
                fault = dataclasses.replace(noise, faults=noise.faults + (("seed", int(seed)),))
                r = run_fault(fault, kind, base, variant_settings(variant, kind))
                values.append(r["rms_late"] if not r["diverged"] else [np.nan, np.nan])
            v = np.array(values)
            cells = [
                f"{v[:, j].mean():.4f} [{v[:, j].min():.4f}, {v[:, j].max():.4f}]"
                for j in range(v.shape[1])
            ]
            rows.append(f"| {kind} | {variant} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def replace_section(text, name, body):
    """Replaces the text between ``<!-- begin:name -->`` and ``<!-- end:name -->``.

    Args:
        text: the document.
        name: the marker name.
        body: the new text between the markers.
    """
    pattern = re.compile(rf"(<!-- begin:{name} -->\n).*?(<!-- end:{name} -->)", re.S)
    if not pattern.search(text):
        raise ValueError(f"no <!-- begin:{name} --> ... <!-- end:{name} --> markers")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(2), text)


def _load(path):
    import json

    path = ROOT / path
    return json.loads(path.read_text()) if path.exists() else None


def main(argv=None):
    """``python docs/make_robustness.py [--doc PATH] [--no-survey]``: prints the tables,
    or writes them into the doc's marked sections.

    Args:
        argv: command-line arguments (None: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(
        prog="python docs/make_robustness.py", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--doc", help="update the marked sections of this markdown file")
    parser.add_argument(
        "--no-survey",
        action="store_true",
        help="skip the before/after survey of the bad inputs (one process each, minutes)",
    )
    parser.add_argument(
        "--jobs", type=int, default=1, help="worker processes for the fault study (default 1)"
    )
    args = parser.parse_args(argv)
    before = _load("benchmarks/robustness_before.json")
    faults = _load("benchmarks/sweep_faults.json")
    fuzz = _load("benchmarks/fuzz_results.json")
    runs = study_runs(jobs=args.jobs)
    sections = {
        "bad-inputs": bad_input_table(),
        "cli-mistakes": cli_mistake_table(),
        "fuzz": fuzz_table()[0],
        "divergence": divergence_table(),
        "faults": fault_table(runs=runs),
        "faults-robust": robust_fault_table(runs),
        "faults-ablation": ablation_table(runs),
        "leakage-bound": leakage_bound_table(),
        "noise-seeds": noise_seed_table(),
    }
    if not args.no_survey and before is not None:
        sections["survey"] = survey_table(before["bad_inputs"], survey_bad_inputs())
    if faults is not None and before is not None:
        sections["sweep-faults"] = sweep_fault_table(before["sweep_faults"], faults)
        sections["sweep-memory"] = memory_table(before["sweep_faults"], faults)
    if fuzz is not None:
        sections["generated-test"] = generated_test_summary(fuzz)
    if args.doc is None:
        for name, body in sections.items():
            print(f"## {name}\n\n{body}\n")
        return 0
    path = Path(args.doc)
    text = path.read_text()
    for name, body in sections.items():
        text = replace_section(text, name, body)
    from afsnc_drake.files.outputs import write_text

    write_text(path, text)
    print(f"updated {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
