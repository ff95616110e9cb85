"""Shared fixtures: a light 3-link arm written on the fly, and short scenarios."""

import dataclasses

import numpy as np
import pytest

from afsnc_drake.config.scenario import Scenario
from afsnc_drake.model.models_gen import point_mass_arm_urdf


@pytest.fixture
def three_link_urdf(tmp_path):
    path = tmp_path / "three_link.urdf"
    path.write_text(point_mass_arm_urdf(3, masses=[1.0, 0.8, 0.5], lengths=[1.0, 0.8, 0.6]))
    return str(path)


def short_scenario(duration=1.0, **changes):
    """The paper scenario, shortened."""
    return dataclasses.replace(Scenario(), duration=duration, **changes)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
