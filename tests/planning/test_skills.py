"""The safety filter keeps every command clear of obstacles, the arena's edges and the
ceiling; the touch and block skills aim where they should."""

from __future__ import annotations

import numpy as np

from iarc_gym.planning.skills import SkillParams, block, hold, safe, touch

P = SkillParams()
REACH = 0.47


def test_closing_speed_on_an_obstacle_is_capped_by_the_braking_distance():
    uav = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    obst = np.array([[[2.0, 0.0]], [[REACH + P.min_gap + 0.01, 0.0]], [[0.6, 0.0]]])
    v = np.tile([[4.0, 1.0, 0.0]], (3, 1))
    out = safe(v, uav, obst, np.zeros_like(obst), REACH, 10.0, P)
    gap = obst[:, 0, 0] - REACH - P.min_gap
    allowed = np.minimum(np.sqrt(2 * P.brake_accel * np.maximum(gap, 0)), P.gap_gain * gap)
    assert out[0, 0] <= allowed[0] + 1e-12 and out[1, 0] <= allowed[1] + 1e-12
    assert out[2, 0] < 0  # inside the minimum gap: pushed away
    np.testing.assert_allclose(out[:, 1], 1.0)  # the tangential speed is kept


def test_a_moving_obstacle_is_judged_by_the_relative_speed():
    uav = np.array([[0.0, 0.0, 1.0]])
    obst = np.array([[[1.0, 0.0]]])
    towards = np.array([[[-1.0, 0.0]]])  # it comes at 1 m/s: the UAV must back off
    out = safe(np.zeros((1, 3)), uav, obst, towards, REACH, 10.0, P)
    assert out[0, 0] < -0.5


def test_arena_edges_and_ceiling():
    uav = np.array([[9.5, -9.5, 2.5]])
    out = safe(np.array([[3.0, -3.0, 1.0]]), uav, np.zeros((1, 0, 2)), np.zeros((1, 0, 2)),
               REACH, 10.0, P)  # fmt: skip
    assert out[0, 0] < 0 < out[0, 1] and out[0, 2] < 0


def test_touch_descends_only_over_a_driving_target_and_block_lands_ahead():
    uav = np.array([[0.0, 0.0, 0.6], [0.0, 0.0, 0.6], [3.0, 0.0, 1.0]])
    tp = np.array([[0.05, 0.0], [0.05, 0.0], [0.0, 0.0]])
    tv = np.zeros((3, 2))
    v = touch(uav, tp, tv, np.array([False, True, False]), 0.1, P)
    assert v[0, 2] == -P.descend_speed and v[1, 2] > -P.descend_speed  # spinning: no descent
    assert v[2, 0] < 0  # far: flies toward it
    head = np.array([[0.0, 1.0]])
    spot = np.array([[0.0, P.block_ahead]])
    b = block(np.array([[0.0, P.block_ahead, 1.0]]), np.zeros((1, 2)), head, spot,
              np.array([False]), P)  # fmt: skip
    assert b[0, 2] == -P.descend_speed  # over the spot ahead of it: down to the floor


def test_the_ceiling_brake_stops_a_climb_below_max_altitude_after_the_lag():
    """A kinematic UAV climbing flat out toward a cruise just under the ceiling stops
    below ``max_altitude`` when the climb is braked, and overshoots it without the brake."""
    import dataclasses

    from iarc_gym.vehicle import make_uav_model

    model = make_uav_model("kinematic")
    for brake in (True, False):
        sp = dataclasses.replace(SkillParams(), cruise_altitude=2.7, max_altitude=2.85,
                                 ceiling_brake=brake)  # fmt: skip
        pos = np.array([[[0.0, 0.0, 0.1]]])
        vel = np.zeros((1, 1, 3))
        extra = np.zeros((1, 1, model.extra_size))
        top = 0.0
        for _ in range(100):
            v = hold(pos[:, 0], np.zeros((1, 2)), sp)
            v = safe(v, pos[:, 0], np.full((1, 1, 2), 50.0), np.zeros((1, 1, 2)), 0.5, 10.0, sp,
                     vel[:, 0])  # fmt: skip
            model.step(pos, vel, extra, v[:, None], np.zeros((1, 1)), np.ones(1, bool), 0.1)
            top = max(top, pos[0, 0, 2])
        if brake:
            assert top < 2.85
        else:
            assert top > 2.85
