"""Scenarios the tests share."""

import dataclasses

from afsnc_drake.config.scenario import Scenario


def short_scenario(duration=1.0, **changes):
    """The paper scenario, shortened."""
    return dataclasses.replace(Scenario(), duration=duration, **changes)
