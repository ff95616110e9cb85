"""The bad inputs the tests throw at the command line (``tests/contract/test_validation.py``,
``tests/unit/files/test_atomic_outputs.py``), also listed with their messages in docs/ROBUSTNESS.md
(``docs/make_robustness.py`` regenerates it)."""

import contextlib
import dataclasses
import io
from pathlib import Path

import numpy as np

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


def arm_urdf(m1="1.0", m2="1.0", joint2="", joint2_type="continuous", inertia2="0"):
    """A planar 2-link point-mass arm (the paper's, without visuals) with changes to its
    second link and joint, for the model checks."""
    return f"""<?xml version="1.0"?>
<robot name="test_arm">
  <link name="link1"><inertial><origin xyz="1 0 0"/><mass value="{m1}"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="1 0 0"/><mass value="{m2}"/>
    <inertia ixx="{inertia2}" ixy="0" ixz="0" iyy="{inertia2}" iyz="0" izz="{inertia2}"/>
    </inertial></link>
  <joint name="joint1" type="continuous"><parent link="world"/><child link="link1"/>
    <axis xyz="0 -1 0"/></joint>
  <joint name="joint2" type="{joint2_type}"><parent link="link1"/><child link="link2"/>
    <origin xyz="1 0 0"/><axis xyz="0 -1 0"/>{joint2}</joint>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1"/></transmission>
  <transmission name="t2"><type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor2"/></transmission>
</robot>
"""


def alias_bomb(levels=9, width=9):
    """YAML whose anchor ``_l{levels-1}`` expands to width**levels numbers (a "billion
    laughs"); private root keys (``_...``) are the loader's templates."""
    lines = [f"_l0: &l0 [{', '.join(['1.0'] * width)}]"]
    for i in range(1, levels):
        lines.append(f"_l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]")
    return "\n".join(lines) + "\n"


def _npz_bytes(**arrays):
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


_LIMITED_JOINT = '<limit effort="100" velocity="10" lower="-1" upper="1"/>'
_WEAK_JOINT = '<limit effort="2" velocity="100" lower="-3" upper="3"/>'


@dataclasses.dataclass(frozen=True)
class BadInput:
    """One bad input tried on the command line.

    Attributes:
        what: a short description (the doc's first column).
        yaml: the text of the scenario file (of the sweep file for ``command="sweep"``).
        field: the field path (or option) the error must name.
        files: other files written beside it (name -> text, or -> bytes).
        command: ``run`` (default), ``compare`` or ``sweep``.
        args: extra command-line arguments; ``{dir}`` is the scratch folder.
        expect: the exit status the contract asks for: 2 (refused, the default) or 0
            (runs, with a one-line warning on stderr naming ``field``).
    """

    what: str
    yaml: str
    field: str
    files: tuple = ()
    command: str = "run"
    args: tuple = ()
    expect: int = 2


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
        "sigma leak beyond the sampled bound (T q sigma_w = 2)",
        "controllers:\n  afsnc: {leakage: sigma, sigma_w: 20}\n",
        "controllers.afsnc.sigma_w",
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
    # --- found by issue #12's adversarial review (classes, not the review's exact inputs) ---
    # The file itself.
    BadInput("empty file", "", "scenario"),
    BadInput("comment-only file", "# the paper scenario, I think\n", "scenario"),
    BadInput("duplicate top-level key", "duration: 1.0\nduration: 2.0\n", "duration"),
    BadInput(
        "duplicate key in a section",
        "controllers:\n  afsnc: {k1: 10, k1: 20}\n",
        "controllers.afsnc.k1",
    ),
    BadInput(
        "alias bomb in a gain",
        alias_bomb() + "controllers:\n  afsnc: {k1: *l8}\n",
        "controllers.afsnc.k1",
    ),
    BadInput("list nested 5000 deep", "duration: " + "[" * 5000 + "]" * 5000 + "\n", "scenario"),
    BadInput("file of 2 MB", "name: " + "x" * 2_000_000 + "\n", "scenario"),
    BadInput("section given as null", "plant: null\n", "plant"),
    BadInput("controller given as null", "controllers:\n  nnsmc: null\n", "controllers.nnsmc"),
    BadInput("number given as null", "control_period: null\n", "control_period"),
    # Periods against each other and the duration.
    BadInput(
        "control period longer than the duration",
        "duration: 1.0\ncontrol_period: 2.0\n",
        "duration",
    ),
    BadInput("duration not a whole number of periods", "duration: 0.003\n", "duration"),
    BadInput("duration 1.0025 s at T = 5 ms", "duration: 1.0025\n", "duration"),
    BadInput(
        "uniform disturbance redrawn every 1e-9 s",
        "duration: 0.5\ndisturbance: !Uniform {period: 1.0e-9}\n",
        "disturbance.period",
    ),
    BadInput(
        "plant time step longer than the control period",
        "duration: 0.5\nplant: {time_step: 0.01}\n",
        "plant.time_step",
    ),
    BadInput(
        "plant time step of 1e-12 s",
        "duration: 0.5\nplant: {time_step: 1.0e-12}\n",
        "plant.time_step",
    ),
    BadInput(
        "fault that starts after the run ends",
        "duration: 1.0\nfaults: {effectiveness: 0.5, fault_time: 5.0}\n",
        "faults.fault_time",
    ),
    BadInput(
        "actuation delay as long as the run",
        "duration: 0.5\nfaults: {actuation_delay: 100}\n",
        "faults.actuation_delay",
    ),
    # The model itself.
    BadInput(
        "URDF link of zero mass",
        "duration: 0.5\nplant: {model: arm.urdf}\n",
        "plant.model",
        (("arm.urdf", arm_urdf(m2="0")),),
    ),
    BadInput(
        "URDF link of 1e-300 kg",
        "duration: 0.5\nplant: {model: arm.urdf}\n",
        "plant.model",
        (("arm.urdf", arm_urdf(m2="1e-300")),),
    ),
    BadInput("mass override of 1e-300 kg", "plant: {masses: [1.0, 1.0e-300]}\n", "plant.masses"),
    BadInput(
        "URDF link of negative mass",
        "duration: 0.5\nplant: {model: arm.urdf}\n",
        "plant.model",
        (("arm.urdf", arm_urdf(m2="-1")),),
    ),
    BadInput(
        "URDF inertia that is not physical",
        "duration: 0.5\nplant: {model: arm.urdf}\n",
        "plant.model",
        (("arm.urdf", arm_urdf(inertia2="-1")),),
    ),
    BadInput(
        "URDF mimic joint",
        "duration: 0.5\nplant: {model: arm.urdf}\n",
        "plant.model",
        (("arm.urdf", arm_urdf(joint2='<mimic joint="joint1" multiplier="1" offset="0"/>')),),
    ),
    BadInput(
        "URDF joint friction (Drake ignores it)",
        "duration: 0.5\nplant: {model: arm.urdf}\n",
        "plant.model",
        (("arm.urdf", arm_urdf(joint2='<dynamics damping="0" friction="3"/>')),),
    ),
    BadInput(
        "initial q outside the URDF joint limits",
        "duration: 0.5\nplant: {model: arm.urdf}\ninitial_state: {q: [0.0, 1.5]}\n",
        "initial_state.q",
        (("arm.urdf", arm_urdf(joint2=_LIMITED_JOINT, joint2_type="revolute")),),
    ),
    BadInput(
        "reference beyond the URDF joint limits",
        "duration: 0.5\nplant: {model: arm.urdf}\nreference: {offset: [0.0, 0.95]}\n",
        "reference.amplitude",
        (("arm.urdf", arm_urdf(joint2=_LIMITED_JOINT, joint2_type="revolute")),),
    ),
    BadInput(
        "URDF effort limit below the torque asked for",
        "duration: 0.5\nplant: {model: arm.urdf}\n",
        "plant.model",
        (("arm.urdf", arm_urdf(joint2=_WEAK_JOINT, joint2_type="revolute")),),
        expect=0,
    ),
    BadInput("weight beyond any torque", "plant: {masses: [1.0e300, 1.0]}\n", "plant.masses"),
    BadInput("gravity of 1e300", "plant: {gravity: 1.0e300}\n", "plant.gravity"),
    BadInput(
        "Coulomb friction of 1000 N m",
        "duration: 0.5\nplant: {coulomb_friction: 1000.0}\n",
        "plant.coulomb_friction",
    ),
    BadInput(
        "viscous friction of 1e300",
        "plant: {viscous_friction: 1.0e300}\n",
        "plant.viscous_friction",
    ),
    # Ranges whose arithmetic overflows or that trip the divergence check by themselves.
    BadInput(
        "reference offset of 1e200", "reference: {offset: [1.0e200, 0]}\n", "reference.offset"
    ),
    BadInput(
        "reference amplitude of 1e200", "reference: {amplitude: 1.0e200}\n", "reference.amplitude"
    ),
    BadInput(
        "reference faster than the velocity limit",
        "reference: {amplitude: 10, frequency: 1000}\n",
        "reference.frequency",
    ),
    BadInput(
        "disturbance amplitude of 1e300",
        "disturbance: !Sinusoidal {amplitude: 1.0e300}\n",
        "disturbance.amplitude",
    ),
    BadInput(
        "uniform bounds whose difference overflows",
        "disturbance: !Uniform {low: -1.0e308, high: 1.0e308}\n",
        "disturbance.low",
    ),
    BadInput(
        "sensor noise of 1e300",
        "faults: {sensor_noise_std: [1.0e300, 0, 0, 0]}\n",
        "faults.sensor_noise_std",
    ),
    BadInput(
        "integer too large for a seed",
        "faults: {seed: 100000000000000000000}\n",
        "faults.seed",
    ),
    # Warm-start weights (THEORY.md section 12).
    BadInput(
        "initial weights file missing",
        "controllers:\n  afsnc: {initial_weights: nowhere.npz}\n",
        "controllers.afsnc.initial_weights",
    ),
    BadInput(
        "initial weights not an .npz",
        "controllers:\n  afsnc: {initial_weights: w.txt}\n",
        "controllers.afsnc.initial_weights",
        (("w.txt", "1 2 3\n"),),
    ),
    BadInput(
        "initial weights a corrupt .npz",
        "controllers:\n  afsnc: {initial_weights: w.npz}\n",
        "controllers.afsnc.initial_weights",
        (("w.npz", b"PK not a zip"),),
    ),
    BadInput(
        "initial weights of the wrong shape",
        "controllers:\n  afsnc: {initial_weights: w.npz}\n",
        "controllers.afsnc.initial_weights",
        (("w.npz", _npz_bytes(W=np.zeros((3, 2)))),),
    ),
    # Command-line options.
    BadInput("--out ''", "duration: 0.5\n", "--out", args=("--out", "")),
    BadInput(
        "--out whose metrics.json is a folder",
        "duration: 0.5\n",
        "--out",
        (("taken/metrics.json/keep", ""),),
        args=("--out", "{dir}/taken"),
    ),
    BadInput(
        "--out whose afsnc/log.npz is a folder (compare)",
        "duration: 0.5\n",
        "--out",
        (("taken/afsnc/log.npz/keep", ""),),
        command="compare",
        args=("--out", "{dir}/taken", "--no-figures"),
    ),
    BadInput(
        "--replay in a missing folder",
        "duration: 0.5\n",
        "--replay",
        args=("--replay", "{dir}/missing/replay.html"),
    ),
    BadInput(
        "--replay that is a folder",
        "duration: 0.5\n",
        "--replay",
        (("r.html/keep", ""),),
        args=("--replay", "{dir}/r.html"),
    ),
    BadInput(
        "--meshcat-port 70000",
        "duration: 0.5\n",
        "--meshcat-port",
        args=("--meshcat", "--meshcat-port", "70000"),
    ),
    BadInput("--rate -1", "duration: 0.5\n", "--rate", args=("--meshcat", "--rate", "-1")),
    # Sweep files and options.
    BadInput("sweep: num_seeds 10^9", "num_seeds: 1000000000\n", "num_seeds", command="sweep"),
    BadInput(
        "sweep: malformed --scheduler",
        "duration: 0.1\ncontrollers: [smc]\n",
        "--scheduler",
        command="sweep",
        args=("--backend", "dask", "--scheduler", "tcp://no such host:xx"),
    ),
    BadInput(
        "sweep: duplicate grid key",
        "grid:\n  controller.k1: [10]\n  controller.k1: [20]\n",
        "grid.controller.k1",
        command="sweep",
    ),
    BadInput("sweep: empty file", "", "sweep", command="sweep"),
    BadInput(
        "sweep: grid value out of range",
        "duration: 0.1\ncontrollers: [smc]\ngrid: {controller.k1: [-1, 10]}\n",
        "grid.controller.k1",
        command="sweep",
    ),
    BadInput(
        "sweep: grid of nested lists",
        "grid: {controller.k1: [[1, 2]]}\n",
        "grid.controller.k1",
        command="sweep",
    ),
    BadInput(
        "sweep: fractional num_centers",
        "duration: 0.1\ncontrollers: [afsnc]\ngrid: {controller.num_centers: [2.5]}\n",
        "grid.controller.num_centers",
        command="sweep",
    ),
    BadInput(
        "sweep: duration not a whole number of periods",
        "duration: 0.003\ncontrollers: [smc]\n",
        "duration",
        command="sweep",
    ),
    BadInput(
        "sweep: a field the scenario's disturbance lacks",
        "duration: 0.1\ncontrollers: [smc]\ngrid: {disturbance.period: [0.01]}\n",
        "grid.disturbance.period",
        command="sweep",
    ),
    BadInput(
        "sweep: random count 10^9",
        "random: {count: 1000000000, parameters: {controller.k1: {low: 1, high: 2}}}\n",
        "random.count",
        command="sweep",
    ),
    BadInput(
        "sweep: a grid of 10^14 points",
        "grid:\n"
        + "".join(
            f"  controller.{f}: [{', '.join(str(1 + i) for i in range(100))}]\n"
            for f in ("k1", "k2", "lam", "phi1", "phi2", "q_gain", "width")
        ),
        "grid",
        command="sweep",
    ),
    BadInput(
        "sweep: alias bomb in a grid",
        alias_bomb() + "grid: {controller.k1: *l8}\n",
        "grid.controller.k1",
        command="sweep",
    ),
    BadInput(
        "sweep: scenario with a bad field",
        "scenario: bad.yaml\ncontrollers: [smc]\n",
        "controllers.afsnc.width",
        (("bad.yaml", "controllers:\n  afsnc: {width: 0}\n"),),
        command="sweep",
    ),
    BadInput(
        "sweep: --workers 0",
        "duration: 0.1\ncontrollers: [smc]\n",
        "--workers",
        command="sweep",
        args=("--workers", "0"),
    ),
)


def bad_input_argv(case, folder, controller="afsnc"):
    """Writes the files of ``case`` into ``folder`` and returns the command line (without
    the program name) that tries it.

    Args:
        case: a :class:`BadInput`.
        folder: an empty folder for its files and the (absent) output.
        controller: the controller kind of ``run``.
    """
    folder = Path(folder)
    for name, content in case.files:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if name.endswith("/keep") or path.name == "keep":
            continue  # only the folder is wanted
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    document = folder / ("sweep.yaml" if case.command == "sweep" else "scenario.yaml")
    document.write_text(case.yaml)
    args = [a.replace("{dir}", str(folder)) for a in case.args]
    argv = [case.command, str(document)]
    if case.command == "run":
        argv += ["--controller", controller]
    if "--out" not in args:
        argv += ["--out", str(folder / "out")]
    if case.command == "sweep":
        argv += ["--no-progress"] + ([] if "--workers" in args else ["--workers", "1"])
    return argv + args


def try_bad_input(case, folder, controller="afsnc"):
    """Runs the command line on one bad input, in this process.

    Args:
        case: a :class:`BadInput`.
        folder: an empty folder for its files and the (absent) output.
        controller: the controller kind of ``run``.

    Returns:
        (exit status, stderr text, whether the output folder ``folder/out`` exists).
    """
    from afsnc_drake.cli.app import main

    argv = bad_input_argv(case, folder, controller)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main(argv)
        except SystemExit as exc:  # argparse's usage errors
            status = exc.code
    return status, err.getvalue(), (Path(folder) / "out").exists()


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
