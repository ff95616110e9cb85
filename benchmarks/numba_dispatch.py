#!/usr/bin/env python3
"""Why the compiled step is a C extension and not numba: call costs, side by side.

Not a test, and numba is not a dependency: run it in an environment that has numba
(``pip install numba``) and, for the second half, afsnc_drake::

    python benchmarks/numba_dispatch.py

It prints the first-call compile time of a numba stub with the compiled step's
arguments, the dispatch cost of that (empty) numba function with the 10 arguments one
sample would need (the time, the 3 inputs and the 6 state views: numba cannot keep the
views between calls as the C ``Kernel`` does) and with only the 4 per-sample ones, and
the cost of a whole AFSNC sample in ``step()`` at the paper's sizes. Each figure is
the best of 5 loops of 200000 calls. Whatever is not installed is skipped.
"""

import importlib.util
import time

import numpy as np

CALLS = 200000


def best_us(f, args):
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(CALLS):
            f(*args)
        best = min(best, (time.perf_counter() - t0) / CALLS)
    return best * 1e6


def numba_costs():
    import numba

    @numba.njit
    def step10(t, xs, xd, xa, internal, s, W, fhat, xi_used, tau):
        internal[1] = t
        return 0

    @numba.njit
    def step4(t, xs, xd, xa):
        return 0

    args = (
        0.0,
        np.zeros(4),
        np.zeros(4),
        np.zeros(2),
        np.zeros(2),
        np.zeros(2),
        np.zeros((12, 2)),
        np.zeros(2),
        np.zeros(1),
        np.zeros(2),
    )
    t0 = time.perf_counter()
    step10(*args)
    print(
        f"numba {numba.__version__}: first call (compile) of the 10-argument stub: "
        f"{time.perf_counter() - t0:.2f} s"
    )
    step4(*args[:4])
    print(f"numba dispatch of an empty function, 10 arguments: {best_us(step10, args):.2f} us")
    print(f"numba dispatch of an empty function, 4 arguments: {best_us(step4, args[:4]):.2f} us")


def kernel_cost():
    from afsnc_drake.config.params import default_params, pack_params, resolve_params
    from afsnc_drake.core import kernel

    params = pack_params(resolve_params(default_params("afsnc"), 2), 2)
    flags = kernel.FLAG_FAST | kernel.FLAG_NETWORK | kernel.FLAG_ADAPTIVE
    state = np.concatenate([np.zeros(9 + 24), [10.0]])
    xs, xd, xa = np.full(4, 0.1), np.zeros(4), np.zeros(2)
    args = (flags, 0.005, params, xs, xd, xa, state)
    us = best_us(kernel.step, args)
    print(f"afsnc_drake step(), a whole AFSNC sample (n = 2, b = 12), 7 arguments: {us:.2f} us")


if __name__ == "__main__":
    for module, run in (("numba", numba_costs), ("afsnc_drake", kernel_cost)):
        if importlib.util.find_spec(module):
            run()
        else:
            print(f"({module} is not installed: skipped)")
