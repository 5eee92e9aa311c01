"""Compiling one batched kernel for one world at a time and for many at once.

A batched kernel loops over worlds with ``numba.prange``. :func:`serial_and_parallel`
compiles the same Python function twice: without ``parallel`` (``prange`` is a plain
loop: no thread start-up, best for a handful of worlds) and with it (a thread per core).
One source serves both, so a batch of one and a batch of thousands run the same code and
give bit-identical results.
"""

from __future__ import annotations

import types

from numba import njit

__all__ = ["serial_and_parallel"]


def serial_and_parallel(fn):
    """(serial, parallel) numba dispatchers of ``fn``, each cached under its own name."""

    def compile_as(suffix: str, parallel: bool):
        f = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + suffix,
                               fn.__defaults__, fn.__closure__)  # fmt: skip
        f.__qualname__ = fn.__qualname__ + suffix
        f.__module__ = fn.__module__
        f.__doc__ = fn.__doc__
        return njit(cache=True, parallel=parallel)(f)

    return compile_as("_serial", False), compile_as("_parallel", True)
