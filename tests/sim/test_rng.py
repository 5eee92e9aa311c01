"""The counter-based random stream."""

from __future__ import annotations

import numpy as np

from iarc_gym.sim.rng import uniform01


def test_uniform_in_unit_interval_and_well_spread():
    u = np.array([uniform01(np.uint64(987654321), 2, i) for i in range(20000)])
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.01
    assert abs(u.var() - 1 / 12) < 0.003
    hist, _ = np.histogram(u, bins=10, range=(0, 1))
    assert hist.min() > 1800


def test_pure_function_of_key_stream_counter():
    a = uniform01(np.uint64(5), 1, 7)
    assert a == uniform01(np.uint64(5), 1, 7)
    assert a != uniform01(np.uint64(5), 1, 8)
    assert a != uniform01(np.uint64(5), 2, 7)
    assert a != uniform01(np.uint64(6), 1, 7)
