"""Meshcat views and replays, checked through Meshcat's API and the StaticHtml's inlined
commands (no browser; tests/unit/views/test_browser.py opens the replay in Chromium)."""

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from helpers.meshcat_html import animation_tracks, commands
from helpers.scenarios import short_scenario

from afsnc_drake.cli.app import main
from afsnc_drake.config.scenario import resolve_model_path
from afsnc_drake.core.kinds import paper_kinds
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.views.meshcat import (
    CONTROLLER_COLORS,
    simulate_in_meshcat,
    start_meshcat,
    write_replay,
)

DURATION = 1.0
FPS = 32
URDF = resolve_model_path("models/two_link_arm.urdf")
#: Link names read from the URDF itself.
LINKS = [link.get("name") for link in ET.parse(URDF).getroot().iter("link")]


@pytest.fixture(scope="module")
def meshcat():
    return start_meshcat()


@pytest.fixture(scope="module")
def single(meshcat, tmp_path_factory):
    """One AFSNC run of 1 s drawn and recorded in ``meshcat``, and its replay."""
    scenario = short_scenario(DURATION)
    runs = simulate_in_meshcat(scenario, ["afsnc"], meshcat, rate=0.0, live=False)
    path = tmp_path_factory.mktemp("replay") / "afsnc.html"
    write_replay(meshcat, path)
    html = path.read_text()
    tracks, fps = animation_tracks(html)
    return dict(
        scenario=scenario,
        run=runs[0],
        path=path,
        html=html,
        tracks=tracks,
        fps=fps,
        meshcat=meshcat,
    )


def _listening_addresses(port):
    """Local addresses (hex, as in /proc/net/tcp*) of the sockets listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, port_hex = fields[1].split(":")
            if fields[3] == "0A" and int(port_hex, 16) == port:  # 0A = LISTEN
                out.append(address)
    return out


def test_default_meshcat_listens_on_loopback_only(meshcat):
    addresses = _listening_addresses(meshcat.port())
    if not addresses:
        pytest.skip("no /proc/net/tcp to read listening sockets from")
    # 127.0.0.1 is 0100007F (little-endian hex); ::1 is 15 zero bytes then 01.
    loopback = {"0100007F", "00000000000000000000000001000000"}
    assert set(addresses) <= loopback, addresses
    assert meshcat.web_url().startswith("http://localhost:")


@pytest.mark.parametrize(
    "host, port, field",
    [
        ("", None, "meshcat.host"),
        ("local host", None, "meshcat.host"),
        ("localhost", 0, "meshcat.port"),
        ("localhost", 70000, "meshcat.port"),
        ("localhost", "7000", "meshcat.port"),
    ],
)
def test_bad_meshcat_options_name_the_field(host, port, field):
    with pytest.raises(ConfigError) as info:
        start_meshcat(host, port)
    assert info.value.field == field


def test_taken_port_is_a_config_error(meshcat):
    with pytest.raises(ConfigError) as info:
        start_meshcat("localhost", meshcat.port())
    assert info.value.field == "meshcat.port"


@pytest.mark.parametrize("link", LINKS)
@pytest.mark.parametrize("which", ["actual", "desired/arm"])
def test_scene_holds_every_link_of_both_arms(single, link, which):
    assert single["meshcat"].HasPath(f"/drake/afsnc/{which}/two_link_arm/{link}")


@pytest.mark.parametrize("which", ["actual", "desired"])
def test_tip_paths_are_drawn(single, which):
    assert single["meshcat"].HasPath(f"/drake/afsnc/tip_path/{which}")


def test_recording_has_one_frame_per_publish(single):
    keys = single["tracks"][("/drake/afsnc/actual/two_link_arm/link1", ".quaternion")]
    assert single["fps"] == FPS
    # Publishes at k/32 s for k = 0..32 over a 1 s run.
    assert [frame for frame, _ in keys] == list(range(int(DURATION * FPS) + 1))


def _angle_about_minus_y(quaternion):
    """Rotation angle about -y of a three.js quaternion [x, y, z, w]."""
    x, y, z, w = quaternion
    assert abs(x) < 1e-12 and abs(z) < 1e-12
    return 2.0 * np.arctan2(-y, w)


def _expected_angles(single, which, t):
    """(link1 angle, link2 angle in the world) at t: from the log for the simulated arm,
    from the paper's reference qd1 = 0.1 cos 0.5t, qd2 = 0.1 sin 0.5t for the ghost."""
    if which == "actual":
        result = single["run"].result
        k = int(round(t / single["scenario"].control_period))
        assert abs(result.t[k] - t) < 1e-12
        q = result.q[k]
    else:
        q = np.array([0.1 * np.cos(0.5 * t), 0.1 * np.sin(0.5 * t)])
    return q[0], q[0] + q[1]


@pytest.mark.parametrize("which", ["actual", "desired/arm"])
@pytest.mark.parametrize("link_index", [0, 1])
def test_recorded_link_angles_follow_the_run(single, which, link_index):
    link = ("link1", "link2")[link_index]
    keys = dict(single["tracks"][(f"/drake/afsnc/{which}/two_link_arm/{link}", ".quaternion")])
    # Frames 0, 4, 8, ... are at multiples of 0.125 s = 25 control periods: logged.
    for frame in range(0, int(DURATION * FPS) + 1, 4):
        t = frame / FPS
        expected = _expected_angles(single, which.split("/")[0], t)[link_index]
        assert _angle_about_minus_y(keys[frame]) == pytest.approx(expected, abs=1e-9)


def test_link2_frame_sits_at_the_end_of_link1(single):
    keys = dict(single["tracks"][("/drake/afsnc/actual/two_link_arm/link2", ".position")])
    for frame in range(0, int(DURATION * FPS) + 1, 8):
        q1 = _expected_angles(single, "actual", frame / FPS)[0]
        # l1 = 1 m; a positive angle about -y lifts the tip (+z).
        np.testing.assert_allclose(keys[frame], [np.cos(q1), 0.0, np.sin(q1)], atol=1e-9)


def test_replay_loads_nothing_from_the_network(single):
    html = single["html"]
    assert not re.search(r"<script[^>]*\bsrc=", html)
    assert not re.search(r"<link[^>]*\bhref=\"https?:", html)
    assert not re.search(r"<img[^>]*\bsrc=\"https?:", html)


def test_replay_file_is_the_static_html(single):
    assert single["html"].lstrip().lower().startswith("<!doctype html") or single[
        "html"
    ].lstrip().lower().startswith("<html")
    assert any(c.get("type") == "set_animation" for c in commands(single["html"]))
    # No temporary file is left beside it.
    assert [p.name for p in single["path"].parent.iterdir()] == ["afsnc.html"]


def test_drawing_does_not_change_the_simulation(single):
    plain = simulate(single["scenario"], "afsnc")
    drawn = single["run"].result
    # The visualizers only read ports; their publish times break the integrator's steps
    # at other instants, so the two agree to the integrator's accuracy, not bitwise.
    np.testing.assert_allclose(drawn.q, plain.q, atol=1e-7)
    np.testing.assert_allclose(drawn.tau, plain.tau, atol=1e-4)


@pytest.fixture(scope="module")
def four(tmp_path_factory):
    """All four controllers, 0.25 s, in one Meshcat and one replay."""
    meshcat = start_meshcat()
    kinds = list(CONTROLLER_COLORS)
    runs = simulate_in_meshcat(short_scenario(0.25), kinds, meshcat, rate=0.0, live=False)
    html = meshcat.StaticHtml()
    return dict(
        meshcat=meshcat, runs=runs, kinds=kinds, html=html, tracks=animation_tracks(html)[0]
    )


@pytest.mark.parametrize("kind", list(CONTROLLER_COLORS))
def test_compare_puts_every_controller_in_one_animation(four, kind):
    keys = four["tracks"][(f"/drake/{kind}/actual/two_link_arm/link1", ".quaternion")]
    assert [f for f, _ in keys] == list(range(int(0.25 * FPS) + 1))
    assert four["meshcat"].HasPath(f"/drake/labels/{kind}")


def test_compare_arms_do_not_overlap(four):
    offsets = np.array([r.view.offset for r in four["runs"]])
    # Each arm is 2 m long (two 1 m links) and stays within about 0.5 m of z = 0 here.
    for i in range(4):
        for j in range(i + 1, 4):
            dx, _, dz = np.abs(offsets[i] - offsets[j])
            assert dx > 2.0 or dz > 0.5, (i, j, offsets)


def test_compare_colours_each_arm(four):
    colours = {}
    for cmd in commands(four["html"]):
        m = re.match(r"/drake/(\w+)/actual/two_link_arm/link1/", cmd.get("path", ""))
        if cmd.get("type") == "set_object" and m:
            colours[m.group(1)] = cmd["object"]["materials"][0]["color"]
    for kind, rgba in CONTROLLER_COLORS.items():
        # three.js colours are 0xRRGGBB integers.
        got = [(colours[kind] >> shift) & 0xFF for shift in (16, 8, 0)]
        expected = [255 * c for c in (rgba.r(), rgba.g(), rgba.b())]
        np.testing.assert_allclose(got, expected, atol=1.0, err_msg=kind)


@pytest.fixture
def short_yaml(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("duration: 0.25\n")
    return path


def test_cli_run_writes_a_replay(short_yaml, tmp_path, capsys):
    replay = tmp_path / "run.html"
    assert (
        main(["run", str(short_yaml), "--out", str(tmp_path / "out"), "--replay", str(replay)]) == 0
    )
    assert (tmp_path / "out" / "log.npz").exists()
    tracks, _ = animation_tracks(replay.read_text())
    assert ("/drake/afsnc/actual/two_link_arm/link2", ".quaternion") in tracks
    assert f"wrote replay {replay}" in capsys.readouterr().out


def test_cli_live_prints_a_loopback_url(short_yaml, tmp_path, capsys):
    assert (
        main(["run", str(short_yaml), "--out", str(tmp_path / "out"), "--meshcat", "--rate", "0"])
        == 0
    )
    assert re.search(r"Meshcat: open http://localhost:\d+ ", capsys.readouterr().out)


@pytest.mark.parametrize(
    "args, field",
    [
        (["--rate", "2"], "--meshcat"),
        (["--meshcat-port", "7001"], "--meshcat"),
        (["--replay", "replay.txt"], "--replay"),
        (["--meshcat", "--rate", "-1"], "--rate"),
        (["--meshcat", "--meshcat-port", "70000"], "--meshcat-port"),
    ],
)
def test_cli_bad_meshcat_options_exit_2(short_yaml, tmp_path, capsys, args, field):
    out = tmp_path / "out"
    assert main(["run", str(short_yaml), "--out", str(out)] + args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"error: {field}:" in err[0]
    assert not out.exists()


def test_watch_example_runs_and_writes_its_replay(tmp_path):
    import runpy

    example = Path(__file__).resolve().parents[3] / "examples" / "watch_in_meshcat.py"
    replay = tmp_path / "watch.html"
    namespace = runpy.run_path(str(example), run_name="example")
    runs = namespace["main"](
        ["--duration", "0.25", "--rate", "0", "--no-wait", "--replay", str(replay)]
    )
    assert [r.kind for r in runs] == ["afsnc"]
    tracks, fps = animation_tracks(replay.read_text())
    keys = tracks[("/drake/afsnc/desired/arm/two_link_arm/link1", ".quaternion")]
    assert len(keys) == int(0.25 * fps) + 1


def _diverge_for(kind, monkeypatch):
    """Makes run_loop raise SimulationDiverged for controller ``kind`` only."""
    import afsnc_drake.loop.simulation as simulation
    from afsnc_drake.errors import SimulationDiverged

    real = simulation.run_loop

    def run_loop(loop, simulator=None):
        if loop.kind == kind:
            raise SimulationDiverged(0.125, 1, "|q| exceeded the bound")
        return real(loop, simulator)

    monkeypatch.setattr(simulation, "run_loop", run_loop)


def test_keep_going_records_a_diverged_run_and_runs_the_rest(monkeypatch):
    _diverge_for("nnsmc", monkeypatch)
    meshcat = start_meshcat()
    runs = simulate_in_meshcat(
        short_scenario(0.1),
        ["smc", "nnsmc", "afsnc"],
        meshcat,
        rate=0.0,
        live=False,
        keep_going=True,
    )
    assert [r.error is None for r in runs] == [True, False, True]
    assert runs[1].error.time == 0.125 and runs[1].result is None
    assert runs[2].result.q.shape == (21, 2)
    # The recording was still published: the other two arms animate.
    tracks, _ = animation_tracks(meshcat.StaticHtml())
    assert ("/drake/afsnc/actual/two_link_arm/link1", ".quaternion") in tracks


def test_cli_run_that_diverges_still_writes_its_replay(monkeypatch, short_yaml, tmp_path, capsys):
    _diverge_for("afsnc", monkeypatch)
    replay = tmp_path / "diverged.html"
    assert (
        main(["run", str(short_yaml), "--out", str(tmp_path / "out"), "--replay", str(replay)]) == 3
    )
    assert "diverged at t = 0.1250 s, joint 2" in capsys.readouterr().err
    assert replay.exists() and not (tmp_path / "out").exists()


def test_cli_compare_writes_one_replay_with_the_four_arms(short_yaml, tmp_path, capsys):
    replay = tmp_path / "compare.html"
    out = tmp_path / "cmp"
    assert (
        main(
            ["compare", str(short_yaml), "--out", str(out), "--no-figures", "--replay", str(replay)]
        )
        == 0
    )
    tracks, _ = animation_tracks(replay.read_text())
    for kind in paper_kinds():  # compare's default kinds
        assert (f"/drake/{kind}/actual/two_link_arm/link1", ".quaternion") in tracks
        assert (f"/drake/{kind}/desired/arm/two_link_arm/link1", ".quaternion") in tracks
        assert (out / kind / "log.npz").exists()
    assert (out / "table.md").exists()


def test_cli_compare_with_a_diverging_controller_keeps_the_others(
    monkeypatch, short_yaml, tmp_path, capsys
):
    _diverge_for("nnsmac", monkeypatch)
    out = tmp_path / "cmp"
    assert (
        main(
            [
                "compare",
                str(short_yaml),
                "--out",
                str(out),
                "--no-figures",
                "--replay",
                str(tmp_path / "c.html"),
            ]
        )
        == 3
    )
    assert "nnsmac  DIVERGED" in capsys.readouterr().out
    assert (out / "afsnc" / "log.npz").exists() and not (out / "nnsmac" / "log.npz").exists()


@pytest.mark.parametrize("ghost, tip_paths", [(False, False), (True, False), (False, True)])
def test_add_arm_view_draws_only_what_is_asked(ghost, tip_paths):
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from afsnc_drake.loop.assembly import add_closed_loop
    from afsnc_drake.views.arm_view import add_arm_view

    meshcat = start_meshcat()
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, short_scenario(0.05), "smc")
    add_arm_view(builder, loop, meshcat, prefix="mine", ghost=ghost, tip_paths=tip_paths)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.05)
    assert meshcat.HasPath("/drake/mine/actual/two_link_arm/link2")
    assert meshcat.HasPath("/drake/mine/desired/arm/two_link_arm/link2") == ghost
    assert meshcat.HasPath("/drake/mine/tip_path/actual") == tip_paths
