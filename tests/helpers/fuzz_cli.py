"""A generated test of the command line's contract (Hypothesis): random and mutated scenario,
sweep, tune, suite and gains documents, and damaged tune journals, are given to
``afsnc_drake.cli.app.main`` in this process, and each must
end with

- exit 0, and complete output files;
- exit 2 and exactly one line on stderr naming a field (or option): ``afsnc-drake:
  error: <field>: ...``;
- exit 3 and a line with the time and the joint of a divergence;

never a traceback, an exit status outside these, a document that takes longer than
:data:`BOUND` seconds, or a partial output (a folder after a refusal, a staging folder
left behind).

``tests/contract/test_fuzz_cli.py`` runs a smoke-size version (a few hundred documents, derandomized
so that CI is reproducible); ``benchmarks/fuzz_cli.py`` the full one (thousands).

Documents are built from the schema's own field paths (every scenario and sweep field),
with values that are plausible (numbers near the accepted ranges, per-joint lists of
every length) or not (extremes, NaN, strings, nested lists, mappings, null), and YAML-level
mutations (duplicate keys, aliases, tags, truncation, an empty or comment-only file).
Runs are kept short (durations of at most 0.2 s unless a mutation makes the duration
itself the subject).
"""

import contextlib
import dataclasses
import io
import json
import math
import signal
import tempfile
import time
import typing
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from afsnc_drake.config.scenario import Scenario
from afsnc_drake.studies.evaluate_suite import SuiteConfig
from afsnc_drake.studies.sweep.config import SweepConfig
from afsnc_drake.studies.tune_config import TuneConfig

#: Seconds a document may take (a run, a comparison or a small sweep).
BOUND = 60.0


class Overtime(BaseException):
    """Raised by the alarm when a document takes longer than its bound (a BaseException,
    so that the command line's own handling does not turn it into an exit status)."""


def field_paths(schema, prefix=""):
    """The leaf field paths of a dataclass schema (``controllers.afsnc.k1``, ...)."""
    out = []
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        path = f"{prefix}{f.name}"
        kind = hints[f.name]
        options = [a for a in typing.get_args(kind) if a is not type(None)]
        inner = (
            options[0] if typing.get_origin(kind) is typing.Union and len(options) == 1 else kind
        )
        if dataclasses.is_dataclass(inner):
            out += field_paths(inner, path + ".")
        else:
            out.append((path, kind))
    return out


SCENARIO_FIELDS = field_paths(Scenario)
SWEEP_FIELDS = [p for p in field_paths(SweepConfig) if p[0] != "scenario"]
TUNE_FIELDS = field_paths(TuneConfig)
SUITE_FIELDS = field_paths(SuiteConfig)
#: The gains of a gains file (tune's best.yaml): every controller field, and the
#: sections a gains file must not change.
GAINS_FIELDS = [p for p in SCENARIO_FIELDS if p[0].split(".")[0] in ("controllers", "plant")]
DISTURBANCE_FIELDS = {
    "!Sinusoidal": ("offset", "amplitude", "frequency", "phase"),
    "!Uniform": ("low", "high", "period", "seed"),
    "!NoDisturbance": (),
}
GRID_KEYS = (
    [f"controller.{f}" for f in ("k1", "k2", "lam", "phi1", "phi2", "r", "num_centers", "xi0")]
    + ["controllers.afsnc.phi2", "controllers.smc.k2", "controllers.pid.k1"]
    + [f"disturbance.{f}" for f in ("amplitude", "offset", "frequency", "period", "nope")]
    + ["controller.kp", "x"]
)

SPECIAL = [0, 1, -1, 2, 0.5, 0.005, 0.003, 1e-9, 1e-300, 1e300, -1e300, 2**63, 10**20]
SPECIAL += [float("nan"), float("inf"), -float("inf")]
numbers = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(min_value=-1e3, max_value=1e3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-100, max_value=100),
)
small = st.one_of(
    st.sampled_from([0.05, 0.1, 0.2, 0.003, 0.0, -1.0, 1e300, float("nan"), 1e-9, 0.2000001]),
    st.floats(min_value=0.0, max_value=0.2),
)
scalars = st.one_of(
    numbers,
    st.booleans(),
    st.none(),
    st.text(max_size=12),
    st.sampled_from(["1e-3", "sign", "saturation", "lcm", "e"]),
)
anything = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=12,
)
vectors = st.one_of(numbers, st.lists(numbers, min_size=0, max_size=8))
plausible = st.one_of(
    st.floats(min_value=0.01, max_value=50.0),
    st.lists(st.floats(min_value=0.01, max_value=50.0), min_size=2, max_size=2),
)


def value_for(path, kind):
    """A strategy of values for the field ``path`` of type ``kind``."""
    if path in ("duration", "control_period"):
        return st.one_of(small, anything)
    if path in ("plant.model",):
        return st.one_of(
            st.sampled_from(
                ["models/two_link_arm.urdf", "models/three_link_arm.urdf", "nowhere.urdf", "", "."]
            ),
            anything,
        )
    if path == "plant.time_step":
        return st.one_of(st.sampled_from([0.0, 0.001, 0.005, 1e-7, 0.01, 1.0]), anything)
    return st.one_of(plausible, vectors, anything)


def to_yaml(value, depth=0):
    """Flow-style YAML of a value (tagged mappings for disturbances: ``_tag`` first)."""
    if isinstance(value, dict):
        tag = value.get("_tag")
        items = ", ".join(
            f"{to_yaml(k)}: {to_yaml(v, depth + 1)}" for k, v in value.items() if k != "_tag"
        )
        return (f"{tag} " if tag else "") + "{" + items + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(to_yaml(v, depth + 1) for v in value) + "]"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))


def _set(doc, path, value):
    *parents, name = path.split(".")
    node = doc
    for p in parents:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    node[name] = value


CHOICES = {
    "switching": ["sign", "saturation"],
    "leakage": ["none", "sigma", "e"],
    "kind": ["direct", "lcm"],
    "lcm_url": ["memq://"],
    "name": ["fuzz"],
    "model": ["models/two_link_arm.urdf"],
}


def typed_value(path, kind):
    """A strategy of values of the field's own type, mostly within its range (so that a
    document of such values often runs: the runtime paths get exercised too)."""
    name = path.split(".")[-1]
    if name in CHOICES:
        return st.sampled_from(CHOICES[name])
    if path in ("duration", "control_period"):
        return st.sampled_from([0.05, 0.1, 0.01, 0.0025])
    if kind is bool:
        return st.booleans()
    if kind is int:
        return st.integers(0, 20)
    if kind is str or typing.get_args(kind) == (str, type(None)):
        return st.none() if "weights" in name else st.just("fuzz")
    if typing.get_origin(kind) is typing.Union:  # Optional[ndarray]: lists only
        return st.one_of(st.none(), st.lists(st.floats(0.01, 50.0), min_size=2, max_size=2))
    return st.one_of(st.floats(0.0, 50.0), st.lists(st.floats(-1.0, 50.0), min_size=2, max_size=2))


@st.composite
def scenario_documents(draw):
    """A scenario file's text: a short base run with a few fields set or mutated (half
    of the documents with values of each field's own type only)."""
    doc = {"duration": draw(st.sampled_from([0.05, 0.1, 0.2]))}
    typed = draw(st.booleans())
    for _ in range(draw(st.integers(0, 4))):
        path, kind = draw(st.sampled_from(SCENARIO_FIELDS))
        _set(doc, path, draw(typed_value(path, kind) if typed else value_for(path, kind)))
    if draw(st.booleans()):
        tag = draw(st.sampled_from(sorted(DISTURBANCE_FIELDS) + ["!Gaussian"]))
        dist = {"_tag": tag}
        for field in DISTURBANCE_FIELDS.get(tag, ("sigma",)):
            if draw(st.booleans()):
                dist[field] = draw(st.one_of(plausible, vectors, anything))
        doc["disturbance"] = dist
    if draw(st.integers(0, 9)) == 0:
        doc[draw(st.text(min_size=1, max_size=8))] = draw(anything)  # an unknown key
    return mutate_text(draw, "\n".join(f"{to_yaml(k)}: {to_yaml(v)}" for k, v in doc.items()))


@st.composite
def sweep_documents(draw):
    """A sweep file's text: one controller, few seeds and points, short runs."""
    doc = {
        "scenario": "paper",
        "duration": draw(st.sampled_from([0.05, 0.1])),
        "controllers": draw(st.sampled_from([["smc"], ["afsnc"], ["nnsmc", "smc"]])),
        "seeds": [0],
    }
    grid = {}
    for _ in range(draw(st.integers(0, 2))):
        key = draw(st.sampled_from(GRID_KEYS))
        grid[key] = draw(
            st.one_of(
                st.lists(st.one_of(plausible.filter(np.isscalar), numbers), max_size=3), anything
            )
        )
    if grid:
        doc["grid"] = grid
    for _ in range(draw(st.integers(0, 2))):
        path, kind = draw(st.sampled_from(SWEEP_FIELDS))
        value = draw(st.one_of(st.integers(0, 3), small, anything))
        _set(doc, path, value)
    if draw(st.integers(0, 4)) == 0:
        key = draw(st.sampled_from(GRID_KEYS))
        low, high = draw(numbers), draw(numbers)
        doc["random"] = {
            "count": draw(st.integers(-1, 3)),
            "parameters": {key: {"low": low, "high": high, "log": draw(st.booleans())}},
        }
    return mutate_text(draw, "\n".join(f"{to_yaml(k)}: {to_yaml(v)}" for k, v in doc.items()))


def _text(doc):
    return "\n".join(f"{to_yaml(k)}: {to_yaml(v)}" for k, v in doc.items())


@st.composite
def tune_documents(draw):
    """A tune file's text: one trial of one controller on the paper preset for 3 s (the
    shortest training run), a few fields set or mutated."""
    doc = {
        "budget": 1,
        "batch": 1,
        "space": {"smc": ["k1"]},
        "training": {"scenarios": ["paper"], "seeds": [0], "duration": 3.0},
    }
    for _ in range(draw(st.integers(0, 3))):
        path, kind = draw(st.sampled_from(TUNE_FIELDS))
        typed = draw(st.booleans())
        value = typed_value(path, kind) if typed else st.one_of(small, numbers, anything)
        if path.startswith("training.duration"):
            value = st.one_of(st.sampled_from([3.0, 3.0001, 2.0, 1e9, 1e300]), anything)
        elif path in ("budget", "batch", "startup_trials"):
            value = st.one_of(st.sampled_from([0, 1, 2, 10**6, -1, 2**63]), anything)
        elif path == "space":
            value = st.one_of(
                st.sampled_from([{"smc": ["k1"]}, {"smc": ["r"]}, {"pid": ["k1"]}, {}]), anything
            )
        _set(doc, path, draw(value))
    if draw(st.integers(0, 9)) == 0:
        doc[draw(st.text(min_size=1, max_size=8))] = draw(anything)  # an unknown key
    return mutate_text(draw, _text(doc))


@st.composite
def suite_documents(draw):
    """A suite file's text: smc on the paper preset for 0.1 s (run with --seeds 2)."""
    doc = {"scenarios": ["paper"], "duration": 0.1, "controllers": ["smc"]}
    for _ in range(draw(st.integers(0, 3))):
        path, kind = draw(st.sampled_from(SUITE_FIELDS))
        value = draw(st.one_of(typed_value(path, kind), small, numbers, anything))
        if path == "first_seed":
            value = draw(st.one_of(st.sampled_from([0, 1000, 2**31 - 2, 2**40, -1]), anything))
        _set(doc, path, value)
    if draw(st.integers(0, 9)) == 0:
        doc[draw(st.text(min_size=1, max_size=8))] = draw(anything)
    return mutate_text(draw, _text(doc))


@st.composite
def gains_documents(draw):
    """A gains file's text (``evaluate --gains``): smc's gains scaled, or other fields
    (plant, other controllers, structure) set or mutated."""
    doc = {"controllers": {"smc": {"k1": draw(st.sampled_from([30.0, 15.0, 0.0, -5.0]))}}}
    for _ in range(draw(st.integers(0, 3))):
        path, kind = draw(st.sampled_from(GAINS_FIELDS))
        typed = draw(st.booleans())
        _set(doc, path, draw(typed_value(path, kind) if typed else value_for(path, kind)))
    return mutate_text(draw, _text(doc))


#: Damage to a line of a finished tune's trials.jsonl.
JOURNAL_DAMAGE = ("replace", "truncate", "flip", "drop", "duplicate", "field")


@st.composite
def journal_damage(draw):
    """(line index, damage, payload): how one line of trials.jsonl is damaged."""
    what = draw(st.sampled_from(JOURNAL_DAMAGE))
    payload = draw(
        st.one_of(
            anything,
            st.sampled_from(["controller", "number", "round", "params", "value", "terms"]),
        )
    )
    return draw(st.integers(0, 2)), what, payload, draw(anything)


def damage_journal(path, damage):
    """Applies :func:`journal_damage` to the journal ``path``."""
    index, what, payload, value = damage
    lines = path.read_text().splitlines()
    line = lines[index % len(lines)]
    if what == "replace":
        line = json.dumps(payload)
    elif what == "truncate":
        line = line[: len(line) // 2]
    elif what == "flip":
        line = line[:10] + "\x00\xff#" + line[13:]
    elif what == "drop":
        line = ""
    elif what == "duplicate":
        lines.insert(index % len(lines), line)
    elif what == "field" and isinstance(payload, str):
        record = json.loads(line)
        record[payload] = value
        line = json.dumps(record)
    lines[index % len(lines)] = line
    path.write_bytes("\n".join(lines).encode("utf-8", "surrogateescape") + b"\n")


def mutate_text(draw, text):
    """YAML-level mutations: none (most often), a duplicated line, an alias bomb, a
    truncated file, a comment-only or empty file, or a syntax error."""
    kind = draw(st.integers(0, 14))
    lines = text.splitlines()
    if kind == 0 and lines:
        i = draw(st.integers(0, len(lines) - 1))
        lines.insert(i, lines[i])  # a duplicate key
    elif kind == 1 and lines:
        bomb = "_a: &a [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n"
        for level in range(1, 7):
            bomb += (
                f"_{'a' * (level + 1)}: &{'a' * (level + 1)} ["
                + ", ".join([f"*{'a' * level}"] * 8)
                + "]\n"
            )
        path, _ = draw(st.sampled_from(SCENARIO_FIELDS))
        lines = bomb.splitlines() + lines + [f"{path.split('.')[0]}: *aaaaaaa"]
    elif kind == 2 and text:
        cut = draw(st.integers(0, len(text)))
        return text[:cut]
    elif kind == 3:
        return "# only a comment\n"
    elif kind == 4:
        return draw(st.sampled_from(["", "\n", "---\n", "null\n", "[1, 2]\n", "{"]))
    return "\n".join(lines) + "\n"


#: The suite a gains document is evaluated on.
GAINS_SUITE = "scenarios: [paper]\nduration: 0.1\ncontrollers: [smc]\n"


def _alarm(signum, frame):
    raise Overtime()


def check_document(text, command, folder, controller="afsnc", bound=BOUND, sweep_args=()):
    """Runs one document through the command line and checks the contract.

    Args:
        text: the scenario (sweep, tune, suite or gains) file's text; None: the file is
            already in ``folder``.
        command: ``run``, ``compare``, ``sweep``, ``tune``, ``evaluate`` or ``gains``
            (``evaluate --gains`` the document on a fixed suite).
        folder: a scratch folder.
        controller: the controller of ``run``.
        bound: seconds the document may take.
        sweep_args: extra arguments of a study (``sweep``, ``tune``, ``evaluate``).

    Returns:
        (outcome, detail): ``exit 0``, ``exit 2``, ``exit 3`` or the broken contract
        (``traceback``, ``exit 1``, ``overtime``, ``not one line``, ``partial output``,
        ``incomplete output``), and the stderr's last line.
    """
    from afsnc_drake.cli.app import main

    folder = Path(folder)
    names = {"sweep": "sweep.yaml", "tune": "tune.yaml", "evaluate": "suite.yaml"}
    path = folder / names.get(command, "scenario.yaml")
    if command == "gains":  # the document is the gains file of a fixed suite
        (folder / "suite.yaml").write_text(GAINS_SUITE)
        path = folder / "gains.yaml"
    if text is not None:
        path.write_text(text)
    out = folder / "out"
    study = {"gains": "evaluate"}.get(command, command)
    argv = [
        study,
        str(folder / "suite.yaml") if command == "gains" else str(path),
        "--out",
        str(out),
    ]
    if command == "run":
        argv += ["--controller", controller]
    elif command == "compare":
        argv += ["--no-figures"]
    else:
        argv += ["--no-progress", "--workers", "1", *sweep_args]
    if command in ("evaluate", "gains"):
        argv += ["--seeds", "2", "--no-figures"]
    if command == "gains":
        argv += ["--gains", str(path)]
    err = io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, bound)
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                status = main(argv)
            except SystemExit as exc:
                status = exc.code
    except Overtime:
        return "overtime", f"{time.perf_counter() - t0:.0f} s"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    last = lines[-1] if lines else ""
    if "Traceback" in err.getvalue():
        return "traceback", last
    if status not in (0, 2, 3):
        return f"exit {status}", last
    left = [p.name for p in folder.iterdir() if ".staging-" in p.name or ".old-" in p.name]
    if left:
        return "partial output", f"left {left}"
    if status == 2:
        if len(lines) != 1 or not _names_a_field(lines[0]):
            return "not one line", " | ".join(lines)[:300]
        if command != "sweep" and out.exists() and "--resume" not in sweep_args:
            return "partial output", "an output folder after a refusal"
    elif status == 3:
        if not any("diverged at t = " in line and ", joint " in line for line in lines):
            return "not one line", last
    elif not _complete(command, out):
        return "incomplete output", last
    return f"exit {status}", last


def _names_a_field(line):
    prefix = "afsnc-drake: error: "
    if not line.startswith(prefix):
        return False
    field, sep, message = line[len(prefix) :].partition(": ")
    # (a gains file's fields are named after the option: ``--gains FILE: plant``)
    return bool(sep and field and message and (" " not in field or field.startswith("--gains")))


def _complete(command, out):
    if command == "run":
        return (out / "log.npz").is_file() and (out / "metrics.json").is_file()
    if command == "compare":
        return (out / "table.md").is_file() and all(
            (out / kind / "metrics.json").is_file() for kind in ("smc", "nnsmc", "nnsmac", "afsnc")
        )
    if command == "tune":
        return (out / "best.yaml").is_file() and (out / "trials.jsonl").is_file()
    if command in ("evaluate", "gains"):
        return (out / "table.json").is_file() and (out / "table.md").is_file()
    return (out / "summary.json").is_file() and (out / "results.jsonl").is_file()


def scratch():
    """A fresh scratch folder (removed by the caller)."""
    return tempfile.TemporaryDirectory()
