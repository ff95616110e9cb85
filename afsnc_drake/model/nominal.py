"""The model-based controllers' nominal model of the arm (THEORY.md section 15): the URDF
as written, with the scenario's gravity, before the real arm's departures from it
(``plant.masses``, payloads, friction, faults), optionally with its masses scaled.
"""

from __future__ import annotations

import typing

from pydrake.multibody.plant import MultibodyPlant

from afsnc_drake.config import checks
from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.model.plant import check_fully_actuated, configure_plant, load_arm_into


def make_nominal_plant(
    model: typing.Any, gravity: float, field: str = "plant.model"
) -> MultibodyPlant:
    """A finalized continuous MultibodyPlant of ``model`` (a URDF path) under gravity
    ``gravity`` (m/s^2 along -z): the nominal model a model-based controller evaluates.

    Args:
        model: the URDF (resolved as ``plant.model`` is).
        gravity: the magnitude of gravity.
        field: the field named when the model cannot be used.

    Raises:
        ConfigError: naming ``field``, the file is missing, unparsable or not fully
            actuated.
    """
    plant = MultibodyPlant(0.0)
    load_arm_into(plant, model, field)
    configure_plant(plant, PlantConfig(gravity=checks.number(gravity, "plant.gravity", low=0.0)))
    plant.Finalize()
    check_fully_actuated(plant, field)
    return plant
