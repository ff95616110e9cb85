"""The README's own-diagram example (examples/minimal_diagram.py) runs and regulates."""

import runpy
from pathlib import Path

import numpy as np

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "minimal_diagram.py"


def test_minimal_diagram_reaches_the_set_point():
    final_q = runpy.run_path(str(EXAMPLE), run_name="__main__")["final_q"]
    # A constant target with no disturbance: s -> 0 makes e decay like exp(-20 t) once
    # the network has learned gravity; after 5 s the error is far below a milliradian.
    np.testing.assert_allclose(final_q, [0.3, -0.2], atol=1e-3)
