"""A controller on one model instance of a plant holding other models too
(examples/iiwa_shared_plant.py), and the arm view for any diagram with a plant."""

import runpy
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.plant import add_arm_model, check_fully_actuated_instance
from afsnc_drake.views.arm_view import add_arm_view
from afsnc_drake.views.meshcat import start_meshcat

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "iiwa_shared_plant.py"


def test_the_iiwa_and_a_second_arm_in_one_plant_track_their_references():
    rms_late = runpy.run_path(str(EXAMPLE), run_name="__main__")["rms_late"]
    # Tracking errors of a few mrad (docs/ARMS.md gives the iiwa's over 20 s).
    assert rms_late["iiwa"].shape == (7,) and np.all(rms_late["iiwa"] < 0.01)
    assert rms_late["arm"].shape == (2,) and np.all(rms_late["arm"] < 0.002)


def test_an_instance_that_is_not_fully_actuated_is_refused():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_arm_model(plant, PlantConfig())
    plant.Finalize()
    world = plant.world_body().model_instance()
    with pytest.raises(ConfigError, match="must be fully actuated"):
        check_fully_actuated_instance(plant, world)


def test_the_arm_view_draws_an_arm_of_any_diagram():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    left = add_arm_model(plant, PlantConfig(), "left")
    add_arm_model(plant, PlantConfig(), "right")
    plant.Finalize()
    desired = builder.AddSystem(ConstantVectorSource([0.1, 0.2, 0.0, 0.0]))
    meshcat = start_meshcat()
    view = add_arm_view(
        builder,
        meshcat=meshcat,
        plant=plant,
        scene_graph=scene_graph,
        desired_state=desired.get_output_port(),
        model=PlantConfig().model,
        model_instance=left,
    )
    builder.ExportInput(plant.get_actuation_input_port(), "u")
    diagram = builder.Build()
    assert view.ghost_plant.num_positions() == 2 and view.tip_paths is not None
    context = diagram.CreateDefaultContext()
    diagram.get_input_port(0).FixValue(context, np.zeros(4))
    diagram.ForcedPublish(context)  # draws the arms, the ghost and the first tip points
    assert meshcat.HasPath("/drake/arm/desired/arm")


def test_the_arm_view_needs_its_parts():
    with pytest.raises(ConfigError, match="needs a loop, or plant, scene_graph and model"):
        add_arm_view(DiagramBuilder(), meshcat=start_meshcat())
