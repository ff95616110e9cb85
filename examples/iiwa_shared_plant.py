"""A controller in your own diagram, on one model instance of a shared plant: the KUKA
iiwa 14 (AFSNC, with the gains of scenarios/iiwa14.yaml) and, in the same
MultibodyPlant, the paper's 2-link arm as a second model instance with its own
controller (NNSMAC, the paper's gains). Each controller reads its arm's state port and
drives its arm's actuation port, as Drake composes several robots.

Run: python examples/iiwa_shared_plant.py
"""

from pathlib import Path

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

import afsnc_drake as ad
from afsnc_drake.config.scenario import PlantConfig, ReferenceConfig
from afsnc_drake.model.plant import add_arm_model, check_fully_actuated_instance
from afsnc_drake.systems.sources import make_reference

T = 0.005
IIWA = ad.load_scenario(str(Path(__file__).resolve().parents[1] / "scenarios" / "iiwa14.yaml"))

builder = DiagramBuilder()
plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
iiwa = add_arm_model(plant, IIWA.plant, "iiwa")  # gravity 9.81
arm = add_arm_model(plant, PlantConfig(model="models/two_link_arm.urdf", gravity=9.81), "left")
plant.Finalize()
q_star = IIWA.initial_state.q  # the iiwa starts on its path, at rest
plant.SetDefaultPositions(iiwa, q_star)
plant.SetDefaultPositions(arm, [0.09, -0.09])

loggers = {}
for name, instance, kind, params, reference in (
    ("iiwa", iiwa, "afsnc", IIWA.controllers.afsnc, IIWA.reference),
    ("arm", arm, "nnsmac", None, ReferenceConfig()),
):
    n = check_fully_actuated_instance(plant, instance)
    ctrl = builder.AddNamedSystem(
        name,
        ad.make_controller(kind, n, params, T, plant=plant, model_instance=instance),
    )
    ref = builder.AddNamedSystem(f"{name}_reference", make_reference(reference, n))
    builder.Connect(plant.get_state_output_port(instance), ctrl.GetInputPort("estimated_state"))
    builder.Connect(ref.GetOutputPort("desired_state"), ctrl.GetInputPort("desired_state"))
    builder.Connect(
        ref.GetOutputPort("desired_acceleration"), ctrl.GetInputPort("desired_acceleration")
    )
    builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port(instance))
    loggers[name] = (
        n,
        LogVectorOutput(plant.get_state_output_port(instance), builder, T),
        LogVectorOutput(ref.GetOutputPort("desired_state"), builder, T),
    )
diagram = builder.Build()
simulator = Simulator(diagram)
simulator.AdvanceTo(4.0)
context = simulator.get_context()
rms_late = {}
for name, (n, state, desired) in loggers.items():
    t = state.FindLog(context).sample_times()
    e = desired.FindLog(context).data()[:n] - state.FindLog(context).data()[:n]
    rms_late[name] = np.sqrt(np.mean(e[:, t >= 2.0] ** 2, axis=1))
    print(f"{name}: RMS error over t >= 2 s per joint (mrad):", np.round(1e3 * rms_late[name], 2))
