"""Drake's dynamics of the built-in arm equal the paper's appendix formulas."""

import numpy as np
import pytest

from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.model.plant import make_plant, moving_bodies

M1 = M2 = 1.0
L1 = L2 = 1.0
G = 9.8


def appendix_D(q):
    c2 = np.cos(q[1])
    d11 = (M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2
    d12 = M2 * L2**2 + M2 * L1 * L2 * c2
    return np.array([[d11, d12], [d12, M2 * L2**2]])


def appendix_C(q, v):
    h = M2 * L1 * L2 * np.sin(q[1])
    return np.array([[-v[1] * h, -(v[0] + v[1]) * h], [v[0] * h, 0.0]])


def appendix_g(q):
    return np.array(
        [
            (M1 + M2) * G * L1 * np.cos(q[0]) + M2 * G * L2 * np.cos(q[0] + q[1]),
            M2 * G * L2 * np.cos(q[0] + q[1]),
        ]
    )


@pytest.fixture(scope="module")
def plant_and_context():
    plant = make_plant(PlantConfig())
    return plant, plant.CreateDefaultContext()


def _random_states(n=20):
    rng = np.random.default_rng(7)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)) for _ in range(n)]


@pytest.mark.parametrize("q, v", _random_states())
def test_dynamics_match_appendix(plant_and_context, q, v):
    plant, context = plant_and_context
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    np.testing.assert_allclose(plant.CalcMassMatrix(context), appendix_D(q), atol=1e-12)
    np.testing.assert_allclose(plant.CalcBiasTerm(context), appendix_C(q, v) @ v, atol=1e-12)
    # Drake writes gravity on the right-hand side.
    np.testing.assert_allclose(
        -plant.CalcGravityGeneralizedForces(context), appendix_g(q), atol=1e-12
    )


def test_gravity_is_9_8(plant_and_context):
    np.testing.assert_array_equal(
        plant_and_context[0].gravity_field().gravity_vector(), [0, 0, -9.8]
    )


def test_two_moving_bodies():
    assert [b.name() for b in moving_bodies(make_plant(PlantConfig()))] == ["link1", "link2"]
