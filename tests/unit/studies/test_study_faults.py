"""tune and evaluate under damage (issue 23): a damaged journal line, round.json or
manifest is reported and redone, never an internal error, and the tune resumed ends with
the trials of an undamaged one; a resumed tune refuses an edited training file; bad files
and options are refused before anything is written, naming the field the user wrote; a
full or read-only disk is one line naming --out, and the study resumes once it has room."""

import errno
import json
import shutil

import pytest

from afsnc_drake.cli.app import main
from afsnc_drake.files import outputs

pytest.importorskip("optuna", reason="tune needs the optional extra: pip install '.[tune]'")

TRAIN = """duration: 3.0
initial_state: {q: [0.12, 0.0], v: [0.0, 0.0]}
reference:
  {amplitude: [0.15, 0.08], frequency: [0.8, 0.6], phase: [1.0, 0.3], offset: [0.05, -0.05]}
"""
#: Three rounds of one trial of smc (the first round: its scenario gains).
TUNE = """budget: 3
batch: 1
startup_trials: 1
seed: 1
space: {smc: [k1]}
training:
  scenarios: [train.yaml]
  seeds: [0]
"""
#: The same tune on the paper preset (3 s): a folder of it can be copied elsewhere (no
#: path in it).
PRESET_TUNE = TUNE.replace("scenarios: [train.yaml]", "scenarios: [paper]") + "  duration: 3.0\n"
SUITE = "scenarios: [train.yaml]\nduration: 0.5\ncontrollers: [smc]\n"


def _tune(folder, out="t", *extra):
    return main(["tune", str(folder / "tune.yaml"), "--out", str(folder / out), "--workers", "1",
                 "--no-progress", *extra])  # fmt: skip


def _evaluate(folder, out="e", *extra):
    return main(["evaluate", str(folder / "suite.yaml"), "--out", str(folder / out), "--seeds",
                 "2", "--workers", "1", "--no-progress", "--no-figures", *extra])  # fmt: skip


def _key(trial):
    return (trial["controller"], trial["number"], trial["params"], trial["value"])


def _trials(out):
    lines = (out / "trials.jsonl").read_text().splitlines()
    return sorted(_key(json.loads(line)) for line in lines)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished three-round tune, copied by each test that damages it."""
    d = tmp_path_factory.mktemp("tune")
    (d / "tune.yaml").write_text(PRESET_TUNE)
    assert _tune(d) == 0
    return d


@pytest.fixture
def tune_copy(finished, tmp_path):
    """A copy of the finished tune."""
    (tmp_path / "tune.yaml").write_text(PRESET_TUNE)
    shutil.copytree(finished / "t", tmp_path / "t")
    return tmp_path


def _edit_line(index, edit):
    def damage(out):
        lines = (out / "trials.jsonl").read_text().splitlines()
        lines[index] = edit(lines[index])
        (out / "trials.jsonl").write_text("\n".join(lines) + "\n")

    return damage


def _with(key, value):
    return lambda line: json.dumps({**json.loads(line), key: value})


DAMAGE = {
    "a garbled line": _edit_line(0, lambda line: line[:20] + "#" + line[40:]),
    "an unknown controller": _edit_line(0, _with("controller", "pid")),
    "k1 out of range": _edit_line(1, _with("params", {"k1": 1e9})),
    "value null": _edit_line(1, _with("value", None)),
    "a number beyond the budget": _edit_line(2, _with("number", 99)),
    "a list line": _edit_line(0, lambda line: "[1, 2, 3]"),
    "other multipliers than its round's": _edit_line(2, _with("params", {"k1": 1.5})),
    "a garbled round.json": lambda out: (out / "rounds/r001/round.json").write_text("{x"),
    "a round.json of another round": lambda out: shutil.copy(
        out / "rounds/r000/round.json", out / "rounds/r002/round.json"
    ),
    "a garbled tune.json": lambda out: (out / "tune.json").write_text("{garbled"),
    "trials.jsonl deleted": lambda out: (out / "trials.jsonl").unlink(),
    "trials.jsonl cut to one line": lambda out: (out / "trials.jsonl").write_text(
        (out / "trials.jsonl").read_text().splitlines()[0] + "\n"
    ),
    "trials.jsonl cut mid-line": lambda out: (out / "trials.jsonl").write_bytes(
        (out / "trials.jsonl").read_bytes()[:-30]
    ),
}


@pytest.mark.parametrize("what", list(DAMAGE))
def test_a_damaged_tune_resumes_to_the_trials_of_an_undamaged_one(tune_copy, finished, what,
                                                                    capsys):  # fmt: skip
    out = tune_copy / "t"
    DAMAGE[what](out)
    assert _tune(tune_copy, "t", "--resume") == 0
    err = capsys.readouterr().err
    assert "internal error" not in err and "Traceback" not in err
    assert _trials(out) == _trials(finished / "t")  # the same trials, nothing more
    assert sorted(p.name for p in (out / "rounds").iterdir()) == ["r000", "r001", "r002"]
    if what not in ("trials.jsonl cut mid-line",):  # (a cut last line is cut silently)
        assert "afsnc-drake: warning: --resume: " in err
    for line in err.splitlines():
        assert line.startswith("afsnc-drake: ")


def test_a_damaged_line_is_kept_in_trials_skipped(tune_copy, capsys):
    DAMAGE["an unknown controller"](tune_copy / "t")
    assert _tune(tune_copy, "t", "--resume") == 0
    assert '"pid"' in (tune_copy / "t" / "trials.skipped.txt").read_text()
    assert "line 1 is not a trial (controller 'pid' is not tuned here)" in capsys.readouterr().err


def test_a_resumed_tune_refuses_an_edited_training_scenario(tmp_path, capsys):
    from afsnc_drake.studies.tune import run_tune
    from afsnc_drake.studies.tune_config import load_tune

    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "tune.yaml").write_text(TUNE)
    cfg = load_tune(tmp_path / "tune.yaml")
    run_tune(cfg, tmp_path / "t", workers=1, progress=False, max_rounds=1)
    (tmp_path / "train.yaml").write_text(TRAIN.replace("0.12", "0.10"))
    assert _tune(tmp_path, "t", "--resume") == 2
    err = capsys.readouterr().err
    assert err.startswith("afsnc-drake: error: --resume: the training.scenarios[0] scenario file ")
    assert "changed since the tune" in err and err.count("\n") == 1
    assert not (tmp_path / "t" / "rounds" / "r001").exists()


def test_a_scaled_gain_that_breaks_a_rule_is_an_error_run_with_a_warning(tmp_path, capsys):
    (tmp_path / "train.yaml").write_text(TRAIN + "controllers: {afsnc: {xi_max: 10.0}}\n")
    text = TUNE.replace("space: {smc: [k1]}", "space: {afsnc: [xi0]}")
    (tmp_path / "tune.yaml").write_text(text.replace("batch: 1", "batch: 3").replace(
        "startup_trials: 1", "startup_trials: 3"))  # fmt: skip
    assert _tune(tmp_path) == 0
    trials = [json.loads(line) for line in (tmp_path / "t/trials.jsonl").read_text().splitlines()]
    broken = [t for t in trials if t["params"]["xi0"] > 1.0]  # xi0 x m > xi_max = 10
    assert broken and all(t["errors"] == 1 and t["value"] == 100.0 for t in broken)
    err = capsys.readouterr().err
    assert f"{len(broken)} of 3 runs ended in an error, not a divergence" in err
    assert "xi_max" in err  # the rule the run broke


# --- refused before anything is written ------------------------------------------------------
TUNE_REFUSALS = [
    ("  duration: 3.0001\n", "training.duration", "whole number of control periods"),
    ("  duration: 1.0e9\n", "training.duration", "samples"),
    ("  initial_q_std: 1.0e6\n", "training.initial_q_std", "must be in [0, 1]"),
    (None, "training.seeds[0]", "must be an integer in [0, "),
]


@pytest.mark.parametrize(("extra", "field", "says"), TUNE_REFUSALS)
def test_a_bad_training_value_is_refused_before_any_file(tmp_path, capsys, extra, field, says):
    (tmp_path / "train.yaml").write_text(TRAIN)
    text = TUNE + extra if extra else TUNE.replace("seeds: [0]", f"seeds: [{2**40}]")
    (tmp_path / "tune.yaml").write_text(text)
    assert _tune(tmp_path, "o") == 2
    err = capsys.readouterr().err
    assert err.startswith(f"afsnc-drake: error: {field}: ") and says in err
    assert not (tmp_path / "o").exists()


OPTION_REFUSALS = [
    (["--workers", "0"], "--workers"),
    (["--workers", "-2"], "--workers"),
    (["--scheduler", "nohost:xx"], "--scheduler"),
    (["--backend", "dask", "--scheduler", "tcp://a b"], "--scheduler"),
]


@pytest.mark.parametrize("study", ["tune", "evaluate"])
@pytest.mark.parametrize(("options", "field"), OPTION_REFUSALS)
def test_a_bad_option_is_refused_before_any_file(tmp_path, capsys, study, options, field):
    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "tune.yaml").write_text(TUNE)
    (tmp_path / "suite.yaml").write_text(SUITE)
    run = _tune if study == "tune" else _evaluate
    assert run(tmp_path, "o", *options) == 2
    assert capsys.readouterr().err.startswith(f"afsnc-drake: error: {field}: ")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("study", ["tune", "evaluate"])
@pytest.mark.parametrize("what", ["empty", "a file", "a dangling symlink", "a long name"])
def test_an_out_that_cannot_be_a_folder_is_refused(tmp_path, capsys, monkeypatch, study, what):
    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "tune.yaml").write_text(TUNE)
    (tmp_path / "suite.yaml").write_text(SUITE)
    monkeypatch.chdir(tmp_path)
    out = {"empty": "", "a file": "f", "a dangling symlink": "dl", "a long name": "n" * 300}[what]
    (tmp_path / "f").write_text("x")
    (tmp_path / "dl").symlink_to(tmp_path / "nowhere" / "x")
    before = sorted(p.name for p in tmp_path.iterdir())
    args = [study, f"{study if study == 'tune' else 'suite'}.yaml", "--out", out, "--workers", "1",
            "--no-progress"]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("afsnc-drake: error: --out: ") and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize(
    ("seeds", "suite", "says"),
    [
        ("100000000", SUITE, "more than 100000"),
        ("3", SUITE + f"first_seed: {2**31 - 2}\n", "beyond the largest seed"),
    ],
)
def test_evaluate_seeds_beyond_a_sweep_are_refused_at_once(tmp_path, capsys, seeds, suite, says):
    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "suite.yaml").write_text(suite)
    args = [
        "evaluate",
        str(tmp_path / "suite.yaml"),
        "--seeds",
        seeds,
        "--out",
        str(tmp_path / "e"),
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("afsnc-drake: error: --seeds: ") and says in err
    assert not (tmp_path / "e").exists()


GAINS = {
    "a missing file": (None, "--gains", "is no file"),
    "a folder": ("folder", "--gains", "is a folder"),
    "garbled YAML": ("controllers: [a: {\n", "--gains", "not valid YAML"),
    "a zero gain": ("controllers:\n  smc: {k1: 0.0}\n", "--gains", "multiplier > 0"),
    "a negative gain": ("controllers:\n  smc: {k1: -5.0}\n", "--gains", "multiplier > 0"),
    "another plant": (
        "plant: {model: models/three_link_arm.urdf}\ncontrollers:\n  smc: {k1: 30.0}\n",
        "--gains",
        "differs from paper's plant",
    ),
    "a duplicate key": ("controllers:\n  smc: {k1: 1.0, k1: 2.0}\n", "--gains", "appears twice"),
}


@pytest.mark.parametrize("what", list(GAINS))
def test_gains_errors_name_the_gains_option(tmp_path, capsys, what):
    text, field, says = GAINS[what]
    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "suite.yaml").write_text(SUITE)
    gains = tmp_path / "g.yaml"
    if text == "folder":
        gains.mkdir()
    elif text is not None:
        gains.write_text(text)
    assert _evaluate(tmp_path, "e", "--gains", str(gains)) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"afsnc-drake: error: {field}") and says in err
    assert err.count("\n") == 1 and not (tmp_path / "e").exists()


def test_a_garbled_evaluate_json_is_rewritten_on_resume(tmp_path, capsys):
    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "suite.yaml").write_text(SUITE)
    assert _evaluate(tmp_path) == 0
    table = json.loads((tmp_path / "e" / "table.json").read_text())
    (tmp_path / "e" / "evaluate.json").write_text("{garbled")
    assert _evaluate(tmp_path, "e", "--resume") == 0
    assert "evaluate.json was damaged: written again" in capsys.readouterr().err
    again = json.loads((tmp_path / "e" / "table.json").read_text())
    assert again["results"] == table["results"]  # the runs were not run again differently


# --- full and read-only disks ----------------------------------------------------------------
def _failing_writes(monkeypatch, code, after):
    """Every atomic write after the first ``after`` fails with OSError(code)."""
    real = outputs._atomic_write
    count = {"n": 0}

    def write(path, fill):
        count["n"] += 1
        if count["n"] > after:
            raise OSError(code, __import__("os").strerror(code), str(path))
        return real(path, fill)

    monkeypatch.setattr(outputs, "_atomic_write", write)
    return count


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
@pytest.mark.parametrize("after", [0, 2, 6])
def test_a_tune_on_a_full_disk_stops_with_one_line_and_resumes(tmp_path, finished, monkeypatch,
                                                               capsys, code, after):  # fmt: skip
    (tmp_path / "tune.yaml").write_text(PRESET_TUNE)
    _failing_writes(monkeypatch, code, after)
    assert _tune(tmp_path) == 2
    err = capsys.readouterr().err
    assert err.startswith("afsnc-drake: error: --out: cannot write into ") and err.count("\n") == 1
    assert __import__("os").strerror(code) in err and "--resume" in err
    assert not list(tmp_path.rglob("*.tmp"))  # no half-written file
    monkeypatch.undo()
    assert _tune(tmp_path, "t", "--resume") == 0
    assert _trials(tmp_path / "t") == _trials(finished / "t")


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
@pytest.mark.parametrize("after", [0, 3])
def test_an_evaluation_on_a_full_disk_stops_with_one_line_and_resumes(
    tmp_path, monkeypatch, capsys, code, after
):
    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "suite.yaml").write_text(SUITE)
    _failing_writes(monkeypatch, code, after)
    assert _evaluate(tmp_path) == 2
    err = capsys.readouterr().err
    assert err.startswith("afsnc-drake: error: --out: cannot write into ") and err.count("\n") == 1
    monkeypatch.undo()
    assert _evaluate(tmp_path, "e", "--resume") == 0
    assert (tmp_path / "e" / "table.json").is_file()


def test_the_figures_of_runs_too_short_for_a_metric_are_drawn(tmp_path):
    # 0.5 s runs: t_c, tv_per_s and rms_late have no value (their windows are empty), so
    # their panels hold no point; a log scale of nothing made matplotlib raise.
    (tmp_path / "train.yaml").write_text(TRAIN)
    (tmp_path / "suite.yaml").write_text(SUITE)
    args = ["evaluate", str(tmp_path / "suite.yaml"), "--out", str(tmp_path / "e"), "--seeds", "2",
            "--workers", "1", "--no-progress"]  # fmt: skip
    assert main(args) == 0
    table = json.loads((tmp_path / "e" / "table.json").read_text())
    assert table["results"]["train"]["paper"]["smc"]["t_c"]["iqm"] is None
    assert (tmp_path / "e" / "t_c.png").stat().st_size > 0
