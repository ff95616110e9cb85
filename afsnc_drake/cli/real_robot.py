"""The handlers of ``afsnc-drake drive`` and ``afsnc-drake sim-robot`` (docs/HARDWARE.md):
the controller alone, or the simulated iiwa alone, in real time on an LCM bus
(:mod:`afsnc_drake.hardware.programs`, imported when a handler runs)."""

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
    from afsnc_drake.hardware.programs import drive

    scenario, url = _real_robot_setup(args)
    result = drive(
        scenario, args.controller, url, duration=args.duration, start_guard=args.start_guard
    )
    result.save(args.out)
    print(f"wrote {args.out}/log.npz, timing.npz and metrics.json")
    if "diverged" in result.metrics:
        print(f"afsnc-drake: error: {result.metrics['diverged']}", file=sys.stderr)
        return 3
    return 130 if result.metrics["stopped_by_signal"] else 0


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
