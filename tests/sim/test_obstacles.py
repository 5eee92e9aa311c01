"""Obstacle robots (docs/rules.md, "Obstacle robot")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from world_helpers import make_world, run


def test_obstacles_start_evenly_on_the_5m_circle_heading_clockwise():
    w = make_world()
    p = w.state.obstacle_pos[0]
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 5.0, atol=1e-12)
    angles = np.sort(np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi))
    np.testing.assert_allclose(np.diff(angles), np.pi / 2, atol=1e-12)
    for o in range(4):
        radial = p[o] / 5.0
        h = w.state.obstacle_heading[0, o]
        # heading is the clockwise tangent: radial rotated by -90 degrees
        np.testing.assert_allclose([math.cos(h), math.sin(h)], [radial[1], -radial[0]], atol=1e-12)


def test_obstacles_circle_clockwise_at_033_mps_on_the_5m_circle():
    w = make_world(n_targets=1)
    w.state.target_pos[0, 0] = (-9.0, -9.0)  # out of the way
    a0 = np.arctan2(w.state.obstacle_pos[0, :, 1], w.state.obstacle_pos[0, :, 0])
    t = 30.0
    run(w, t, dt=0.1)
    p = w.state.obstacle_pos[0]
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 5.0, atol=1e-9)
    a1 = np.arctan2(p[:, 1], p[:, 0])
    swept = (a1 - a0 + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(swept, -0.33 * t / 5.0, atol=1e-9)  # negative: clockwise


def test_obstacle_stops_while_bumped_and_resumes_when_clear():
    w = make_world(n_targets=1)
    w.state.target_pos[0, 0] = (-9.0, -9.0)
    # a second obstacle right in front of obstacle 0 presses its bumper
    p0 = w.state.obstacle_pos[0, 0].copy()
    h0 = w.state.obstacle_heading[0, 0]
    w.state.obstacle_pos[0, 1] = p0 + 0.3405 * np.array([math.cos(h0), math.sin(h0)])
    w.state.obstacle_heading[0, 1] = h0
    w.step(0.1)
    assert w.state.obstacle_stopped[0, 0]
    assert not w.state.obstacle_stopped[0, 1]
    before = w.state.obstacle_pos[0, 0].copy()
    w.step(0.1)
    np.testing.assert_array_equal(w.state.obstacle_pos[0, 0], before)
    run(w, 1.0, dt=0.1)  # obstacle 1 drives away along the circle
    assert not w.state.obstacle_stopped[0, 0]
    assert np.linalg.norm(w.state.obstacle_pos[0, 0] - before) > 0.0


@pytest.mark.parametrize("n", [0, 2])
def test_obstacle_count_is_a_rule(n):
    w = make_world(n_obstacles=n)
    assert w.state.obstacle_pos.shape == (1, n, 2)
    run(w, 2.0, dt=0.1)
    assert np.all(np.isfinite(w.state.target_pos))


def test_pole_heights_drawn_within_the_rules_range():
    w = make_world(n_worlds=50)
    ph = w.state.pole_height
    assert ph.min() >= w.rules.pole_height_min and ph.max() <= w.rules.pole_height_max
    assert ph.std() > 0.1
