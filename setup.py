"""The compiled control step, the one part of the build that pyproject.toml cannot
declare: the C extension ``afsnc_drake._step`` (afsnc_drake/csrc/step.c).

It is optional: without a C compiler the install still succeeds and the controllers use
their numpy step (afsnc_drake/core/kernel.py says which one runs). The hash of the C source
is compiled in so that a build older than its source is detected and not used.
"""

import hashlib
import pathlib
import sys

from setuptools import Extension, setup

SOURCE = "afsnc_drake/csrc/step.c"
digest = hashlib.sha256(pathlib.Path(SOURCE).read_bytes()).hexdigest()[:16]
# -O3 lets gcc/clang vectorize the small loops; no -ffast-math (IEEE results, as numpy).
flags = [] if sys.platform == "win32" else ["-O3", "-fno-fast-math"]

setup(
    ext_modules=[
        Extension(
            "afsnc_drake._step",
            [SOURCE],
            define_macros=[("STEP_SOURCE_HASH", f'"{digest}"')],
            extra_compile_args=flags,
            optional=True,
        )
    ]
)
