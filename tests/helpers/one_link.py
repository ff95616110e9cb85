"""The 1-link point mass of docs/ARMS.md: I = m l^2 = 0.5 kg x (0.4 m)^2 = 0.08 kg m^2,
no gravity, SMC with K2 negligible and K1 = a I / T regulating q from 0.1 rad to 0, with
``delay`` samples of actuation delay and ``compensation`` samples compensated. Used by
tests/integration/test_arms.py (the sampled-loop limit), tests/unit/systems/test_delay.py and
benchmarks/delay_study.py (the delayed limits)."""

import numpy as np

import afsnc_drake as ad
from afsnc_drake.config.scenario import (
    InitialState,
    NoDisturbance,
    PlantConfig,
    ReferenceConfig,
    Scenario,
)
from afsnc_drake.model.models_gen import point_mass_arm_urdf

MASS, LENGTH, T = 0.5, 0.4, 0.005
INERTIA = MASS * LENGTH**2


def write_one_link(folder):
    """Writes the arm's URDF into ``folder``; returns its path."""
    path = folder / "one_link.urdf"
    path.write_text(point_mass_arm_urdf(1, masses=MASS, lengths=LENGTH))
    return path


def one_link_scenario(path, a, delay=0, compensation=0, duration=2.0):
    """The regulation scenario on the arm at ``path`` (see the module's docstring)."""
    params = ad.default_params("smc")
    params.k1, params.k2 = np.array(a * INERTIA / T), np.array(1e-9)
    params.delay_compensation = compensation
    scenario = Scenario(
        name="one",
        duration=duration,
        control_period=T,
        plant=PlantConfig(model=str(path), gravity=0.0),
        initial_state=InitialState(q=np.array([0.1])),
        reference=ReferenceConfig(amplitude=np.array(0.0), phase=np.array(0.0)),
        disturbance=NoDisturbance(),
    )
    scenario.faults.actuation_delay = delay
    scenario.controllers.smc = params
    return scenario
