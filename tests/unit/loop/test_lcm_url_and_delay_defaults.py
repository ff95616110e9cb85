"""Issue 21, item 7: LCM URLs parsed and refused up front (config.checks.lcm_url, the
constraint of interface.lcm_url and of --lcm-url), and delay_compensation's default (the
loop's known delay) with the combinations the delay analysis refuses or warns about."""

import warnings
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from afsnc_drake.cli.app import main
from afsnc_drake.config import checks
from afsnc_drake.config.params import ControllerParams, with_known_delay
from afsnc_drake.config.scenario import INTERFACE_DELAY, load_scenario
from afsnc_drake.errors import ConfigError
from afsnc_drake.loop.assembly import build_closed_loop
from afsnc_drake.loop.lcm_loop import add_lcm_closed_loop
from afsnc_drake.model.resolve import validate_scenario

REPO = Path(__file__).resolve().parents[3]
IIWA_LCM = REPO / "scenarios" / "iiwa14_lcm.yaml"

ACCEPTED = [
    "memq://",
    "udpm://239.255.76.67:7667?ttl=0",
    "udpm://239.255.76.67:7667?ttl=1",
    "udpm://239.255.76.67:7667",  # LCM's default ttl is 0
    "udpm://224.0.0.1:1",
    "udpm://239.255.255.255:65535?ttl=0",
]
REFUSED = {
    "not a url": "not an LCM URL",
    "": "must be an LCM URL",
    "udpm://239.255.76.67:99999?ttl=0": "the port '99999' is not an integer in 1-65535",
    "udpm://239.255.76.67:0?ttl=0": "the port '0'",
    "udpm://239.255.76.67:port?ttl=0": "the port 'port'",
    "udpm://10.0.0.1:7667?ttl=0": "10.0.0.1 is not a multicast address",
    "udpm://127.0.0.1:7667?ttl=0": "127.0.0.1 is not a multicast address",
    "udpm://240.0.0.1:7667?ttl=0": "240.0.0.1 is not a multicast address",
    "udpm://239.255.76:7667?ttl=0": "is not a dotted IPv4 address",
    "udpm://239.255.76.300:7667?ttl=0": "is not a dotted IPv4 address",
    "udpm://239.255.76.67:7667?ttl=2": "ttl='2' is not 0 or 1",
    "udpm://239.255.76.67:7667?ttl=": "ttl='' is not 0 or 1",
    "udpm://239.255.76.67:7667?recv_buf_size=1": "the option 'recv_buf_size=1' is not accepted",
    "file:///tmp/x.log": "the scheme 'file' is not accepted",
    "tcpq://localhost:7700": "the scheme 'tcpq' is not accepted",
    "memq://x": "not of the accepted form",
}


@pytest.mark.parametrize("url", ACCEPTED)
def test_an_accepted_lcm_url_is_returned_unchanged(url):
    assert checks.lcm_url(url, "interface.lcm_url") == url


@pytest.mark.parametrize("url", list(REFUSED))
def test_a_refused_lcm_url_names_the_field_and_why(url):
    with pytest.raises(ConfigError) as err:
        checks.lcm_url(url, "interface.lcm_url")
    assert err.value.field == "interface.lcm_url"
    assert REFUSED[url] in err.value.message and "udpm://ADDR:PORT?ttl=N" in err.value.message


@pytest.mark.parametrize("value", [None, 7667, ["memq://"]])
def test_a_non_string_lcm_url_is_refused(value):
    with pytest.raises(ConfigError, match="must be an LCM URL"):
        checks.lcm_url(value, "--lcm-url")


def _scenario_file(tmp_path, url, extra=""):
    text = IIWA_LCM.read_text().replace('lcm_url: "memq://"', f"lcm_url: '{url}'")
    text = text.replace("model: models/", f"model: {REPO}/models/") + extra
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("url", ["not a url", "udpm://239.255.76.67:99999?ttl=0", "file:///x"])
def test_run_refuses_a_bad_interface_lcm_url_in_one_line_writing_nothing(tmp_path, capsys, url):
    out = tmp_path / "out"
    assert main(["run", str(_scenario_file(tmp_path, url)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("afsnc-drake: error: interface.lcm_url: ")
    assert not out.exists()


@pytest.mark.parametrize("command", ["drive", "sim-robot"])
@pytest.mark.parametrize("url", ["not a url", "udpm://10.0.0.1:7667?ttl=0"])
def test_drive_and_sim_robot_refuse_a_bad_lcm_url_at_once(tmp_path, capsys, command, url):
    out = tmp_path / "out"
    argv = [command, str(IIWA_LCM), "--lcm-url", url, "--out", str(out)]
    assert main(argv) == 2  # (before: drive waited forever on 'not a url')
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("afsnc-drake: error: --lcm-url: ")
    assert not out.exists()


def test_a_direct_scenario_with_a_bad_lcm_url_is_refused_too():
    scenario = load_scenario(str(IIWA_LCM))
    scenario.interface.kind, scenario.interface.lcm_url = "direct", "udpm://1.2.3.4:1"
    with pytest.raises(ConfigError, match="^interface.lcm_url: "):
        validate_scenario(scenario)


# --- delay_compensation's default ---------------------------------------------------------------
def test_the_known_delays_by_hand():
    assert INTERFACE_DELAY == {"direct": 0, "lcm": 1}
    assert ControllerParams().delay_compensation is None
    assert with_known_delay(ControllerParams(), 1).delay_compensation == 1
    explicit = ControllerParams(delay_compensation=0)
    assert with_known_delay(explicit, 1) is explicit  # an explicit value is kept


def _without_compensation(path=IIWA_LCM):
    scenario = load_scenario(str(path))
    for kind in ("smc", "nnsmc", "nnsmac", "afsnc"):
        getattr(scenario.controllers, kind).delay_compensation = None
    return scenario


def test_through_lcm_the_default_compensates_one_sample():
    scenario = _without_compensation()
    loop = add_lcm_closed_loop(DiagramBuilder(), scenario, "afsnc")
    assert loop.controller.params.delay_compensation == 1 and loop.compensator is not None


def test_directly_the_default_is_zero_even_with_an_actuation_delay_fault():
    scenario = _without_compensation()
    scenario.interface.kind = "direct"
    scenario.faults.actuation_delay = 1
    scenario.duration = 0.01
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (the delayed-gain check: tested below)
        loop = build_closed_loop(scenario, "afsnc")
    assert loop.controller.params.delay_compensation == 0


def test_an_explicit_zero_through_lcm_stays_zero():
    scenario = _without_compensation()
    scenario.controllers.afsnc.delay_compensation = 0
    loop = add_lcm_closed_loop(DiagramBuilder(), scenario, "afsnc")
    assert loop.controller.params.delay_compensation == 0 and loop.compensator is None


@pytest.mark.parametrize("h", [0.005, 0.001])
def test_compensation_with_a_discrete_plant_is_refused_naming_both_fields(h):
    scenario = _without_compensation()
    scenario.plant.time_step = h
    with pytest.raises(ConfigError) as err:
        add_lcm_closed_loop(DiagramBuilder(), scenario, "afsnc")
    assert err.value.field == "controllers.afsnc.delay_compensation"
    assert "plant.time_step" in err.value.message and "default through LCM" in err.value.message
    scenario.controllers.afsnc.delay_compensation = 0  # the way out it names
    add_lcm_closed_loop(DiagramBuilder(), scenario, "afsnc")


def test_the_direct_loop_with_a_discrete_plant_keeps_its_compensation():
    # measured: the direct loop with actuation_delay 1, compensation 1 and h = T tracks
    # (docs/HARDWARE.md); only the LCM loop is refused
    scenario = _without_compensation()
    scenario.interface.kind = "direct"
    scenario.plant.time_step = 0.005
    scenario.faults.actuation_delay = 1
    scenario.controllers.afsnc.delay_compensation = 1
    scenario.duration = 0.01
    loop = build_closed_loop(scenario, "afsnc")
    assert loop.controller.params.delay_compensation == 1


def test_run_refuses_compensation_with_a_discrete_plant_in_one_line(tmp_path, capsys):
    path = _scenario_file(tmp_path, "memq://")
    text = path.read_text().replace("  gravity: 9.81", "  gravity: 9.81\n  time_step: 0.005")
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("afsnc-drake: error: controllers.afsnc.delay_compensation: is 1")
    assert not out.exists()


def test_gains_beyond_the_delayed_loop_limit_are_warned_about_naming_the_fields():
    scenario = _without_compensation()
    scenario.controllers.afsnc.delay_compensation = 0
    scenario.controllers.afsnc.k1 = np.asarray(scenario.controllers.afsnc.k1) * 1.5
    with pytest.warns(UserWarning) as record:
        add_lcm_closed_loop(DiagramBuilder(), scenario, "afsnc")
    text = str(record[0].message)
    assert text.startswith("controllers.afsnc.k1: with 1 sample of actuation delay left")
    assert "controllers.afsnc.delay_compensation: 0" in text and "0.942" in text


def test_the_scenario_gains_inside_the_limit_or_compensated_give_no_warning():
    scenario = _without_compensation()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        add_lcm_closed_loop(DiagramBuilder(), scenario, "afsnc")  # compensated: none
        scenario.controllers.afsnc.delay_compensation = 0
        # a = 0.76 < 0.942: inside the one-sample limit (it still tracks poorly: the
        # linear analysis of docs/ARMS.md leaves out the fast surface's steeper slope)
        add_lcm_closed_loop(DiagramBuilder(), scenario, "afsnc")


def test_the_lcm_default_is_bit_identical_to_an_explicit_one():
    from afsnc_drake.loop.simulation import run_loop

    runs = []
    for value in (None, 1):
        scenario = _without_compensation()
        scenario.controllers.afsnc.delay_compensation = value
        scenario.duration = 0.2
        runs.append(run_loop(build_closed_loop(scenario, "afsnc"), true_f=False))
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
