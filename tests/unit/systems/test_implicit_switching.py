"""The implicit switching of THEORY.md section 14 in the closed loop: on the paper scenario
SMC's sign term flips every sample (its torque's total variation is about 2 K2 / T per
second, section 4.5), and the implicit term, with the arm's effective inertias, does not."""

import dataclasses

import numpy as np

from afsnc_drake.config.scenario import load_scenario
from afsnc_drake.loop.simulation import simulate
from afsnc_drake.model.gains import effective_inertia, mass_matrix


def test_implicit_switching_removes_smcs_chattering_on_the_paper_scenario():
    runs = {}
    for mode in ("sign", "implicit"):
        sc = load_scenario("paper")
        sc.duration = 3.0
        inertia = effective_inertia(mass_matrix(sc.plant, [0.0, 0.0]))
        sc.controllers.smc = dataclasses.replace(
            sc.controllers.smc, switching=mode, inertia=inertia
        )
        runs[mode] = simulate(sc, "smc").metrics
    sign, implicit = np.array(runs["sign"]["tv_per_s"]), np.array(runs["implicit"]["tv_per_s"])
    # The relay: |delta tau| = 2 K2 = 70 N m per sample at most, 14000 N m/s; it is near that.
    assert np.all(sign > 0.3 * 2 * 35.0 / 0.005)
    assert np.all(implicit < 0.01 * sign)
