"""Shared fixtures: a light 3-link arm written on the fly, and a seeded random generator
(the shared helpers are the package tests/helpers/)."""

import numpy as np
import pytest

from afsnc_drake.model.models_gen import point_mass_arm_urdf


@pytest.fixture
def three_link_urdf(tmp_path):
    path = tmp_path / "three_link.urdf"
    path.write_text(point_mass_arm_urdf(3, masses=[1.0, 0.8, 0.5], lengths=[1.0, 0.8, 0.6]))
    return str(path)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
