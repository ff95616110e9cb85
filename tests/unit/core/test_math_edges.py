"""Edge cases of the plain math of THEORY.md section 4 (surfaces.py, rbf.py, laws.py) that
the hand-value tests beside them leave open, each found by a mutant that survived them
(docs/TESTING.md)."""

import numpy as np
import pytest

from afsnc_drake.core.laws import switching
from afsnc_drake.core.rbf import rbf_centers
from afsnc_drake.core.surfaces import sig_rate


def test_two_centres_sit_at_plus_and_minus_c_span():
    np.testing.assert_array_equal(rbf_centers(2, 1.5, 3), [[-1.5] * 3, [1.5] * 3])


@pytest.mark.parametrize("r", [1.0, 1.5, 5 / 3])
def test_sig_rate_is_not_floored_for_r_of_one_or_more(r):
    # THEORY.md section 5 floors |e| only for r < 1: r |e|^(r-1) e_dot is 0 at e = 0 for
    # r > 1 (and e_dot for r = 1); a floor would give r 1e-6^(r-1) e_dot instead.
    e = np.array([0.0, 1e-9])
    expected = r * np.abs(e) ** (r - 1) * 2.0
    np.testing.assert_array_equal(sig_rate(e, np.array([2.0, 2.0]), r), expected)


def test_saturation_boundary_defaults_to_0_05():
    # THEORY.md section 4: Phi = 0.05 by default.
    np.testing.assert_allclose(switching(np.array([0.025, -0.1]), "saturation"), [0.5, -1.0])
