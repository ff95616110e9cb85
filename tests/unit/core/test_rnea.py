"""The batch Newton-Euler pass (afsnc_drake.model.rnea) against Drake's mass matrix, bias term
and gravity, and eq. (15)'s model terms by both ways."""

import numpy as np
import pytest

from afsnc_drake.config.scenario import PlantConfig
from afsnc_drake.core import kernel
from afsnc_drake.model.plant import apply_masses, make_plant
from afsnc_drake.model.rnea import inverse_dynamics, pack_tree, tree_model
from afsnc_drake.model.true_dynamics import model_terms, model_terms_drake

MODELS = [
    ("models/two_link_arm.urdf", None),
    ("models/three_link_arm.urdf", [1.0, 2.0, 0.5]),  # with mass overrides
    ("models/five_link_arm.urdf", None),
    ("models/iiwa14.urdf", None),  # spatial, welded base
]


def _model(path, masses):
    plant = make_plant(PlantConfig(model=path, gravity=9.81))
    context = plant.CreateDefaultContext()
    if masses is not None:
        apply_masses(plant, context, masses)
    return plant, context


@pytest.mark.parametrize("path, masses", MODELS)
def test_batch_inverse_dynamics_is_drakes(path, masses):
    plant, context = _model(path, masses)
    n = plant.num_velocities()
    rng = np.random.default_rng(len(path))
    q, v, vd = (rng.uniform(-2.0, 2.0, (20, n)) for _ in range(3))
    expected = []
    for k in range(20):
        plant.SetPositions(context, q[k])
        plant.SetVelocities(context, v[k])
        expected.append(
            plant.CalcMassMatrix(context) @ vd[k]
            + plant.CalcBiasTerm(context)
            - plant.CalcGravityGeneralizedForces(context)
        )
    got = inverse_dynamics(tree_model(plant, context), q, v, vd)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("path, masses", MODELS)
@pytest.mark.parametrize("step", ["numpy", "compiled"])
def test_model_terms_by_every_way_agree(path, masses, step):
    if step == "compiled" and not kernel.available():
        pytest.skip(f"the compiled step is not available: {kernel.unavailable_reason()}")
    plant, context = _model(path, masses)
    n = plant.num_velocities()
    rng = np.random.default_rng(7)
    q, v, w, a = (rng.uniform(-1.5, 1.5, (15, n)) for _ in range(4))
    ref = model_terms_drake(plant, context, q, v, w, a)
    np.testing.assert_allclose(
        model_terms(plant, context, q, v, w, a, step=step),
        ref,
        rtol=0,
        atol=1e-12 * np.abs(ref).max(),
    )


@pytest.mark.skipif(not kernel.available(), reason="the compiled step is not available")
def test_the_compiled_model_terms_refuse_a_malformed_tree():
    plant, context = _model("models/two_link_arm.urdf", None)
    tree = pack_tree(tree_model(plant, context))
    q = np.zeros((3, plant.num_velocities()))
    out = np.empty_like(q)
    with pytest.raises(ValueError, match="tree must hold"):
        kernel.model_terms(tree[:-1], q, q, q, q, out)
    bad = tree.copy()
    bad[5] = 2.0  # joint 0's parent: a later joint
    with pytest.raises(ValueError, match="joint 0 of the tree is malformed"):
        kernel.model_terms(bad, q, q, q, q, out)
    with pytest.raises(ValueError, match="a must hold 6 values"):
        kernel.model_terms(tree, q, q, q, q[:2], out)


def test_an_unsupported_tree_is_left_to_drake():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import PrismaticJoint, SpatialInertia

    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("slider", SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    plant.AddJoint(PrismaticJoint("p", plant.world_frame(), body.body_frame(), [1.0, 0, 0]))
    plant.Finalize()
    assert tree_model(plant, plant.CreateDefaultContext()) is None
