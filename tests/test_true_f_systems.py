"""The true f(x) of eq. (15) computed in the loop by Drake's C++ systems
(true_dynamics.add_true_dynamics) equals the plain functions' f at the same samples."""

import numpy as np
import pytest

import afsnc_drake as ad
from afsnc_drake.diagram import build_closed_loop, run_loop


@pytest.mark.parametrize("kind", ["smc", "nnsmac", "afsnc"])
def test_the_loop_systems_give_the_plain_f(kind):
    sc = ad.load_scenario("paper")
    sc.duration = 1.0
    sc.plant.masses = np.array([1.0, 1.7])  # the model must carry the overrides
    sc.plant.viscous_friction = np.array([0.3, 0.1])
    sc.plant.coulomb_friction = np.array(0.2)
    fast = run_loop(build_closed_loop(sc, kind))
    plain = run_loop(build_closed_loop(sc, kind, true_f=False), true_f=True)
    assert fast.f.shape == plain.f.shape == fast.q.shape
    np.testing.assert_allclose(fast.f, plain.f, rtol=0, atol=1e-12 * np.abs(plain.f).max())
    # and a lean run has none
    assert run_loop(build_closed_loop(sc, kind, true_f=False), true_f=False).f is None
