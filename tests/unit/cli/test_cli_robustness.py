"""The command line against odd inputs, signals, pipes and names (issue 23): control
characters never reach the terminal raw, SIGTERM removes what was being written and exits
143 with one line, a closed stdout costs only the printing, and odd --out paths, tags,
periods, warm-start files, Meshcat hosts and models_gen arguments are one line each."""

import os
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest

from afsnc_drake.cli.app import main
from afsnc_drake.cli.messages import one_line, printable
from afsnc_drake.config.checks import InputWarning
from afsnc_drake.config.params import check_initial_weights
from afsnc_drake.config.paths import validate_output_folder
from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.errors import ConfigError, Terminated
from afsnc_drake.files import outputs
from afsnc_drake.model.resolve import validate_scenario

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(__file__))))
ENV = {**os.environ, "PYTHONPATH": ROOT}


# --- control characters ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "shown"),
    [
        ("x\x1b[31mred", "x\\x1b[31mred"),  # an ANSI colour
        ("a\nafsnc-drake: error: forged", "a\\nafsnc-drake: error: forged"),
        ("cr\rover", "cr\\rover"),
        ("del\x7f", "del\\x7f"),
        ("csi\x9b2J", "csi\\x9b2J"),  # the one-byte C1 CSI
        ("tab\tand é, ünïcode", "tab\tand é, ünïcode"),  # kept
    ],
)
def test_printable_escapes_every_control_character(text, shown):
    assert printable(text) == shown


def test_a_one_line_message_holds_no_escape_and_no_newline():
    line = one_line("field: name 'x\n\x1b[2Kafsnc-drake: error: forged'")
    assert "\x1b" not in line and "\n" not in line
    assert line == "field: name 'x \\x1b[2Kafsnc-drake: error: forged'"


def test_a_scenario_name_with_escapes_is_printed_escaped(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text('duration: 0.2\nname: "x\\n\\u001b[31mafsnc-drake: error: forged"\n')
    assert main(["run", str(path), "--controller", "smc", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\nafsnc-drake" not in out
    assert "scenario 'x\\n\\x1b[31mafsnc-drake: error: forged'" in out


# --- signals ---------------------------------------------------------------------------------
def test_sigterm_while_the_staged_folder_is_written_removes_it(tmp_path, monkeypatch, capsys):
    real = outputs.write_json

    def terminated(path, obj):  # the signal arrives between the two files of the run
        real(path, obj)
        raise Terminated(signal.SIGTERM)

    monkeypatch.setattr(outputs, "write_json", terminated)
    path = tmp_path / "short.yaml"
    path.write_text("duration: 0.2\n")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 143
    err = capsys.readouterr().err
    assert err == (
        "afsnc-drake: terminated by signal 15: stopped; what it was writing was removed "
        "(no output is half-written)\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.yaml"]  # no out, no staging


def test_sigterm_during_a_run_exits_143_with_one_line(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("duration: 900.0\n")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "afsnc_drake.cli.app",
            "run",
            str(path),
            "--out",
            str(tmp_path / "o"),
        ],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout.readline().startswith(b"running afsnc")  # the run has started
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert err.decode().splitlines() == [
        "afsnc-drake: terminated by signal 15: stopped; what it was writing was removed "
        "(no output is half-written)"
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml"]


# --- a closed stdout -------------------------------------------------------------------------
@pytest.mark.parametrize("where", ["a closed pipe", "/dev/full"])
def test_a_closed_stdout_costs_only_the_printing(tmp_path, where):
    path = tmp_path / "short.yaml"
    path.write_text("duration: 0.2\n")
    cmd = [
        sys.executable,
        "-m",
        "afsnc_drake.cli.app",
        "run",
        str(path),
        "--out",
        str(tmp_path / "o"),
    ]
    if where == "/dev/full":
        with open("/dev/full", "w") as full:
            proc = subprocess.run(cmd, env=ENV, stdout=full, stderr=subprocess.PIPE, timeout=300)
        err = proc.stderr.decode()
        code = proc.returncode
    else:
        read, write = os.pipe()
        os.close(read)  # nobody reads: the first write is EPIPE
        proc = subprocess.Popen(cmd, env=ENV, stdout=write, stderr=subprocess.PIPE)
        os.close(write)
        err = proc.communicate(timeout=300)[1].decode()
        code = proc.returncode
    assert code == 0
    assert err.splitlines() == [
        "afsnc-drake: warning: stdout: cannot be written ("
        + ("No space left on device" if where == "/dev/full" else "Broken pipe")
        + "); the rest of the output is not printed, the files are still written"
    ]
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "log.npz",
        "metrics.json",
        "weights.npz",
    ]


# --- output paths ----------------------------------------------------------------------------
def test_output_paths_that_cannot_be_folders_are_refused(tmp_path):
    (tmp_path / "dl").symlink_to(tmp_path / "nowhere" / "x")
    for out, says in [
        (tmp_path / "dl", "symbolic link to a missing target"),
        (tmp_path / ("n" * 300), "a name of 300 bytes"),
        ("/".join(["p" * 200] * 25), "is a path of"),
    ]:
        with pytest.raises(ConfigError, match=says) as info:
            validate_output_folder(out)
        assert info.value.field == "--out"


@pytest.mark.parametrize("command", ["run", "compare", "sweep"])
def test_a_dangling_symlink_out_is_one_line_exit_2(tmp_path, capsys, command):
    (tmp_path / "dl").symlink_to(tmp_path / "nowhere")
    (tmp_path / "sweep.yaml").write_text("duration: 0.1\ncontrollers: [smc]\n")
    args = {
        "run": ["run"],
        "compare": ["compare"],
        "sweep": ["sweep", str(tmp_path / "sweep.yaml")],
    }
    assert main([*args[command], "--out", str(tmp_path / "dl")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("afsnc-drake: error: --out: ") and err.count("\n") == 1


# --- scenario fields -------------------------------------------------------------------------
def test_a_tag_on_a_section_that_takes_none_names_the_section_and_tag(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("plant: !Sinusoidal {gravity: 1.0}\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == "plant"
    assert "takes no tag, got !Sinusoidal" in info.value.message


def test_a_control_period_the_watchdog_cannot_follow_names_control_period(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("duration: 2.0e8\ncontrol_period: 500.0\n")
    with pytest.raises(ConfigError) as info:
        validate_scenario(load_scenario(path))
    assert info.value.field == "control_period"
    assert "must be at most 30 s" in info.value.message


# --- warm-start files ------------------------------------------------------------------------
FIELD = "controllers.afsnc.initial_weights"


def test_a_single_npy_named_npz_is_refused(tmp_path):
    np.save(tmp_path / "w.npy", np.zeros((12, 2)))
    os.rename(tmp_path / "w.npy", tmp_path / "w.npz")
    with pytest.raises(ConfigError, match="is not an .npz archive") as info:
        check_initial_weights(str(tmp_path / "w.npz"), 2, 12, FIELD)
    assert info.value.field == FIELD


def test_a_zip_bomb_is_refused_by_its_directory_before_it_is_read(tmp_path):
    path = tmp_path / "w.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("W.npy", b"\0" * (8 << 20))  # 8 MiB of zeros in a few kB
    assert path.stat().st_size < 100_000
    with pytest.raises(ConfigError, match=f"unpacks to {8 << 20} bytes") as info:
        check_initial_weights(str(path), 2, 12, FIELD)
    assert info.value.field == FIELD


def test_weights_of_another_kind_are_warned_about(tmp_path):
    path = tmp_path / "w.npz"
    np.savez(path, W=np.zeros((12, 2)), xi=np.array(0.0), kind=np.array("nnsmc"))
    with pytest.warns(InputWarning, match="holds the weights of a nnsmc run; used for afsnc"):
        check_initial_weights(str(path), 2, 12, FIELD)
    np.savez(path, W=np.zeros((12, 2)), xi=np.array(0.0), kind=np.array("afsnc"))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # its own kind: nothing said
        check_initial_weights(str(path), 2, 12, FIELD)


# --- Meshcat host, models_gen ----------------------------------------------------------------
def test_a_host_that_does_not_resolve_in_time_is_refused_in_seconds(monkeypatch):
    import socket

    from afsnc_drake.views.meshcat import check_host_resolves

    monkeypatch.setattr(socket, "getaddrinfo", lambda *a, **k: time.sleep(30))
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match="did not resolve within 0.2 s"):
        check_host_resolves("slow.example", timeout=0.2)
    assert time.monotonic() - t0 < 5  # not 30 s

    def unknown(*a, **k):
        raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")

    monkeypatch.setattr(socket, "getaddrinfo", unknown)
    with pytest.raises(ConfigError, match="does not resolve"):
        check_host_resolves("no-such-host.invalid")


def test_models_gen_bounds_its_links_and_reports_a_full_device(tmp_path, capsys):
    from afsnc_drake.model.models_gen import main as models_gen

    assert models_gen(["10000000", "--out", str(tmp_path / "a.urdf")]) == 2
    assert "num_links: must be an integer in [1, 1000]" in capsys.readouterr().err
    assert models_gen(["3", "--out", "/dev/full"]) == 2
    assert capsys.readouterr().err == (
        "models_gen: error: --out: cannot write /dev/full: No space left on device\n"
    )


def test_weights_learned_on_other_centres_are_refused(tmp_path, capsys):
    first = tmp_path / "first"
    path = tmp_path / "s.yaml"
    path.write_text("duration: 0.1\n")
    assert main(["run", str(path), "--controller", "afsnc", "--out", str(first)]) == 0
    with np.load(first / "weights.npz") as data:  # the run's centres: linspace(-1.5, 1.5, 12)
        assert data["centers"].shape == (12, 10)
        assert np.array_equal(data["centers"][:, 0], np.linspace(-1.5, 1.5, 12))
    warm = "controllers:\n  afsnc: {initial_weights: first/weights.npz%s}\n"
    path.write_text("duration: 0.1\n" + warm % "")
    assert main(["run", str(path), "--controller", "afsnc", "--out", str(tmp_path / "a")]) == 0
    path.write_text("duration: 0.1\n" + warm % ", c_span: 3.0")
    assert main(["run", str(path), "--controller", "afsnc", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert err.startswith("afsnc-drake: error: controllers.afsnc.initial_weights: ")
    assert "spans [-1.5, 1.5], this controller's [-3, 3]" in err and "other RBF centres" in err
