"""A quick module lookup for defining Drake ``TemplateSystem``\\ s at import time.

Drake finds the module that defines a template (and each of the two template methods it
adds per scalar type) with ``inspect.stack()``, which reads the source of every frame on
the stack. :func:`quick_module_lookup` swaps in a lookup by the frame's globals while
:mod:`afsnc_drake.systems.controllers` defines and instantiates its four templates, and
puts Drake's own back afterwards (docs/DESIGN.md has the measured saving).
"""

import contextlib
import sys
import types
from collections.abc import Iterator


@contextlib.contextmanager
def quick_module_lookup() -> Iterator[None]:
    """Drake finds the module that defines a template (and each of the two template
    methods it adds per scalar type) with ``inspect.stack()``, which reads the source of
    every frame on the stack: about 10 ms a call, 0.1 s of the package's import for the
    four templates (measured). While the templates are defined, the same lookup is done
    from the frame's globals, as ``inspect.getmodule`` would find it.

    Drake's private ``pydrake.common.cpp_template._get_module_from_stack`` is replaced
    only inside the ``with`` block and restored on leaving it (also on an exception); on
    a Drake without it nothing is changed.
    """
    from pydrake.common import cpp_template

    original = getattr(cpp_template, "_get_module_from_stack", None)
    if original is None:  # another Drake: leave it as it is
        yield
        return

    def module_of_frame(frame: int = 2) -> types.ModuleType:
        return sys.modules[sys._getframe(frame).f_globals["__name__"]]

    cpp_template._get_module_from_stack = module_of_frame
    try:
        yield
    finally:
        cpp_template._get_module_from_stack = original
