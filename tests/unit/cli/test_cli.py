"""The ``afsnc-drake run`` command."""

import json

import numpy as np
import pytest

from afsnc_drake.cli.app import main


@pytest.fixture
def short_yaml(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("duration: 0.5\n")
    return path


def test_run_writes_log_and_metrics(short_yaml, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(short_yaml), "--controller", "nnsmc", "--out", str(out)]) == 0
    with np.load(out / "log.npz") as log:
        assert {"t", "q", "v", "qd", "vd", "tau", "s", "f_hat", "xi"} <= set(log.files)
        assert log["q"].shape == (101, 2) and log["xi"].shape == (101,)
        # The logged reference is the paper's qd1 = 0.1 cos 0.5t, qd2 = 0.1 sin 0.5t.
        np.testing.assert_allclose(log["qd"][:, 0], 0.1 * np.cos(0.5 * log["t"]), atol=1e-12)
        np.testing.assert_allclose(log["qd"][:, 1], 0.1 * np.sin(0.5 * log["t"]), atol=1e-12)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == "nnsmc" and metrics["scenario"] == "short"
    assert len(metrics["rms"]) == 2 and len(metrics["peak_tau"]) == 2
    assert "nnsmc: rms" in capsys.readouterr().out


def test_unknown_scenario_exits_2_with_one_line(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario" in err[0]
    assert not (tmp_path / "o").exists()


def test_unknown_yaml_key_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("duration: 1.0\ncontrol_periodd: 0.005\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "control_periodd" in capsys.readouterr().err


def test_every_interface_for_meshcat_is_warned_about_in_one_line(tmp_path, capsys, monkeypatch):
    from afsnc_drake.views import meshcat as visualization

    bound = []

    def fake_start(host, port):  # no server: the warning comes before it starts
        bound.append(host)
        raise visualization.ConfigError("meshcat.host", "not started in this test")

    monkeypatch.setattr(visualization, "start_meshcat", fake_start)
    path = tmp_path / "s.yaml"
    path.write_text("duration: 0.05\n")
    argv = ["run", str(path), "--out", str(tmp_path / "o"), "--meshcat", "--meshcat-host"]
    assert main(argv + ["0.0.0.0"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert bound == ["0.0.0.0"]
    assert err[0].startswith("afsnc-drake: warning: --meshcat-host: 0.0.0.0 listens on every")
    assert err[1].startswith("afsnc-drake: error: --meshcat-host: ")
    assert main(argv + ["127.0.0.1"]) == 2
    assert not capsys.readouterr().err.startswith("afsnc-drake: warning")


def test_an_unexpected_error_is_one_line_with_exit_1(tmp_path, capsys, monkeypatch):
    from afsnc_drake.loop import simulation

    def broken(*args, **kwargs):
        raise KeyError("a bug")

    monkeypatch.setattr(simulation, "run_loop", broken)
    path = tmp_path / "s.yaml"
    path.write_text("duration: 0.05\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("afsnc-drake: internal error: KeyError")
    monkeypatch.setenv("AFSNC_DRAKE_TRACEBACK", "1")
    with pytest.raises(KeyError):
        main(["run", str(path), "--out", str(tmp_path / "o")])


def test_a_drake_error_during_a_run_is_mapped_to_its_field(tmp_path, capsys, monkeypatch):
    from afsnc_drake.loop import simulation

    def fails_like_drake(*args, **kwargs):
        raise RuntimeError(
            "An internal mass matrix associated with the joint that connects body link1 "
            "to body link2 is not positive-definite."
        )

    monkeypatch.setattr(simulation, "run_loop", fails_like_drake)
    path = tmp_path / "s.yaml"
    path.write_text("duration: 0.05\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("afsnc-drake: error: plant.model: ")
