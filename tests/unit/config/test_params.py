"""Controller parameters: defaults per kind, broadcasting, and errors that name the field."""

import numpy as np
import pytest

from afsnc_drake.config.params import (
    CONTROLLER_KINDS,
    ControllerParams,
    default_params,
    resolve_params,
)
from afsnc_drake.errors import ConfigError


@pytest.mark.parametrize(
    "kind, k2", [("smc", 35.0), ("nnsmc", 1.0), ("nnsmac", 1.0), ("afsnc", 1.0)]
)
def test_k2_default_per_kind(kind, k2):
    assert float(default_params(kind).k2) == k2


def test_paper_defaults():
    p = resolve_params(ControllerParams(), 2)
    np.testing.assert_array_equal(p.k1, [15, 15])
    np.testing.assert_array_equal(p.r, [0.6, 0.6])
    assert (p.num_centers, p.width, p.c_span, p.xi0) == (12, np.sqrt(2), 1.5, 10.0)


def test_per_joint_list_is_kept():
    p = resolve_params(ControllerParams(k1=[10.0, 20.0, 30.0]), 3)
    np.testing.assert_array_equal(p.k1, [10, 20, 30])


@pytest.mark.parametrize(
    "changes, field",
    [
        (dict(k1=0.0), "controllers.afsnc.k1"),
        (dict(k2=-1.0), "controllers.afsnc.k2"),
        (dict(width=0.0), "controllers.afsnc.width"),
        (dict(r=-0.5), "controllers.afsnc.r"),
        (dict(num_centers=0), "controllers.afsnc.num_centers"),
        (dict(k1=[1.0, 2.0, 3.0]), "controllers.afsnc.k1"),
        (dict(phi2=float("nan")), "controllers.afsnc.phi2"),
        (dict(switching="tanh"), "controllers.afsnc.switching"),
        (dict(xi_max=5.0), "controllers.afsnc.xi_max"),
    ],
)
def test_bad_field_is_named(changes, field):
    with pytest.raises(ConfigError) as info:
        resolve_params(ControllerParams(**changes), 2, "controllers.afsnc")
    assert info.value.field == field
    assert str(info.value).startswith(field)


def test_unknown_kind_lists_the_accepted_ones():
    with pytest.raises(ConfigError, match="smc, nnsmc, nnsmac, afsnc, ctc, pd"):
        default_params("pid")
    assert CONTROLLER_KINDS == ("smc", "nnsmc", "nnsmac", "afsnc", "ctc", "pd")


@pytest.mark.parametrize(
    "q_gain, sigma_w, bad_joint",
    [
        ([20.0, 10.0], 20.0, 1),  # joint 1: 0.005 * 20 * 20 = 2.0, the bound itself
        ([10.0, 30.0], 14.0, 2),  # joint 2: 0.005 * 30 * 14 = 2.1
        ([20.0, 20.0], 19.9, None),  # 1.99 on both: a stable leak
    ],
)
def test_sigma_leak_bound_with_the_control_period(q_gain, sigma_w, bad_joint):
    # W <- (1 - T q sigma_w) W + ...: |1 - T q sigma_w| < 1 needs T q sigma_w < 2.
    params = ControllerParams(q_gain=q_gain, leakage="sigma", sigma_w=sigma_w)
    resolve_params(params, 2, "controllers.afsnc")  # no period: not checked
    if bad_joint is None:
        assert resolve_params(params, 2, "controllers.afsnc", 0.005).sigma_w == sigma_w
        return
    with pytest.raises(ConfigError) as info:
        resolve_params(params, 2, "controllers.afsnc", 0.005)
    assert info.value.field == "controllers.afsnc.sigma_w"
    assert f"joint {bad_joint}:" in str(info.value)


def test_e_modification_has_no_static_bound():
    # Its leak rate sigma_w ||s|| depends on the run, so a large sigma_w is accepted.
    params = ControllerParams(leakage="e", sigma_w=100.0)
    assert resolve_params(params, 2, "controllers.afsnc", 0.005).leakage == "e"
