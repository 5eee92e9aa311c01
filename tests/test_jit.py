"""The compiled kernels' threads: one source serial and parallel, waiting passively."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from numba import prange

from iarc_gym._jit import WAIT_POLICY, serial_and_parallel

PROBE = "import os, iarc_gym.sim; print(os.environ.get('OMP_WAIT_POLICY'))"


@pytest.mark.parametrize("given, kept", [(None, WAIT_POLICY), ("ACTIVE", "ACTIVE")])
def test_the_threads_wait_passively_unless_the_environment_says_otherwise(given, kept):
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == kept


def _scaled_sums(x, out):
    for b in prange(x.shape[0]):
        acc = 0.0
        for j in range(x.shape[1]):
            acc += x[b, j] * (j + 1.0)
        out[b] = acc


def test_serial_and_parallel_compile_one_source_to_the_same_results():
    serial, parallel = serial_and_parallel(_scaled_sums)
    assert serial.__name__.endswith("_serial") and parallel.__name__.endswith("_parallel")
    x = np.random.default_rng(3).normal(size=(257, 9))
    a, b = np.empty(257), np.empty(257)
    serial(x, a)
    parallel(x, b)
    assert a.tobytes() == b.tobytes() and np.allclose(a, x @ np.arange(1.0, 10.0))
