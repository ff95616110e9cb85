"""The handlers of ``afsnc-drake drive`` and ``afsnc-drake sim-robot`` (docs/HARDWARE.md):
the controller alone, or the simulated iiwa alone, in real time on an LCM bus
(:mod:`afsnc_drake.hardware.drive`, :mod:`afsnc_drake.hardware.sim_robot`, imported when
a handler runs)."""

import sys

from afsnc_drake.errors import ConfigError


def _real_robot_setup(args):
    """The scenario, LCM URL and checked options of ``drive`` / ``sim-robot``."""
    import math

    from afsnc_drake.config import checks
    from afsnc_drake.config.paths import validate_output_folder
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.model.resolve import validate_scenario

    if args.lcm_url is not None:  # first: no model is parsed for a mistyped URL
        checks.lcm_url(args.lcm_url, "--lcm-url")
    scenario = load_scenario(args.scenario)
    validate_scenario(scenario)
    validate_output_folder(args.out)
    if args.duration is not None and not (args.duration > 0 and not math.isnan(args.duration)):
        raise ConfigError("--duration", f"must be > 0 s (or inf), got {args.duration}")
    guard = getattr(args, "start_guard", 0.0)
    if not (guard >= 0 and math.isfinite(guard)):
        raise ConfigError("--start-guard", f"must be >= 0 s, got {guard}")
    expire = getattr(args, "command_expire", 1.0)
    if not (expire > 0 and math.isfinite(expire)):
        raise ConfigError("--command-expire", f"must be > 0 s, got {expire}")
    # (the scenario's interface.lcm_url was checked with the scenario)
    url = args.lcm_url if args.lcm_url is not None else scenario.interface.lcm_url
    if url.startswith("memq"):
        print(
            f"afsnc-drake: note: {url} is in-process: nothing outside this process can answer "
            "(give --lcm-url udpm://...)",
            file=sys.stderr,
        )
    return scenario, url


def cmd_drive(args):
    """``afsnc-drake drive``: the controller alone against a robot on an LCM bus."""
    from afsnc_drake.hardware.drive import drive
    from afsnc_drake.hardware.programs import set_realtime_priority

    scenario, url = _real_robot_setup(args)
    priority = getattr(args, "realtime", None)
    if priority is not None:
        if not 1 <= priority <= 99:
            raise ConfigError("--realtime", f"must be a priority in 1 ... 99, got {priority}")
        why = set_realtime_priority(priority)
        if why is not None:
            print(f"afsnc-drake: warning: --realtime: {why}", file=sys.stderr)
    result = drive(
        scenario, args.controller, url, duration=args.duration, start_guard=args.start_guard
    )
    result.save(args.out)
    print(f"wrote {args.out}/log.npz, timing.npz and metrics.json")
    ending = result.metrics["ending"]
    if ending["reason"] not in ("done", "signal", "stopped"):
        print(f"afsnc-drake: error: {ending['reason']}: {ending['message']}", file=sys.stderr)
    return result.exit_status


def cmd_sim_robot(args):
    """``afsnc-drake sim-robot``: the simulated iiwa alone on an LCM bus."""
    from afsnc_drake.hardware.sim_robot import sim_robot

    scenario, url = _real_robot_setup(args)
    result = sim_robot(
        scenario,
        url,
        duration=args.duration,
        gravity_compensation=not args.no_gravity_compensation,
        command_expire=args.command_expire,
        expire_action=args.expire_action,
    )
    result.save(args.out)
    print(f"wrote {args.out}/log.npz and metrics.json")
    return 130 if result.metrics["stopped_by_signal"] else 0
