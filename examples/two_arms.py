"""Two arms in one MultibodyPlant, each with its own controller, in one diagram: the
paper's 2-link arm (AFSNC) and the 3-link arm (NNSMAC), side by side, each tracking its
own sinusoid. Each arm is a model instance of the plant with its own state output and
actuation input port, which is how Drake composes several robots.

Run: python examples/two_arms.py
"""

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

import afsnc_drake as ad
from afsnc_drake.config.scenario import ReferenceConfig
from afsnc_drake.model.models_gen import point_mass_arm_urdf
from afsnc_drake.systems.sources import make_reference

T = 0.005
#: (name, number of links, controller kind, per-joint K1, base position, reference).
ARMS = (
    (
        "left",
        2,
        "afsnc",
        15.0,
        (0.0, -1.0, 0.0),
        ReferenceConfig(
            amplitude=np.array(0.1),
            frequency=np.array(0.5),
            phase=np.array([np.pi / 2, 0.0]),
            offset=np.array(0.0),
        ),
    ),
    (
        "right",
        3,
        "nnsmac",
        [45.0, 25.0, 10.0],
        (0.0, 1.0, 0.0),
        ReferenceConfig(
            amplitude=np.array(0.15),
            frequency=np.array(0.7),
            phase=np.array([0.0, np.pi / 2, np.pi]),
            offset=np.array(0.0),
        ),
    ),
)


def build():
    """Builds the diagram.

    Returns:
        (diagram, plant, arms): ``arms`` maps each arm's name to a dict with its model
        ``instance``, number of joints ``n``, and the ``state`` and ``desired`` loggers.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    instances = {}
    for name, n, _, _, base, _ in ARMS:
        urdf = point_mass_arm_urdf(n, name=f"{name}_arm", base_xyz=base)
        instances[name] = Parser(plant).AddModelsFromString(urdf, "urdf")[0]
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -9.8])
    plant.Finalize()
    arms = {}
    for name, n, kind, k1, _, reference in ARMS:
        instance = instances[name]
        params = ad.default_params(kind)
        params.k1 = np.array(k1, dtype=float)
        ctrl = builder.AddNamedSystem(f"{name}_{kind}", ad.make_controller(kind, n, params, T))
        ref = builder.AddNamedSystem(f"{name}_reference", make_reference(reference, n))
        state_port = plant.get_state_output_port(instance)
        builder.Connect(state_port, ctrl.GetInputPort("estimated_state"))
        builder.Connect(ref.GetOutputPort("desired_state"), ctrl.GetInputPort("desired_state"))
        builder.Connect(
            ref.GetOutputPort("desired_acceleration"), ctrl.GetInputPort("desired_acceleration")
        )
        builder.Connect(
            ctrl.GetOutputPort("generalized_force"), plant.get_actuation_input_port(instance)
        )
        arms[name] = dict(
            instance=instance,
            n=n,
            state=LogVectorOutput(state_port, builder, T),
            desired=LogVectorOutput(ref.GetOutputPort("desired_state"), builder, T),
        )
    return builder.Build(), plant, arms


def run(duration=10.0):
    """Simulates both arms from rest at q = 0.

    Returns:
        A dict by arm name of (t, q, qd) arrays.
    """
    diagram, plant, arms = build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    out = {}
    for name, arm in arms.items():
        x = arm["state"].FindLog(context).data().T
        xd = arm["desired"].FindLog(context).data().T
        n = arm["n"]
        out[name] = (arm["state"].FindLog(context).sample_times(), x[:, :n], xd[:, :n])
    return out


if __name__ == "__main__":
    for name, (t, q, qd) in run().items():
        late = t >= 2.0
        rms = np.sqrt(np.mean((qd[late] - q[late]) ** 2, axis=0))
        print(f"{name}: RMS of qd - q over t >= 2 s per joint (rad): {rms}")
