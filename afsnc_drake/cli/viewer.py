"""The Meshcat options of ``run`` and ``compare`` (``--meshcat``, ``--rate``,
``--meshcat-host``, ``--meshcat-port``, ``--replay``; the parser's side is
:func:`afsnc_drake.cli.parser.add_meshcat_args`): checked before a run, and the runs drawn
in Meshcat as they ask. Meshcat itself is imported only when a run uses it."""

import math
import sys
import warnings

from afsnc_drake.config.checks import InputWarning
from afsnc_drake.errors import ConfigError, SimulationDiverged

#: Hosts that make Meshcat listen on every network interface.
EVERY_INTERFACE = ("*", "0.0.0.0", "::", "[::]", "")


def wants_meshcat(args):
    """Checks the Meshcat options of ``args`` (see
    :func:`~afsnc_drake.cli.parser.add_meshcat_args`), warning
    when the viewer would listen on every interface.

    Args:
        args: parsed arguments with the Meshcat options.

    Returns:
        True when the run should go through Meshcat (``--meshcat`` or ``--replay``).

    Raises:
        ConfigError: an option that needs ``--meshcat`` without it, a rate or port out of
            range, or a replay file that cannot be written (checked before the run).
    """
    from afsnc_drake.config.paths import validate_output_file

    if args.replay is not None:
        validate_output_file(args.replay, "--replay", (".html", ".htm"))
    if not args.meshcat and (
        args.rate is not None or args.meshcat_host is not None or args.meshcat_port is not None
    ):
        raise ConfigError("--meshcat", "--rate, --meshcat-host and --meshcat-port need --meshcat")
    if args.rate is not None and not (math.isfinite(args.rate) and args.rate >= 0):
        raise ConfigError(
            "--rate", f"must be a real-time rate >= 0 (0 = as fast as possible), got {args.rate:g}"
        )
    if args.meshcat_port is not None and not 1 <= args.meshcat_port <= 65535:
        raise ConfigError(
            "--meshcat-port", f"must be a TCP port in 1..65535, got {args.meshcat_port}"
        )
    if args.meshcat_host is not None and args.meshcat_host.strip() in EVERY_INTERFACE:
        warnings.warn(
            InputWarning(
                "--meshcat-host",
                f"{args.meshcat_host or repr('')} listens on every network interface: anyone "
                "who can reach this machine can open the viewer; prefer localhost, and "
                "ssh -L 7000:localhost:7000 to watch from elsewhere",
            ),
            stacklevel=2,
        )
    if args.meshcat and args.meshcat_host is not None:
        from afsnc_drake.views.meshcat import check_host_resolves

        try:
            check_host_resolves(args.meshcat_host.strip())  # up front, in seconds
        except ConfigError as exc:
            raise ConfigError("--meshcat-host", exc.message) from None
    return bool(args.meshcat or args.replay is not None)


def _start_meshcat(args):
    from afsnc_drake.views.meshcat import DEFAULT_HOST, start_meshcat

    host = args.meshcat_host if args.meshcat_host is not None else DEFAULT_HOST
    try:
        return start_meshcat(host, args.meshcat_port)
    except ConfigError as exc:  # named after the options, not the function's arguments
        option = {"meshcat.host": "--meshcat-host", "meshcat.port": "--meshcat-port"}
        raise ConfigError(option.get(exc.field, exc.field), exc.message) from None


def run_in_meshcat(args, scenario, controllers, on_result=None, keep_going=False):
    """Runs ``controllers`` on ``scenario`` drawn in Meshcat as the Meshcat options of
    ``args`` say (see :func:`~afsnc_drake.cli.parser.add_meshcat_args`; check them first with
    :func:`wants_meshcat`).

    Args:
        args: parsed arguments with the Meshcat options.
        scenario: the Scenario.
        controllers: controller kinds.
        on_result: optional callable ``(kind, result)`` called after each run.
        keep_going: go on after a run that diverges (see
            :func:`~afsnc_drake.views.meshcat.simulate_in_meshcat`).

    Returns:
        (runs, write_replay): the list of
        :class:`~afsnc_drake.views.meshcat.MeshcatRun`, and a callable that writes the
        replay if ``--replay`` asked for one (call it after saving the results: the replay
        is optional, the results are not). A run that diverges raises SimulationDiverged
        with the callable as its ``write_replay`` attribute.
    """
    from afsnc_drake.views.meshcat import simulate_in_meshcat, write_replay

    rate = args.rate if args.meshcat else 0.0
    if rate is None:
        rate = 1.0
    meshcat = _start_meshcat(args)
    if args.meshcat:
        print(
            f"Meshcat: open {meshcat.web_url()} (listening on "
            f"{args.meshcat_host or 'localhost'}:{meshcat.port()}); "
            f"target real-time rate {rate:g}",
            flush=True,
        )

    def save_replay():
        if args.replay is None:
            return
        try:
            size = write_replay(meshcat, args.replay)
        except OSError as exc:
            raise ConfigError(
                "--replay",
                f"could not write {args.replay} ({exc.strerror or exc}); the results are saved",
            ) from None
        print(
            f"wrote replay {args.replay} ({size / 1e6:.1f} MB; open it in a browser, "
            f"no network needed)"
        )

    try:
        runs = simulate_in_meshcat(
            scenario,
            controllers,
            meshcat,
            rate=rate,
            record=args.meshcat or args.replay is not None,
            live=args.meshcat,
            on_result=on_result,
            keep_going=keep_going,
        )
    except SimulationDiverged as exc:
        exc.write_replay = save_replay
        raise
    if args.meshcat and sys.stdin is not None and sys.stdin.isatty():
        # Keep the server up for the user at a terminal (the recording is in the viewer:
        # Open Controls > Animations); scripts and pipes do not wait.
        try:
            input(f"Meshcat is still serving {meshcat.web_url()}: press Enter to quit. ")
        except EOFError:
            pass
    return runs, save_replay
