"""The smallest useful diagram: the paper's arm, an AFSNC controller and a constant
set-point, wired by hand. Run: python examples/minimal_diagram.py"""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

import afsnc_drake as ad
from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.model.plant import add_arm

builder = DiagramBuilder()
plant, scene_graph = add_arm(builder, PlantConfig())  # the paper's 2-link arm
ctrl = builder.AddSystem(ad.AfsncController(num_joints=2, control_period=0.005, plant=plant))
target = builder.AddSystem(ConstantVectorSource([0.3, -0.2, 0.0, 0.0]))  # [qd, vd]
accel = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("estimated_state"))
builder.Connect(target.get_output_port(), ctrl.GetInputPort("desired_state"))
builder.Connect(accel.get_output_port(), ctrl.GetInputPort("desired_acceleration"))
builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port())
diagram = builder.Build()
simulator = Simulator(diagram)
simulator.AdvanceTo(5.0)
final_q = plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()))
print("q(5 s) =", final_q, "target (0.3, -0.2)")
