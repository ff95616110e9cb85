"""The seams of issue 22: the controllers in a Drake user's own diagram behave like Drake's
own systems (THEORY.md section 12). Expected values come from Drake's own systems, the
equations, or a known property; each test failed on the code before its fix."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, PassThrough

import afsnc_drake as ad
from afsnc_drake.loop.assembly import build_closed_loop


# --- seam 1: default names ---------------------------------------------------------------
def test_two_bare_controllers_of_one_kind_build_like_drake_systems():
    # Two PassThrough systems added without names build (Drake gives each a unique name);
    # two controllers of one kind must too. The failure was a DRAKE_DEMAND that ends the
    # process, so the build runs in a child process.
    code = textwrap.dedent(
        """
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import PassThrough
        import afsnc_drake as ad
        b = DiagramBuilder()
        names = []
        for _ in range(2):
            names.append(b.AddSystem(PassThrough(1)).get_name())
        for _ in range(2):
            names.append(b.AddSystem(ad.AfsncController(2)).get_name())
        b.Build()
        assert len(set(names)) == 4, names
        print("built")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and "built" in out.stdout, out.stderr[-2000:]


def test_the_library_diagrams_still_name_the_controller_by_its_kind():
    sc = ad.load_scenario("paper")
    sc.duration = 0.1
    loop = build_closed_loop(sc, "nnsmc")
    assert loop.diagram.GetSubsystemByName("nnsmc") is loop.controller
