"""The one error type the library raises for bad input."""


class ConfigError(ValueError):
    """Bad input: names the offending field or port and what is accepted.

    Args:
        field: dotted path of the bad field or the name of the port, for example
            ``controllers.afsnc.width`` or ``estimated_state``.
        message: what is wrong and what is accepted.
    """

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


class SimulationDiverged(RuntimeError):
    """A simulation whose state or torque became non-finite or absurd.

    Args:
        time: simulation time (s) at which it was detected.
        joint: index of the first offending joint (0-based).
        message: what was detected.
    """

    def __init__(self, time: float, joint: int, message: str):
        self.time = time
        self.joint = joint
        self.message = message
        super().__init__(f"simulation diverged at t = {time:.4f} s, joint {joint + 1}: {message}")


class Terminated(KeyboardInterrupt):
    """The process was asked to stop by a signal (SIGTERM): raised where the program runs,
    so that what it was writing is cleaned up as for an interrupt; the command line exits
    with 128 + the signal's number.

    Args:
        signum: the signal's number.
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"signal {signum}")
