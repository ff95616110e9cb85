"""The bad inputs the tests throw at the command line (``tests/test_validation.py``,
``tests/test_atomic_outputs.py``), also listed with their messages in docs/ROBUSTNESS.md
(``docs/make_robustness.py`` regenerates it)."""

import contextlib
import dataclasses
import io
from pathlib import Path

_UNDERACTUATED_URDF = """<?xml version="1.0"?>
<robot name="passive_elbow">
  <link name="link1"><inertial><origin xyz="1 0 0"/><mass value="1"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="1 0 0"/><mass value="1"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="joint1" type="continuous"><parent link="world"/><child link="link1"/>
    <axis xyz="0 -1 0"/></joint>
  <joint name="joint2" type="continuous"><parent link="link1"/><child link="link2"/>
    <origin xyz="1 0 0"/><axis xyz="0 -1 0"/></joint>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1"/></transmission>
</robot>
"""


@dataclasses.dataclass(frozen=True)
class BadInput:
    """One bad scenario tried on ``afsnc-drake run``.

    Attributes:
        what: a short description (the doc's first column).
        yaml: the scenario file's text.
        field: the field path the error must name.
        files: other files written beside the scenario (name -> text).
    """

    what: str
    yaml: str
    field: str
    files: tuple = ()


#: Every class of bad input of THEORY.md section 6, as a scenario file.
BAD_INPUTS = (
    BadInput("YAML syntax error", "duration: [20\n", "scenario"),
    BadInput("YAML root is a list", "- 1\n- 2\n", "scenario"),
    BadInput("unknown top-level key", "durration: 20\n", "durration"),
    BadInput("unknown controller kind", "controllers:\n  pid: {k1: 1}\n", "controllers.pid"),
    BadInput(
        "unknown controller field", "controllers:\n  afsnc: {widht: 1}\n", "controllers.afsnc.widht"
    ),
    BadInput("unknown disturbance kind", "disturbance: !Gaussian {}\n", "disturbance"),
    BadInput("text where a number belongs", "duration: twenty\n", "duration"),
    BadInput(
        "true where a number belongs", "controllers:\n  smc: {k1: true}\n", "controllers.smc.k1"
    ),
    BadInput(
        "nested list for a gain", "controllers:\n  smc: {k1: [[1, 2]]}\n", "controllers.smc.k1"
    ),
    BadInput("duration <= 0", "duration: -1\n", "duration"),
    BadInput("duration NaN", "duration: .nan\n", "duration"),
    BadInput("control period 0", "control_period: 0\n", "control_period"),
    BadInput("control period infinite", "control_period: .inf\n", "control_period"),
    BadInput(
        "control period too small for the duration", "control_period: 1.0e-9\n", "control_period"
    ),
    BadInput("duration shorter than one period", "duration: 0.001\n", "duration"),
    BadInput("negative gain", "controllers:\n  smc: {k1: -15}\n", "controllers.smc.k1"),
    BadInput("zero switching gain", "controllers:\n  nnsmc: {k2: 0}\n", "controllers.nnsmc.k2"),
    BadInput("zero RBF width", "controllers:\n  afsnc: {width: 0}\n", "controllers.afsnc.width"),
    BadInput("r <= 0", "controllers:\n  afsnc: {r: 0}\n", "controllers.afsnc.r"),
    BadInput("NaN gain", "controllers:\n  afsnc: {phi2: .nan}\n", "controllers.afsnc.phi2"),
    BadInput(
        "b < 1", "controllers:\n  nnsmac: {num_centers: 0}\n", "controllers.nnsmac.num_centers"
    ),
    BadInput(
        "b not an integer",
        "controllers:\n  afsnc: {num_centers: 1.5}\n",
        "controllers.afsnc.num_centers",
    ),
    BadInput(
        "b absurdly large",
        "controllers:\n  afsnc: {num_centers: 100000000}\n",
        "controllers.afsnc.num_centers",
    ),
    BadInput(
        "negative c_span", "controllers:\n  afsnc: {c_span: -1}\n", "controllers.afsnc.c_span"
    ),
    BadInput(
        "xi_max below xi0",
        "controllers:\n  nnsmac: {xi0: 10, xi_max: 5}\n",
        "controllers.nnsmac.xi_max",
    ),
    BadInput(
        "unknown switching mode",
        "controllers:\n  afsnc: {switching: tanh}\n",
        "controllers.afsnc.switching",
    ),
    BadInput(
        "zero boundary layer",
        "controllers:\n  afsnc: {switching: saturation, boundary: 0}\n",
        "controllers.afsnc.boundary",
    ),
    BadInput(
        "gain list of the wrong length",
        "controllers:\n  afsnc: {k1: [15, 15, 15]}\n",
        "controllers.afsnc.k1",
    ),
    BadInput(
        "bad gain of a controller not run",
        "controllers:\n  smc: {lam: -1}\n",
        "controllers.smc.lam",
    ),
    BadInput("missing model file", "plant: {model: no_such_arm.urdf}\n", "plant.model"),
    BadInput(
        "model not fully actuated",
        "plant: {model: passive_elbow.urdf}\n",
        "plant.model",
        (("passive_elbow.urdf", _UNDERACTUATED_URDF),),
    ),
    BadInput(
        "model that is not URDF",
        "plant: {model: broken.urdf}\n",
        "plant.model",
        (("broken.urdf", "<robot name='x'><link name='a'>\n"),),
    ),
    BadInput("negative gravity", "plant: {gravity: -9.8}\n", "plant.gravity"),
    BadInput("wrong number of masses", "plant: {masses: [1, 1, 1]}\n", "plant.masses"),
    BadInput("zero mass", "plant: {masses: [1, 0]}\n", "plant.masses"),
    BadInput(
        "negative friction", "plant: {viscous_friction: [0.1, -0.1]}\n", "plant.viscous_friction"
    ),
    BadInput(
        "initial q of the wrong length", "initial_state: {q: [0.1, 0.2, 0.3]}\n", "initial_state.q"
    ),
    BadInput("absurd initial velocity", "initial_state: {v: [1.0e4, 0]}\n", "initial_state.v"),
    BadInput(
        "negative reference frequency",
        "reference: {frequency: [-0.5, 0.5]}\n",
        "reference.frequency",
    ),
    BadInput(
        "reference too fast to be finite",
        "reference: {frequency: [1.0e300, 0.5]}\n",
        "reference.frequency",
    ),
    BadInput(
        "uniform disturbance with high <= low",
        "disturbance: !Uniform {low: [0, 0], high: [1, 0]}\n",
        "disturbance.high",
    ),
    BadInput(
        "uniform disturbance period 0", "disturbance: !Uniform {period: 0}\n", "disturbance.period"
    ),
    BadInput("negative disturbance seed", "disturbance: !Uniform {seed: -1}\n", "disturbance.seed"),
    BadInput(
        "effectiveness above 1", "faults: {effectiveness: [1.5, 1]}\n", "faults.effectiveness"
    ),
    BadInput("negative fault time", "faults: {fault_time: -1}\n", "faults.fault_time"),
    BadInput("zero torque limit", "faults: {torque_limit: [0, 10]}\n", "faults.torque_limit"),
    BadInput("torque limit as a scalar", "faults: {torque_limit: 10}\n", "faults.torque_limit"),
    BadInput(
        "sensor noise with n instead of 2n values",
        "faults: {sensor_noise_std: [0.001, 0.001]}\n",
        "faults.sensor_noise_std",
    ),
    BadInput(
        "negative sensor noise",
        "faults: {sensor_noise_std: [0.001, 0, 0, -1]}\n",
        "faults.sensor_noise_std",
    ),
    BadInput("negative noise seed", "faults: {seed: -3}\n", "faults.seed"),
    BadInput(
        "negative leakage coefficient",
        "controllers:\n  nnsmc: {leakage: sigma, sigma_w: -0.1}\n",
        "controllers.nnsmc.sigma_w",
    ),
    BadInput(
        "leakage that leaks nothing",
        "controllers:\n  nnsmc: {leakage: e}\n",
        "controllers.nnsmc.sigma_w",
    ),
    BadInput(
        "unknown leakage mode",
        "controllers:\n  nnsmc: {leakage: lasso}\n",
        "controllers.nnsmc.leakage",
    ),
    BadInput(
        "zero weight bound", "controllers:\n  afsnc: {w_max: [0, 1]}\n", "controllers.afsnc.w_max"
    ),
    BadInput(
        "negative dead zone",
        "controllers:\n  afsnc: {dead_zone: -0.1}\n",
        "controllers.afsnc.dead_zone",
    ),
    BadInput(
        "anti-windup with no limit anywhere",
        "controllers:\n  nnsmac: {anti_windup: true}\n",
        "controllers.nnsmac.anti_windup",
    ),
    BadInput(
        "zero controller torque limit",
        "controllers:\n  smc: {torque_limit: [0, 1]}\n",
        "controllers.smc.torque_limit",
    ),
    BadInput(
        "infinite controller torque limit",
        "controllers:\n  afsnc: {torque_limit: [10, .inf]}\n",
        "controllers.afsnc.torque_limit",
    ),
    BadInput(
        "NaN leakage coefficient",
        "controllers:\n  nnsmac: {leakage: sigma, sigma_w: .nan}\n",
        "controllers.nnsmac.sigma_w",
    ),
    BadInput(
        "anti-windup not true or false",
        "faults: {torque_limit: [40, 15]}\ncontrollers:\n  nnsmac: {anti_windup: 1}\n",
        "controllers.nnsmac.anti_windup",
    ),
    BadInput(
        "weight bound as a scalar",
        "controllers:\n  afsnc: {w_max: 5}\n",
        "controllers.afsnc.w_max",
    ),
    BadInput(
        "dead zone of the wrong length",
        "controllers:\n  nnsmc: {dead_zone: [0.1, 0.1, 0.1]}\n",
        "controllers.nnsmc.dead_zone",
    ),
    BadInput(
        "fractional delay compensation",
        "controllers:\n  afsnc: {delay_compensation: 1.5}\n",
        "controllers.afsnc.delay_compensation",
    ),
    BadInput("negative plant time step", "plant: {time_step: -0.001}\n", "plant.time_step"),
    BadInput(
        "negative actuation delay", "faults: {actuation_delay: -1}\n", "faults.actuation_delay"
    ),
    BadInput("unknown interface kind", "interface: {kind: ros}\n", "interface.kind"),
    BadInput(
        "watchdog shorter than two periods",
        "interface: {kind: lcm, watchdog: 0.001}\n",
        "interface.watchdog",
    ),
)


def try_bad_input(case, folder, controller="afsnc"):
    """Runs ``afsnc-drake run`` on one bad scenario.

    Args:
        case: a :class:`BadInput`.
        folder: an empty folder for the scenario, its files and the (absent) output.
        controller: the controller kind to run.

    Returns:
        (exit status, stderr text, whether the output folder exists afterwards).
    """
    from afsnc_drake.cli import main

    folder = Path(folder)
    for name, text in case.files:
        (folder / name).write_text(text)
    path = folder / "scenario.yaml"
    path.write_text(case.yaml)
    out = folder / "out"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(["run", str(path), "--controller", controller, "--out", str(out)])
    return status, err.getvalue(), out.exists()


#: Command-line mistakes (what, argv with ``{dir}`` for a scratch folder holding a file
#: ``taken``).
CLI_MISTAKES = (
    ("unknown controller", ["run", "--controller", "pid"]),
    ("unknown option", ["compare", "--bogus"]),
    ("no subcommand", []),
    ("missing scenario file", ["run", "{dir}/no_such.yaml", "--out", "{dir}/out"]),
    ("unknown preset", ["run", "paper-fast", "--out", "{dir}/out"]),
    ("--out is an existing file", ["run", "--out", "{dir}/taken"]),
    ("--out inside a file", ["compare", "--out", "{dir}/taken/sub"]),
)


FUZZ_FIELDS = (
    "duration",
    "control_period",
    "name",
    "plant.model",
    "plant.gravity",
    "plant.masses",
    "plant.viscous_friction",
    "plant.coulomb_friction",
    "initial_state.q",
    "initial_state.v",
    "reference.amplitude",
    "reference.frequency",
    "reference.phase",
    "reference.offset",
    "faults.effectiveness",
    "faults.fault_time",
    "faults.torque_limit",
    "faults.sensor_noise_std",
    "faults.seed",
) + tuple(
    f"controllers.{kind}.{name}"
    for kind in ("smc", "afsnc")
    for name in (
        "k1",
        "k2",
        "lam",
        "phi1",
        "phi2",
        "r",
        "q_gain",
        "num_centers",
        "width",
        "c_span",
        "xi0",
        "gamma_xi",
        "sigma_xi",
        "xi_max",
        "switching",
        "boundary",
    )
)
FUZZ_VALUES = (
    "-1",
    "0",
    "1.0e300",
    "x",
    "[]",
    "[1]",
    "[1, 2]",
    "{}",
    "null",
    "true",
    ".nan",
    "[1, .inf]",
    "1e-3",
)


def _nested_yaml(path, value):
    """``a.b.c`` and ``v`` -> ``a: {b: {c: v}}``."""
    *parents, name = path.split(".")
    text = f"{name}: {value}"
    for parent in reversed(parents):
        text = f"{parent}: {{{text}}}"
    return text + "\n"
