"""Drake's MonteCarloSimulation with the controller's gains varied per sample.

One diagram (the paper's 2-link arm, AFSNC, a constant set-point) serves every sample.
``make_simulator(generator)`` draws K1 and Lambda from Drake's generator and makes them
the controller's defaults with ``set_default_params``; Drake's ``RandomSimulation`` then
calls ``SetRandomContext`` (which resets every parameter to the defaults) and
``Initialize``, so each sample runs with its own gains. (``set_params`` on the
simulator's context would be undone by that ``SetRandomContext``.) The output is the
tracking error |q(t_f) - q_d| at the end.

Run: python examples/monte_carlo_gains.py
"""

import dataclasses

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import MonteCarloSimulation, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

import afsnc_drake as ad
from afsnc_drake.config.params import default_params
from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.model.plant import add_arm

T = 0.005
FINAL_TIME = 0.6
TARGET = np.array([0.3, -0.2])
NUM_SAMPLES = 4
SEED = 2024


def build():
    """The diagram, its plant and its controller (built once, reused by every sample)."""
    builder = DiagramBuilder()
    plant, _ = add_arm(builder, PlantConfig())
    ctrl = builder.AddNamedSystem("afsnc", ad.AfsncController(num_joints=2, control_period=T))
    target = builder.AddSystem(ConstantVectorSource(np.concatenate([TARGET, np.zeros(2)])))
    builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("estimated_state"))
    builder.Connect(target.get_output_port(), ctrl.GetInputPort("desired_state"))
    builder.Connect(ctrl.GetOutputPort("generalized_force"), plant.get_actuation_input_port())
    return builder.Build(), plant, ctrl


def draw_gains(generator):
    """K1 in [5, 40] and Lambda in [5, 30] (per joint), from Drake's generator."""
    rng = np.random.default_rng(generator())
    return dataclasses.replace(
        default_params("afsnc"), k1=rng.uniform(5.0, 40.0, 2), lam=rng.uniform(5.0, 30.0, 2)
    )


def monte_carlo(num_samples=NUM_SAMPLES, seed=SEED):
    """Runs Drake's MonteCarloSimulation over gains drawn per sample.

    Returns:
        (the list of RandomSimulationResult, the gains drawn for each sample, the
        gains each simulation actually ran with (read from its context at the end)).
    """
    diagram, plant, ctrl = build()
    drawn, used = [], []

    def make_simulator(generator):
        params = draw_gains(generator)
        drawn.append(params)
        ctrl.set_default_params(params)
        return Simulator(diagram)

    def output(system, context):
        used.append(ctrl.get_params(context))
        q = plant.GetPositions(plant.GetMyContextFromRoot(context))
        return float(np.linalg.norm(q - TARGET))

    results = MonteCarloSimulation(
        make_simulator, output, FINAL_TIME, num_samples, RandomGenerator(seed)
    )
    return results, drawn, used


if __name__ == "__main__":
    results, drawn, used = monte_carlo()
    print(f"MonteCarloSimulation: {len(results)} samples, t_f = {FINAL_TIME} s, seed {SEED}")
    for i, (res, p) in enumerate(zip(results, drawn)):
        k1 = np.array2string(p.k1, precision=2)
        lam = np.array2string(p.lam, precision=2)
        print(f"  sample {i}: K1 = {k1}, Lambda = {lam}: |q(t_f) - q_d| = {res.output:.3e} rad")
