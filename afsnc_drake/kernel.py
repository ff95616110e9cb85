"""Which control step the controllers run: the compiled one (C) or the numpy one.

Both do the same operations, in the same order, on the same precomputed matrices
(``SurfaceMap``, ``RbfFeatureMap``, ``TorqueMap``); the math is defined once, by the plain
functions of surfaces.py, rbf.py and laws.py, and both steps are tested against them and
against each other (tests/test_compiled_step.py: equal to 1e-12 in every mode). The
compiled step exists for speed only: one C call instead of about 25 numpy calls on
2- to 24-element arrays, which brings the paper run close to an all-C++ Drake diagram
(docs/PERFORMANCE.md).

The compiled step is the extension module ``afsnc_drake._step``, built from
``afsnc_drake/csrc/step.c`` by ``pip install`` when a C compiler is present (it is
optional: without one the install succeeds and the numpy step runs). It carries the hash
of the source it was built from; when that source is at hand (a source checkout) and
differs, the build is stale and is not used.

Choosing (the ``step`` argument of the controllers, or the environment variable
``AFSNC_DRAKE_STEP`` for ``"auto"``):

- ``"auto"`` (default): compiled when available and current, else numpy;
- ``"compiled"``: compiled, or a ConfigError saying why it is not available;
- ``"numpy"``: the numpy step.
"""

import functools
import hashlib
import os
import pathlib
import warnings

import numpy as np

from .errors import ConfigError

try:
    from . import _step as _ext

    _IMPORT_ERROR = None
except ImportError as exc:  # built without a compiler, or not installed
    _ext = None
    _IMPORT_ERROR = exc

#: Accepted values of a controller's ``step`` argument.
STEP_CHOICES = ("auto", "compiled", "numpy")
#: The environment variable that sets what ``"auto"`` means (``compiled`` or ``numpy``).
ENV_VAR = "AFSNC_DRAKE_STEP"
#: The C source of the compiled step.
SOURCE = pathlib.Path(__file__).with_name("csrc") / "step.c"

if _ext is not None:
    DONE, DUPLICATE = _ext.DONE, _ext.DUPLICATE
    CHECK_STATE, CHECK_TORQUE = _ext.CHECK_STATE, _ext.CHECK_TORQUE


def source_hash():
    """The hash setup.py compiles in (sha256 of the C source, 16 hex digits), or None
    when the source is not at hand (an installed package without it).

    setup.py computes it the same way (it runs before the package can be imported);
    ``test_the_compiled_step_is_built_from_this_source`` fails if the two ever differ.
    """
    try:
        return hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]
    except OSError:
        return None


@functools.lru_cache(maxsize=None)
def unavailable_reason():
    """Why the compiled step cannot run, or None when it can."""
    if _ext is None:
        return (
            f"the extension afsnc_drake._step is not installed ({_IMPORT_ERROR}); "
            f"reinstall with a C compiler present (pip install .)"
        )
    current = source_hash()
    if current is not None and _ext.SOURCE_HASH != current:
        return (
            f"the installed afsnc_drake._step was built from another version of "
            f"{SOURCE} (hash {_ext.SOURCE_HASH}, source {current}); reinstall "
            f"(pip install .)"
        )
    return None


def available():
    """True when the compiled step is installed and built from the current source."""
    return unavailable_reason() is None


@functools.lru_cache(maxsize=None)
def _warn_stale_once():
    warnings.warn(
        f"afsnc_drake: not using the compiled control step: "
        f"{unavailable_reason()}; the numpy step runs instead",
        stacklevel=3,
    )


def resolve_step(step="auto", field="step"):
    """What a controller built with ``step`` runs: ``"compiled"`` or ``"numpy"``.

    Args:
        step: one of :data:`STEP_CHOICES`.
        field: the field named in errors.

    Raises:
        ConfigError: an unknown choice, ``"compiled"`` when it is not available, or a
            bad :data:`ENV_VAR`.
    """
    if step not in STEP_CHOICES:
        raise ConfigError(field, f"must be one of {', '.join(STEP_CHOICES)}, got {step!r}")
    if step == "auto":
        env = os.environ.get(ENV_VAR, "").strip()
        if env:
            if env not in ("compiled", "numpy"):
                raise ConfigError(ENV_VAR, f"must be compiled or numpy, got {env!r}")
            step = env
            field = ENV_VAR
    if step == "numpy":
        return "numpy"
    reason = unavailable_reason()
    if reason is None:
        return "compiled"
    if step == "compiled":
        raise ConfigError(field, f"the compiled step is not available: {reason}")
    if _ext is not None:  # installed but stale: say so (a missing build is silent)
        _warn_stale_once()
    return "numpy"


def make_kernel(
    n,
    b,
    p,
    surface_map,
    features,
    torque_map,
    q_period,
    period,
    *,
    fast,
    network,
    adaptive,
    xi_constant,
    state_safe_sq,
    torque_safe_sq,
):
    """The compiled step of one controller, from its resolved parameters and maps.

    Args:
        n: joints.
        b: RBF centres.
        p: the controller's :class:`~afsnc_drake.params.ResolvedParams`.
        surface_map: its :class:`~afsnc_drake.surfaces.SurfaceMap`.
        features: its :class:`~afsnc_drake.rbf.RbfFeatureMap`.
        torque_map: its :class:`~afsnc_drake.laws.TorqueMap`.
        q_period: ``Q T`` per joint (n).
        period: T.
        fast: the fast surface (with sig(e)^r) rather than the linear one.
        network: whether the controller has the RBF network.
        adaptive: whether it adapts xi.
        xi_constant: gamma_xi = sigma_xi = 0 (xi is only clipped into [0, xi_max]).
        state_safe_sq: the bound on ||x||^2 below which the state check passes.
        torque_safe_sq: the bound on ||tau||^2 below which the torque check passes.

    Returns:
        A ``afsnc_drake._step.Kernel``: ``bind(internal, s, W, f_hat, xi_used, tau)``
        takes the state views, ``step(t, x_state, x_desired, x_accel[, check_state])``
        takes one sample and returns DONE, DUPLICATE, CHECK_STATE (nothing done: check
        the state, then step again with check_state False) or CHECK_TORQUE.
    """

    def vec(value):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(value, float), n))

    return _ext.Kernel(
        n=n,
        b=b,
        fast=fast,
        network=network,
        adaptive=adaptive,
        switching=p.switching == "saturation",
        boundary=float(p.boundary),
        A=np.ascontiguousarray(surface_map.A),
        r=vec(p.r),
        G=np.ascontiguousarray(features.G),
        K=np.ascontiguousarray(torque_map.K),
        k1=vec(p.k1),
        q_period=vec(q_period),
        gamma_xi=p.gamma_xi,
        sigma_xi=p.sigma_xi,
        xi0=p.xi0,
        xi_max=p.xi_max,
        period=period,
        xi_constant=xi_constant,
        state_safe_sq=state_safe_sq,
        torque_safe_sq=torque_safe_sq,
    )
