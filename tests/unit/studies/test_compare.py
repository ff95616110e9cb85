"""``afsnc-drake compare``: the files of THEORY.md section 9, the paper's Table beside ours."""

import json

import numpy as np
import pytest

from afsnc_drake.cli.app import main
from afsnc_drake.files.outputs import read_log

KINDS = ("smc", "nnsmc", "nnsmac", "afsnc")
FIGURES = (
    "fig2_position.png",
    "fig3_velocity.png",
    "fig4_torque.png",
    "fig5_error.png",
    "fig6_f_estimate.png",
)
# THEORY.md section 7, typed from the paper's Table.
PAPER = {
    "SMC": ("0.0185", "0.0082"),
    "NNSMC": ("0.0150", "0.0078"),
    "NNSMAC": ("0.0128", "0.0066"),
    "AFSNC": ("0.0087", "0.0045"),
}


@pytest.fixture(scope="module")
def compare_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    scenario = out / "short.yaml"
    scenario.write_text("duration: 2.5\n")
    assert main(["compare", str(scenario), "--out", str(out / "run")]) == 0
    return out / "run"


@pytest.mark.parametrize("kind", KINDS)
def test_writes_log_with_every_array_of_spec(compare_dir, kind):
    log = read_log(compare_dir / kind / "log.npz")
    n_samples = int(round(2.5 / 0.005)) + 1
    for key in ("q", "v", "qd", "vd", "tau", "s", "f_hat", "f"):
        assert log[key].shape == (n_samples, 2), key
    assert log["t"].shape == log["xi"].shape == (n_samples,)
    assert np.all(np.isfinite(log["f"]))


@pytest.mark.parametrize("kind", KINDS)
def test_writes_metrics_with_every_key_of_spec(compare_dir, kind):
    m = json.loads((compare_dir / kind / "metrics.json").read_text())
    for key in ("rms", "rms_late", "t_c", "tv_per_s", "hf_fraction", "peak_tau", "f_error_rms"):
        assert len(m[key]) == 2, key
    assert m["controller"] == kind and m["scenario"] == "short"
    assert m["wall_time_s"] > 0 and m["realtime_factor"] > 0
    assert m["control_step"] in ("compiled", "numpy")
    assert (m["f_error_rms"] == [None, None]) == (kind == "smc")


@pytest.mark.parametrize("name", FIGURES)
def test_writes_each_figure_as_png(compare_dir, name):
    data = (compare_dir / name).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


@pytest.mark.parametrize("label", PAPER)
def test_table_has_our_rms_beside_the_papers(compare_dir, label):
    kind = label.lower()
    rms = json.loads((compare_dir / kind / "metrics.json").read_text())["rms"]
    row = next(
        line
        for line in (compare_dir / "table.md").read_text().splitlines()
        if line.startswith(f"| {label} |")
    )
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == [label, f"{rms[0]:.4f}", PAPER[label][0], f"{rms[1]:.4f}", PAPER[label][1]]


def test_bad_scenario_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 1.0\nno_such_key: 3\n")
    assert main(["compare", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_key" in err[0]
    assert not (tmp_path / "out").exists()


def test_diverging_controller_is_reported_and_the_others_still_run(tmp_path, capsys):
    # The paper's printed AFSNC gains at 5 ms diverge within 0.1 s (THEORY.md section 4).
    scenario = tmp_path / "printed_5ms.yaml"
    scenario.write_text(
        "duration: 0.3\ncontrol_period: 0.005\n"
        "controllers: {afsnc: {r: 1.6666666666666667, phi2: 3000.0}}\n"
    )
    out = tmp_path / "out"
    assert main(["compare", str(scenario), "--out", str(out), "--no-figures"]) == 3
    m = json.loads((out / "afsnc" / "metrics.json").read_text())
    assert 0.0 < m["diverged"]["time"] < 0.3
    assert not (out / "afsnc" / "log.npz").exists()
    for kind in ("smc", "nnsmc", "nnsmac"):
        assert (out / kind / "log.npz").exists()
    assert "diverged" in (out / "table.md").read_text()
    assert "afsnc" in capsys.readouterr().err


def test_controllers_chooses_the_kinds_and_their_order(tmp_path, capsys):
    scenario = tmp_path / "short.yaml"
    scenario.write_text("duration: 0.5\n")
    out = tmp_path / "chosen"
    argv = ["compare", str(scenario), "--out", str(out), "--no-figures"]
    assert main([*argv, "--controllers", "pd", "afsnc", "ctc"]) == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["afsnc", "ctc", "pd"]
    table = (out / "table.md").read_text()
    rows = [line.split(" | ")[0] for line in table.splitlines() if line.startswith("| ")]
    assert rows[2:5] == ["| PD+g", "| AFSNC", "| CTC"]
    assert "comparing pd, afsnc, ctc on scenario 'short'" in capsys.readouterr().out
    for kind in ("pd", "ctc"):
        m = json.loads((out / kind / "metrics.json").read_text())
        assert m["controller"] == kind and m["control_step"] == "numpy"


@pytest.mark.parametrize(
    "extra, message",
    [
        (["pd", "pd"], "--controllers: names pd twice"),
        (["foo"], "argument --controllers: invalid choice: 'foo'"),
    ],
)
def test_controllers_refuses_bad_kinds_in_one_line(tmp_path, capsys, extra, message):
    out = tmp_path / "bad"
    try:
        status = main(["compare", "--out", str(out), "--controllers", *extra])
    except SystemExit as exc:  # argparse's own errors exit from the parser
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()
