"""A counter-based random stream for the compiled kernels.

Each world carries a 64-bit key (drawn at reset from the world's
``numpy.random.Generator``); a draw is a pure function of (key, stream, counter), so a
world's randomness lives in its state and a batch of N worlds equals N single worlds.
The mixing function is SplitMix64 (Steele, Lea and Flood, 2014).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_STREAM = np.uint64(0xD1B54A32D192ED03)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@njit(cache=True, inline="always")
def mix64(x):
    """SplitMix64's finaliser: a bijective 64-bit mix of ``x`` (uint64)."""
    x = x + _GOLDEN
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    return x ^ (x >> _S31)


@njit(cache=True, inline="always")
def uniform01(key, stream, counter):
    """A uniform draw in [0, 1) for (key, stream, counter); all three are integers."""
    x = mix64(np.uint64(key) ^ (np.uint64(stream) * _STREAM))
    x = mix64(x + np.uint64(counter) * _GOLDEN)
    return np.float64(x >> _S11) * _INV53
