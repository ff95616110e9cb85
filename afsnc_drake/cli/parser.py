"""The argument parsers of the ``afsnc-drake`` command line: one subparser per subcommand,
each bound to its handler (:mod:`afsnc_drake.cli.commands`, :mod:`afsnc_drake.cli.real_robot`),
and usage errors in one line (:class:`OneLineErrorParser`)."""

import argparse
import importlib

from afsnc_drake.cli.messages import PROG
from afsnc_drake.config.presets import PRESETS
from afsnc_drake.core.kinds import DEFAULT_KIND, kind_names, paper_kinds


def _handler(module, name):
    """The subcommand ``name`` of ``module``, imported when it runs: building the parser
    (and ``afsnc-drake --help``) loads no numpy, pydrake or matplotlib.

    Args:
        module: the module's dotted name.
        name: the handler's name in it (a callable of the parsed arguments).

    Returns:
        A callable of the parsed arguments returning the handler's exit status.
    """

    def run(args):
        return getattr(importlib.import_module(module), name)(args)

    run.__name__ = run.__qualname__ = name
    run.__module__ = module
    return run


_COMMANDS = "afsnc_drake.cli.commands"
_REAL_ROBOT = "afsnc_drake.cli.real_robot"
cmd_run = _handler(_COMMANDS, "cmd_run")
cmd_compare = _handler(_COMMANDS, "cmd_compare")
cmd_sweep = _handler(_COMMANDS, "cmd_sweep")
cmd_tune = _handler(_COMMANDS, "cmd_tune")
cmd_evaluate = _handler(_COMMANDS, "cmd_evaluate")
cmd_drive = _handler(_REAL_ROBOT, "cmd_drive")
cmd_sim_robot = _handler(_REAL_ROBOT, "cmd_sim_robot")


def _add_scenario_arg(parser):
    parser.add_argument(
        "scenario",
        nargs="?",
        default="paper",
        help=f"a preset ({', '.join(PRESETS)}) or a YAML file (default: paper)",
    )


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line (like bad scenario input), exit 2.

    Args:
        *args: as for ``argparse.ArgumentParser``.
        **kwargs: as for ``argparse.ArgumentParser``.
    """

    def error(self, message):
        """Prints ``<prog>: error: <message> (see --help)`` and exits with status 2.

        Args:
            message: argparse's description of the problem.
        """
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_controller_arg(parser):
    """``--controller``: one of the registered kinds (:mod:`afsnc_drake.core.kinds`)."""
    parser.add_argument(
        "--controller",
        default=DEFAULT_KIND,
        choices=kind_names(),
        help=f"controller kind (default: {DEFAULT_KIND})",
    )


def build_parser():
    """The argparse parser of ``afsnc-drake``."""
    parser = OneLineErrorParser(
        prog=PROG, description="AFSNC and its sliding-mode baselines on a Drake arm."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="simulate one controller")
    _add_scenario_arg(run)
    _add_controller_arg(run)
    run.add_argument("--out", default="out/run", help="output folder (default: out/run)")
    add_meshcat_args(run)
    run.set_defaults(func=cmd_run)

    compare = sub.add_parser(
        "compare", help="all four controllers, the paper's Table and Figures 2-6"
    )
    _add_scenario_arg(compare)
    compare.add_argument(
        "--out", default="out/compare", help="output folder (default: out/compare)"
    )
    compare.add_argument("--no-figures", action="store_true", help="skip drawing the figures")
    compare.add_argument(
        "--controllers",
        nargs="+",
        metavar="KIND",
        choices=kind_names(),
        default=None,
        help=f"the kinds to compare, each once, in this order ({', '.join(kind_names())}; "
        f"default: the paper's {' '.join(paper_kinds())})",
    )
    add_meshcat_args(compare)
    compare.set_defaults(func=cmd_compare)

    sweep = sub.add_parser(
        "sweep",
        help="Monte Carlo / parameter sweep over local cores (or a Dask cluster), resumable",
    )
    sweep.add_argument("sweep_file", metavar="SWEEP.yaml", help="the sweep file")
    sweep.add_argument("--out", required=True, help="output folder")
    sweep.add_argument(
        "--resume", action="store_true", help="continue the sweep in --out, skipping finished runs"
    )
    sweep.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes (default: number of CPUs)",
    )
    sweep.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local process pool (default) or Dask distributed",
    )
    sweep.add_argument(
        "--scheduler", default=None, help="Dask scheduler address (default: start a LocalCluster)"
    )
    sweep.add_argument(
        "--run-timeout",
        type=float,
        default=None,
        metavar="S",
        help="a run still going after S seconds is stopped and recorded as an error "
        "(default: 3600)",
    )
    sweep.add_argument(
        "--worker-memory",
        type=float,
        default=None,
        metavar="MB",
        help="address-space limit of each local worker (RLIMIT_AS, MB): a run that needs "
        "more fails as an error of its own instead of waking the OOM killer (default: none)",
    )
    sweep.add_argument(
        "--worker-timeout",
        type=float,
        default=None,
        metavar="S",
        help="with Dask: give up when the scheduler or every worker has been gone for S "
        "seconds (default: 60)",
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)
    add_real_robot_commands(sub)
    add_fair_parsers(sub)
    return parser


def add_real_robot_commands(sub):
    """Adds the ``drive`` and ``sim-robot`` subcommands (docs/HARDWARE.md) to the
    subparsers ``sub``."""
    drive = sub.add_parser(
        "drive",
        help="the controller alone, in real time, against a robot on an LCM bus "
        "(drake-iiwa-driver in torque-only mode, or sim-robot)",
    )
    _add_scenario_arg(drive)
    _add_lcm_url_arg(drive)
    _add_controller_arg(drive)
    drive.add_argument("--out", default="out/drive", help="output folder (default: out/drive)")
    drive.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="seconds to control after the first status (default: the scenario's "
        "duration; inf: until Ctrl-C)",
    )
    drive.add_argument(
        "--start-guard",
        type=float,
        default=0.3,
        metavar="S",
        help="seconds of valid status before the first command (default 0.3; "
        "drake-iiwa-driver aborts on a command within 0.25 s of its first status)",
    )
    drive.add_argument(
        "--realtime",
        type=int,
        nargs="?",
        const=20,
        default=None,
        metavar="PRIORITY",
        help="run under the SCHED_FIFO real-time policy (priority 1-99, default 20), as "
        "drake-iiwa-driver's --realtime: needed on a loaded machine (docs/HARDWARE.md)",
    )
    drive.set_defaults(func=cmd_drive)

    robot = sub.add_parser(
        "sim-robot",
        help="the simulated iiwa alone, in real time, on an LCM bus (Drake's hardware_sim)",
    )
    _add_scenario_arg(robot)
    _add_lcm_url_arg(robot)
    robot.add_argument(
        "--out", default="out/sim_robot", help="output folder (default: out/sim_robot)"
    )
    robot.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated seconds (default: the scenario's duration; inf: until Ctrl-C)",
    )
    robot.add_argument(
        "--no-gravity-compensation",
        action="store_true",
        help="apply the commanded torque alone (default: add gravity compensation, as a "
        "real iiwa in torque mode does)",
    )
    robot.add_argument(
        "--command-expire",
        type=float,
        default=0.05,  # (systems.iiwa_command.DEFAULT_COMMAND_EXPIRE: not imported here)
        metavar="S",
        help="seconds a command is applied after its receipt (default 0.05, "
        "drake-iiwa-driver's --command_expire); then --expire-action until a fresh one",
    )
    robot.add_argument(
        "--expire-action",
        choices=("hold", "zero"),
        default="hold",
        help="before the first command and once the last has expired: hold (default: "
        "drake-iiwa-driver's PD hold of the position) or zero (zero torque)",
    )
    robot.set_defaults(func=cmd_sim_robot)


def _add_lcm_url_arg(parser):
    parser.add_argument(
        "--lcm-url",
        default=None,
        metavar="URL",
        help="the LCM URL, e.g. udpm://239.255.76.67:7667?ttl=0 (default: the scenario's "
        "interface.lcm_url; memq:// reaches only this process)",
    )


def _add_runner_args(parser):
    """The sweep-runner options of ``tune`` and ``evaluate``."""
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--resume", action="store_true", help="continue the work in --out")
    parser.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: number of CPUs)"
    )
    parser.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local process pool (default) or Dask distributed",
    )
    parser.add_argument(
        "--scheduler", default=None, help="Dask scheduler address (default: start a LocalCluster)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_fair_parsers(sub):
    """Adds ``tune`` and ``evaluate`` (the fair comparison, THEORY.md section 13)."""
    tune = sub.add_parser(
        "tune",
        help="tune every controller's gains with the same budget on training scenarios "
        "(Optuna), resumable",
    )
    tune.add_argument("tune_file", metavar="TUNE.yaml", help="the tune file")
    _add_runner_args(tune)
    tune.set_defaults(func=cmd_tune)

    evaluate = sub.add_parser(
        "evaluate",
        help="every controller on held-out scenarios over N seeds: IQM, 95 %% bootstrap "
        "intervals, failure rates, worst cases",
    )
    evaluate.add_argument("suite_file", metavar="SUITE.yaml", help="the suite file")
    evaluate.add_argument(
        "--gains",
        default=None,
        metavar="BEST.yaml",
        help="tuned gains (tune's best.yaml), evaluated beside each scenario's own gains",
    )
    evaluate.add_argument("--seeds", type=int, default=10, help="seeds per scenario (default 10)")
    evaluate.add_argument("--no-figures", action="store_true", help="skip the figures")
    _add_runner_args(evaluate)
    evaluate.set_defaults(func=cmd_evaluate)


def add_meshcat_args(parser):
    """Adds the Meshcat options (``--meshcat``, ``--rate``, ``--meshcat-host``,
    ``--meshcat-port``, ``--replay``) to a subcommand's parser."""
    group = parser.add_argument_group("Meshcat (Drake's browser viewer)")
    group.add_argument(
        "--meshcat",
        action="store_true",
        help="watch the run live in Meshcat (the URL is printed): the arm, "
        "a translucent ghost at the desired qd(t) and the tip paths",
    )
    group.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="R",
        help="target real-time rate with --meshcat (default 1 = real time; "
        "0 = as fast as possible)",
    )
    group.add_argument(
        "--meshcat-host",
        default=None,
        metavar="HOST",
        help="interface Meshcat listens on (default localhost, loopback "
        "only; '*' or 0.0.0.0 = every interface, exposing the viewer: warned about)",
    )
    group.add_argument(
        "--meshcat-port",
        type=int,
        default=None,
        metavar="PORT",
        help="Meshcat's TCP port (default: the first free one in 7000-7099)",
    )
    group.add_argument(
        "--replay",
        default=None,
        metavar="FILE.html",
        help="record the run and write a self-contained replay that opens in any browser from disk",
    )
