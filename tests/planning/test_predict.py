"""What a target does if left alone, and the turns that point it at the green line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.planning.predict import exit_in, off_north, touches_needed

Q = math.pi / 4


def unit(deg):
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


@pytest.mark.parametrize("heading, off", [(90, 0), (135, 45), (180, 90), (270, 180), (45, 315)])
def test_off_north_is_the_clockwise_turn_to_north(heading, off):
    assert math.degrees(off_north(unit(heading))) == pytest.approx(off % 360, abs=1e-9)


@pytest.mark.parametrize("off_deg, k", [(0, 0), (20, 0), (340, 0), (45, 1), (90, 2),
                                        (180, 4), (300, 7), (67, 1), (68, 2)])  # fmt: skip
def test_touches_needed_brings_the_heading_within_tolerance(off_deg, k):
    got = int(touches_needed(np.array(math.radians(off_deg)), Q, math.pi / 8))
    assert got == k
    left = math.radians(off_deg) - got * Q  # each touch turns 45 degrees clockwise
    assert min(abs(left), abs(2 * math.pi - left)) <= math.pi / 8 + 1e-9


def test_exit_in_gives_the_edge_and_time_of_a_straight_drive():
    pos = np.array([[0.0, 5.0], [0.0, 0.0], [9.0, 0.0], [0.0, 0.0]])
    vel = np.array([[0.0, 0.5], [0.0, -1.0], [1.0, 1.0], [0.0, 0.0]])
    t, edge = exit_in(pos, vel, 10.0)
    np.testing.assert_allclose(t[:3], [10.0, 10.0, 1.0])
    assert list(edge) == [0, 1, 2, -1] and np.isinf(t[3])
