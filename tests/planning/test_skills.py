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
    out = safe(v, uav, obst, np.zeros_like(obst), reach=REACH, half=10.0, p=P)
    gap = obst[:, 0, 0] - REACH - P.min_gap
    allowed = np.minimum(np.sqrt(2 * P.brake_accel * np.maximum(gap, 0)), P.gap_gain * gap)
    assert out[0, 0] <= allowed[0] + 1e-12 and out[1, 0] <= allowed[1] + 1e-12
    assert out[2, 0] < 0  # inside the minimum gap: pushed away
    np.testing.assert_allclose(out[:, 1], 1.0)  # the tangential speed is kept


def test_a_moving_obstacle_is_judged_by_the_relative_speed():
    uav = np.array([[0.0, 0.0, 1.0]])
    obst = np.array([[[1.0, 0.0]]])
    towards = np.array([[[-1.0, 0.0]]])  # it comes at 1 m/s: the UAV must back off
    out = safe(np.zeros((1, 3)), uav, obst, towards, reach=REACH, half=10.0, p=P)
    assert out[0, 0] < -0.5


def test_arena_edges_and_ceiling():
    uav = np.array([[9.5, -9.5, 2.5]])
    out = safe(
        np.array([[3.0, -3.0, 1.0]]),
        uav,
        np.zeros((1, 0, 2)),
        np.zeros((1, 0, 2)),
        reach=REACH,
        half=10.0,
        p=P,
    )
    assert out[0, 0] < 0 < out[0, 1] and out[0, 2] < 0


def test_touch_descends_only_over_a_driving_target_and_block_lands_ahead():
    uav = np.array([[0.0, 0.0, 0.6], [0.0, 0.0, 0.6], [3.0, 0.0, 1.0]])
    tp = np.array([[0.05, 0.0], [0.05, 0.0], [0.0, 0.0]])
    tv = np.zeros((3, 2))
    v = touch(uav, tp, tv, np.array([False, True, False]), plate_height=0.1, p=P)
    assert v[0, 2] == -P.descend_speed and v[1, 2] > -P.descend_speed  # spinning: no descent
    assert v[2, 0] < 0  # far: flies toward it
    head = np.array([[0.0, 1.0]])
    spot = np.array([[0.0, P.block_ahead]])
    b = block(
        np.array([[0.0, P.block_ahead, 1.0]]),
        np.zeros((1, 2)),
        head,
        spot,
        reversing=np.array([False]),
        p=P,
    )
    assert b[0, 2] == -P.descend_speed  # over the spot ahead of it: down to the floor


def test_the_ceiling_brake_stops_a_climb_below_max_altitude_after_the_lag():
    """A kinematic UAV climbing flat out toward a cruise just under the ceiling stops
    below ``max_altitude`` when the climb is braked, and overshoots it without the brake."""
    import dataclasses

    from iarc_gym.vehicle import make_uav_model

    model = make_uav_model("kinematic")
    for brake in (True, False):
        sp = dataclasses.replace(
            SkillParams(), cruise_altitude=2.7, max_altitude=2.85, ceiling_brake=brake
        )
        pos = np.array([[[0.0, 0.0, 0.1]]])
        vel = np.zeros((1, 1, 3))
        extra = np.zeros((1, 1, model.extra_size))
        top = 0.0
        for _ in range(100):
            v = hold(pos[:, 0], np.zeros((1, 2)), sp)
            v = safe(
                v,
                pos[:, 0],
                np.full((1, 1, 2), 50.0),
                np.zeros((1, 1, 2)),
                reach=0.5,
                half=10.0,
                p=sp,
                uav_vel=vel[:, 0],
            )
            model.step(
                pos, vel, extra, v[:, None], floor=np.zeros((1, 1)), active=np.ones(1, bool), dt=0.1
            )
            top = max(top, pos[0, 0, 2])
        if brake:
            assert top < 2.85
        else:
            assert top > 2.85


def _numpy_obstacle_caps(v, uav, obstacles, obstacle_vel, reach, p, uav_vel):
    """The obstacle caps of :func:`safe` written out in numpy (its docstring's formula),
    the transcription the compiled barrier it runs is held to."""
    v = v.copy()
    off = uav[:, None, :2] - obstacles
    d = np.linalg.norm(off, axis=-1)
    n_hat = off / np.maximum(d, 1e-9)[..., None]
    gap = d - np.asarray(reach) - p.min_gap
    if uav_vel is not None:
        now = -((uav_vel[:, None, :2] - obstacle_vel) * n_hat).sum(axis=-1)
        gap = gap - p.lag * np.maximum(now, 0.0)
    allowed = np.sqrt(2.0 * p.brake_accel * np.maximum(gap, 0.0))
    allowed = np.where(gap > 0, np.minimum(allowed, p.gap_gain * gap), p.repulsion_gain * gap)
    watched = gap < p.watch_distance
    for _ in range(p.filter_passes):
        for o in range(obstacles.shape[1]):
            m = watched[:, o]
            nh = n_hat[m, o]
            closing = -((v[m, :2] - obstacle_vel[m, o]) * nh).sum(axis=1)
            v[m, :2] += np.maximum(closing - allowed[m, o], 0.0)[:, None] * nh
    return v


def test_the_obstacle_caps_are_the_braking_barrier_of_the_formula():
    """With the arena and ceiling out of reach, :func:`safe` (the compiled barrier shared
    with ``braking_barrier``) equals the formula written out in numpy, obstacles moving,
    with and without the UAV's velocity, on the centre of an obstacle included."""
    rng = np.random.default_rng(3)
    n, m = 400, 5
    uav = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(0, 1.5, n)])
    obst = rng.uniform(-4, 4, (n, m, 2))
    obst[0, 0] = uav[0, :2]  # on a centre
    ovel = rng.normal(0, 0.5, (n, m, 2))
    v = rng.normal(0, 2, (n, 3))
    uvel = rng.normal(0, 2, (n, 3))
    reach = rng.uniform(0.3, 0.6, m)
    for vel in (uvel, None):
        got = safe(v, uav, obst, ovel, reach=reach, half=100.0, p=P, uav_vel=vel)
        want = _numpy_obstacle_caps(v, uav, obst, ovel, reach, P, vel)
        np.testing.assert_allclose(got[:, :2], want[:, :2], rtol=0, atol=1e-12)
        assert (np.abs(got[:, :2] - v[:, :2]).max(axis=1) > 1e-3).sum() > 50  # it caps
