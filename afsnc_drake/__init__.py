"""afsnc_drake: sliding-mode and neural-adaptive tracking controllers for robot arms in
Drake: AFSNC (adaptive fast sliding neural control) and its baselines SMC, NNSMC and
NNSMAC.

The package's folders are its layers, each importing only those below it (the
import-linter contract in pyproject.toml keeps it so):

- :mod:`afsnc_drake.core`: the math, plain numpy (importable without pydrake);
- :mod:`afsnc_drake.config`: the scenario dataclasses, controller parameters, value checks;
- :mod:`afsnc_drake.model`: the arm's MultibodyPlant, the resolve pass, the true f(x);
- :mod:`afsnc_drake.systems`: the controllers and the other Drake systems;
- :mod:`afsnc_drake.files`: output files written atomically, and their readers;
- :mod:`afsnc_drake.loop`: the closed loop assembled, run and its result;
- :mod:`afsnc_drake.hardware`: the iiwa LCM path and the real-time programs;
- :mod:`afsnc_drake.views`: the figures and Meshcat;
- :mod:`afsnc_drake.studies`: compare, sweep, tune and evaluate;
- :mod:`afsnc_drake.cli`: the ``afsnc-drake`` command line.

The names below are loaded when first used (PEP 562), so ``import afsnc_drake`` loads
no pydrake until a Drake part is asked for.
"""

import importlib
from typing import TYPE_CHECKING, Any

#: Public name -> the module that defines it.
_EXPORTS = {
    "AfsncController": "afsnc_drake.systems.controllers",
    "NnsmacController": "afsnc_drake.systems.controllers",
    "NnsmcController": "afsnc_drake.systems.controllers",
    "SmcController": "afsnc_drake.systems.controllers",
    "CtcController": "afsnc_drake.systems.controllers",
    "PdController": "afsnc_drake.systems.controllers",
    "SlidingModeControllerBase": "afsnc_drake.systems.controllers",
    "ControllerBase": "afsnc_drake.systems.controller_base",
    "ModelBasedControllerBase": "afsnc_drake.systems.model_controllers",
    "make_controller": "afsnc_drake.systems.controllers",
    "ClosedLoop": "afsnc_drake.loop.parts",
    "SimulationResult": "afsnc_drake.loop.simulation",
    "add_closed_loop": "afsnc_drake.loop.assembly",
    "build_closed_loop": "afsnc_drake.loop.assembly",
    "run_loop": "afsnc_drake.loop.simulation",
    "simulate": "afsnc_drake.loop.simulation",
    "ConfigError": "afsnc_drake.errors",
    "SimulationDiverged": "afsnc_drake.errors",
    "CONTROLLER_KINDS": "afsnc_drake.config.params",
    "ControllerParams": "afsnc_drake.config.params",
    "default_params": "afsnc_drake.config.params",
    "PRESETS": "afsnc_drake.config.scenario",
    "Scenario": "afsnc_drake.config.scenario",
    "load_scenario": "afsnc_drake.config.scenario",
    "validate_scenario": "afsnc_drake.model.resolve",
}

__all__ = list(_EXPORTS)
__version__ = "0.1.0"

if TYPE_CHECKING:  # the same names, for type checkers and IDEs
    from afsnc_drake.config.params import CONTROLLER_KINDS, ControllerParams, default_params
    from afsnc_drake.config.scenario import PRESETS, Scenario, load_scenario
    from afsnc_drake.errors import ConfigError, SimulationDiverged
    from afsnc_drake.loop.assembly import add_closed_loop, build_closed_loop
    from afsnc_drake.loop.parts import ClosedLoop
    from afsnc_drake.loop.simulation import SimulationResult, run_loop, simulate
    from afsnc_drake.model.resolve import validate_scenario
    from afsnc_drake.systems.controller_base import ControllerBase
    from afsnc_drake.systems.controllers import (
        AfsncController,
        CtcController,
        NnsmacController,
        NnsmcController,
        PdController,
        SlidingModeControllerBase,
        SmcController,
        make_controller,
    )
    from afsnc_drake.systems.model_controllers import ModelBasedControllerBase


def __getattr__(name: str) -> Any:
    """Load a public name on first use (PEP 562) and keep it as a module attribute."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'afsnc_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
