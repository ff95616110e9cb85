"""Which control step the controllers run: the compiled one (C) or the numpy one.

Both compute one sample of THEORY.md sections 4 and 10. The numpy step is
:func:`afsnc_drake.core.update.control_update`, composed of the plain functions of surfaces.py,
rbf.py and laws.py: the reference. The compiled step is the C function ``step`` of the
extension module ``afsnc_drake._step`` (afsnc_drake/csrc/step.c): the same operations in
one call, on the same parameter vector (the layout of
:data:`afsnc_drake.config.params.PARAM_VECTOR_FIELDS`), tested against the numpy step in every
mode (tests/unit/core/test_compiled_step.py, 1e-12). It exists for speed only (docs/PERFORMANCE.md).
The same extension holds :data:`model_terms`, the compiled form of the Newton-Euler pass
behind the true f(x) of eq. (15) (afsnc_drake/model/rnea.py, true_dynamics.model_terms), chosen
the same way.

The extension is built by ``pip install`` when a C compiler is present (it is optional:
without one the install succeeds and the numpy step runs). It carries the hash of the
source it was built from; when that source is at hand (a source checkout) and differs,
the build is stale and is not used.

Choosing (the ``step`` argument of the controllers, or the environment variable
``AFSNC_DRAKE_STEP`` for ``"auto"``):

- ``"auto"`` (default): compiled when available and current, else numpy;
- ``"compiled"``: compiled, or a ConfigError saying why it is not available;
- ``"numpy"``: the numpy step.

The compiled step runs for float controllers only; scalar-converted ones (AutoDiffXd)
run the numpy step.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pathlib
import warnings
from typing import Literal

from afsnc_drake.errors import ConfigError

try:
    import afsnc_drake._step as _ext

    _IMPORT_ERROR = None
except ImportError as exc:  # built without a compiler, or not installed
    _ext = None
    _IMPORT_ERROR = exc

#: Accepted values of a controller's ``step`` argument.
STEP_CHOICES = ("auto", "compiled", "numpy")
#: The environment variable that sets what ``"auto"`` means (``compiled`` or ``numpy``).
ENV_VAR = "AFSNC_DRAKE_STEP"
#: The C source of the compiled step.
SOURCE = pathlib.Path(__file__).parent.parent / "csrc" / "step.c"

#: Return codes and flags of :func:`step` (the values of csrc/step.c's enums; a test
#: checks them against the built module).
DONE, CHECK_STATE, CHECK_TORQUE = 0, 2, 3
FLAG_FAST, FLAG_NETWORK, FLAG_ADAPTIVE, FLAG_NO_STATE_CHECK = 1, 2, 4, 8
#: ``step(flags, period, params, x_state, x_desired, x_accel, state)``: one sample,
#: updating in place the controller's state [tau (n), s (n), f_hat (n), xi_used,
#: w_norm (n), W (b n, row-major), xi]; x_accel may be None (zero). None without the
#: extension; only called when :func:`available` (a stale build may lack it).
step = getattr(_ext, "step", None)
#: ``model_terms(tree, q, v, w, a, out)``: D(q) a + C(q, v) w + g(q) per row of the (N, n)
#: arrays, into ``out``, on the tree of :func:`afsnc_drake.model.rnea.pack_tree`
#: (true_dynamics.model_terms). None without the extension.
model_terms = getattr(_ext, "model_terms", None)


def source_hash() -> str | None:
    """The hash setup.py compiles in (sha256 of the C source, 16 hex digits), or None
    when the source is not at hand (an installed package without it).

    setup.py computes it the same way (it runs before the package can be imported);
    ``test_the_compiled_step_is_built_from_this_source`` fails if the two ever differ.
    """
    try:
        return hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]
    except OSError:
        return None


@functools.cache
def unavailable_reason() -> str | None:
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


def available() -> bool:
    """True when the compiled step is installed and built from the current source."""
    return unavailable_reason() is None


@functools.cache
def _warn_stale_once() -> None:
    warnings.warn(
        f"afsnc_drake: not using the compiled control step: "
        f"{unavailable_reason()}; the numpy step runs instead",
        stacklevel=3,
    )


def resolve_step(step: str = "auto", field: str = "step") -> Literal["compiled", "numpy"]:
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
