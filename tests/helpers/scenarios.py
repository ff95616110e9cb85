"""Scenarios the tests share."""

import dataclasses

import numpy as np

from afsnc_drake.config.scenario import Scenario


def short_scenario(duration=1.0, **changes):
    """The paper scenario, shortened."""
    return dataclasses.replace(Scenario(), duration=duration, **changes)


def with_robust_adaptation(sc):
    """``sc`` with the robust modifications of THEORY.md section 10 switched on: the actuator
    limit given to the controllers, anti-windup, both leakages, a dead zone and a projection
    that binds (in place; returns ``sc``)."""
    sc.faults.torque_limit = np.array([25.0, 8.0])
    for kind, leakage in (("nnsmc", "sigma"), ("nnsmac", "e"), ("afsnc", "sigma")):
        p = getattr(sc.controllers, kind)
        p.anti_windup, p.leakage, p.sigma_w = True, leakage, 0.5
        p.dead_zone = np.array([1e-3, 2e-3])
        p.w_max = np.array([0.3, 0.05])
        p.gamma_xi = 5.0
    return sc
