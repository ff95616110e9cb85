"""afsnc_drake: sliding-mode and neural-adaptive tracking controllers for robot arms in
Drake: AFSNC (adaptive fast sliding neural control) and its baselines SMC, NNSMC and
NNSMAC.

The math lives in plain numpy modules (:mod:`surfaces`, :mod:`rbf`, :mod:`laws`); the
Drake systems in :mod:`controllers`, :mod:`plant` and :mod:`sources`; the wiring in
:mod:`diagram`; scenarios in :mod:`scenario`; the command line in :mod:`cli`.
"""

from .controllers import (
    AfsncController,
    NnsmacController,
    NnsmcController,
    SlidingModeControllerBase,
    SmcController,
    make_controller,
)
from .diagram import (
    ClosedLoop,
    SimulationResult,
    add_closed_loop,
    build_closed_loop,
    run_loop,
    simulate,
)
from .errors import ConfigError, SimulationDiverged
from .params import CONTROLLER_KINDS, ControllerParams, default_params
from .scenario import PRESETS, Scenario, load_scenario
from .validation import validate_scenario

__all__ = [
    "AfsncController",
    "NnsmacController",
    "NnsmcController",
    "SmcController",
    "SlidingModeControllerBase",
    "make_controller",
    "ClosedLoop",
    "SimulationResult",
    "add_closed_loop",
    "build_closed_loop",
    "run_loop",
    "simulate",
    "ConfigError",
    "SimulationDiverged",
    "CONTROLLER_KINDS",
    "ControllerParams",
    "default_params",
    "PRESETS",
    "Scenario",
    "load_scenario",
    "validate_scenario",
]
__version__ = "0.1.0"
