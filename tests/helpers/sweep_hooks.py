"""Faults injected into the worker processes of a sweep, for tests/unit/studies/test_sweep.py.

:func:`hook_env` writes a ``sitecustomize`` module (Python imports it at the start of every
process whose path holds it: the sweep command and each of its workers) that wraps
``afsnc_drake.studies.sweep.worker.run_one`` as ``AFSNC_TEST_FAULT`` says:

- ``kill:<id>``: the worker running run ``<id>`` kills itself with SIGKILL, every time;
- ``kill-once:<id>``: only the first time (a marker file in ``AFSNC_TEST_DIR`` remembers);
- ``sleep:<id>``: run ``<id>`` sleeps for an hour;
- ``block-from-seed:<k>``: runs of seed >= k sleep for an hour (so that exactly the runs
  of the smaller seeds that come first in the sweep's order finish);
- ``raise``: every run raises inside the worker, outside run_one's own handling.
"""

import os
from pathlib import Path

HOOK = """
import os

_fault = os.environ.get("AFSNC_TEST_FAULT")
if _fault:
    import signal
    import time

    import afsnc_drake.studies.sweep.worker as _sweep

    _run_one = _sweep.run_one

    def run_one(cfg_json, run):
        what, _, arg = _fault.partition(":")
        if what == "kill" and run["id"] == arg:
            os.kill(os.getpid(), signal.SIGKILL)
        if what == "kill-once" and run["id"] == arg:
            marker = os.path.join(os.environ["AFSNC_TEST_DIR"], "killed-once")
            try:
                os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
            except FileExistsError:
                pass
            else:
                os.kill(os.getpid(), signal.SIGKILL)
        if (what == "sleep" and run["id"] == arg) or (
            what == "block-from-seed" and run["seed"] >= int(arg)
        ):
            time.sleep(3600)
        if what == "raise":
            raise RuntimeError("injected failure")
        return _run_one(cfg_json, run)

    _sweep.run_one = run_one
"""


def hook_env(folder, fault):
    """The environment of a sweep command with ``fault`` injected (see the module
    docstring).

    Args:
        folder: a scratch folder (the hook module and markers go there).
        fault: the ``AFSNC_TEST_FAULT`` value, or None for no fault.
    """
    hook_dir = Path(folder) / "hook"
    hook_dir.mkdir(exist_ok=True)
    (hook_dir / "sitecustomize.py").write_text(HOOK)
    path = [str(hook_dir)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path), "AFSNC_TEST_DIR": str(folder)}
    env.pop("AFSNC_TEST_FAULT", None)
    if fault is not None:
        env["AFSNC_TEST_FAULT"] = fault
    return env
