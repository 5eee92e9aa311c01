"""Compiling one batched kernel for one world at a time and for many at once.

A batched kernel loops over worlds with ``numba.prange``. :func:`serial_and_parallel`
compiles the same Python function twice: without ``parallel`` (``prange`` is a plain
loop: no thread start-up, best for a handful of worlds) and with it (a thread per core).
One source serves both, so a batch of one and a batch of thousands run the same code and
give bit-identical results.

The threads of a parallel kernel wait for work passively (``OMP_WAIT_POLICY=PASSIVE``,
set here unless the environment already sets it, before numba starts its OpenMP
threads). An actively waiting thread spins for its time slice; where the machine's cores
are busy with other work (another benchmark, a learner's threads), every parallel call
then waits for a spinning thread to be descheduled, about 11 ms a call on 2 busy cores
whatever the batch: a 32-world step took 11 ms instead of 0.14 ms (``docs/scaling.md``,
"Threads on a busy machine").
"""

from __future__ import annotations

import os
import types

from numba import njit

__all__ = ["serial_and_parallel", "WAIT_POLICY"]

WAIT_POLICY = "PASSIVE"
"""The OpenMP wait policy of the kernels' threads unless ``OMP_WAIT_POLICY`` is set."""

os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)


def serial_and_parallel(fn):
    """(serial, parallel) numba dispatchers of ``fn``, each cached under its own name."""

    def compile_as(suffix: str, parallel: bool):
        f = types.FunctionType(
            fn.__code__, fn.__globals__, fn.__name__ + suffix, fn.__defaults__, fn.__closure__
        )
        f.__qualname__ = fn.__qualname__ + suffix
        f.__module__ = fn.__module__
        f.__doc__ = fn.__doc__
        return njit(cache=True, parallel=parallel)(f)

    return compile_as("_serial", False), compile_as("_parallel", True)
