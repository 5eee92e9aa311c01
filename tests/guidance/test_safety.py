"""The safety filter of pfpn_safe: the velocity obstacle and the braking barrier, against
hand-computed values and an independent, loop-by-loop implementation of their rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.guidance import (
    SafetyParams,
    braking_barrier,
    safety_filter,
    velocity_obstacle,
)

P = SafetyParams()


def _reach(s, p=P):
    return s * p.lag + s * s / (2.0 * p.brake_accel)


def test_free_command_is_unchanged_bit_for_bit():
    v = np.array([0.3, 2.9, 0.7])
    out, boxed = velocity_obstacle(v, [0, 0, 2], [[3.0, 4.0], [-5.0, 0.0]], radii=1.0)
    np.testing.assert_array_equal(out, v)
    assert not boxed


def test_head_on_turns_counter_clockwise_to_the_cone_edge_at_the_same_speed():
    # obstacle 4 m ahead, grown radius 1: margin disc 1.3 m, edge at asin(1.3 / 4) + 0.02
    out, boxed = velocity_obstacle([0.0, 3.0, 0.5], [0, 0, 2], [[0.0, 4.0]], radii=1.0)
    heading = 0.5 * math.pi + math.asin(1.3 / 4.0) + P.edge
    np.testing.assert_allclose(out, [3 * math.cos(heading), 3 * math.sin(heading), 0.5])
    assert not boxed


def test_an_obstacle_left_of_the_heading_turns_the_command_clockwise():
    out, _ = velocity_obstacle([0.0, 3.0], [0, 0], [[-0.4, 4.0]], radii=1.0)
    beta = math.atan2(4.0, -0.4)
    heading = beta - math.asin(1.3 / math.hypot(0.4, 4.0)) - P.edge
    np.testing.assert_allclose(out, [3 * math.cos(heading), 3 * math.sin(heading)])


def test_only_obstacles_within_the_stopping_distance_block():
    s = 3.0
    d_stop = _reach(s)  # 3 * 0.4 + 9 / 4 = 3.45 m
    assert d_stop == pytest.approx(3.45)
    surface = 1.0 + P.margin  # the disc the velocity obstacle keeps clear of
    far, _ = velocity_obstacle([0, s], [0, 0], [[0, surface + d_stop + 1e-6]], radii=1.0)
    near, _ = velocity_obstacle([0, s], [0, 0], [[0, surface + d_stop - 1e-6]], radii=1.0)
    np.testing.assert_array_equal(far, [0, s])
    assert near[0] < 0  # turned
    assert np.linalg.norm(near) == pytest.approx(s)


def test_a_turn_into_a_second_obstacle_is_refused():
    # the counter-clockwise edge of the first obstacle runs into the second: clockwise
    obstacles = [[0.0, 4.0], [-2.2, 3.5]]
    out, _ = velocity_obstacle([0.0, 3.0], [0, 0], obstacles, radii=1.0)
    assert out[0] > 0
    assert not _ref_blocked(math.atan2(out[1], out[0]), (0, 0), obstacles, [1.0, 1.0], _reach(3))


def test_boxed_in_the_command_is_left_to_the_barrier():
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([2.2 * np.cos(ang), 2.2 * np.sin(ang)])
    v, boxed = velocity_obstacle([0.0, 3.0], [0, 0], ring, radii=0.7)
    assert boxed
    np.testing.assert_array_equal(v, [0.0, 3.0])
    # the barrier then brakes it: closing at most what the gap allows
    out = safety_filter([0.0, 3.0], [0, 0], [0, 0], ring, radii=0.7)
    gap = 2.2 - 0.7 - P.barrier_margin
    allowed = min(P.gap_gain * gap, math.sqrt(2 * P.barrier_accel * gap))
    closing = (out[None, :] * ring / 2.2).sum(axis=1)
    assert closing.max() <= allowed + 1e-9


def test_padding_and_obstacles_holding_the_uav_in_their_margin_are_ignored():
    v = [0.0, 3.0]
    out, _ = velocity_obstacle(v, [0, 0], [[0.0, 4.0]], radii=1.0, mask=[False])
    np.testing.assert_array_equal(out, v)
    inside, _ = velocity_obstacle(v, [0, 0], [[0.0, 1.2]], radii=1.0)  # 1.2 m < 1.3 m disc
    np.testing.assert_array_equal(inside, v)


def test_barrier_caps_the_closing_speed_by_gap_and_lag():
    # gap 2 - 1 - 0.05 = 0.95 m; closing now 1 m/s: expected gap 0.95 - 0.4 = 0.55 m
    out = braking_barrier([0.5, 3.0, 0.2], [0, 0, 1], [0.0, 1.0, 0.0], [[0, 2.0]], radii=1.0)
    g = 0.95 - 0.4
    allowed = min(P.gap_gain * g, math.sqrt(2 * P.barrier_accel * g))
    np.testing.assert_allclose(out, [0.5, allowed, 0.2])
    free = braking_barrier([0.5, 0.1], [0, 0], [0, 0], [[0, 2.0]], radii=1.0)
    np.testing.assert_array_equal(free, [0.5, 0.1])


def test_barrier_pushes_out_inside_its_margin():
    # gap 1.02 - 1 - 0.05 = -0.03 m: speed away push_gain * 0.03
    out = braking_barrier([0.0, 0.0], [0, 0], [0, 0], [[0, 1.02]], radii=1.0)
    np.testing.assert_allclose(out, [0.0, -P.push_gain * 0.03])
    centre = braking_barrier([0.0, 0.0], [2, 2], [0, 0], [[2.0, 2.0]], radii=1.0)
    np.testing.assert_allclose(centre, [P.push_gain * 1.05, 0.0])  # +x on the centre


def test_barrier_ignores_obstacles_beyond_watch():
    out = braking_barrier(
        [0.0, 3.0], [0, 0], [0, 0], [[0, 1 + P.barrier_margin + P.watch]], radii=1
    )
    np.testing.assert_array_equal(out, [0.0, 3.0])


def _ref_blocked(phi, r, obstacles, radii, reach, margin=P.margin):
    """Whether the ray from r along phi enters a margin disc within reach (written from the
    rule: the nearest point of the ray's intersection with the circle)."""
    ux, uy = math.cos(phi), math.sin(phi)
    for (ox, oy), rad in zip(obstacles, radii, strict=True):
        px, py = ox - r[0], oy - r[1]
        rm = rad + margin
        d2 = px * px + py * py
        if d2 <= rm * rm:
            continue
        along = px * ux + py * uy
        perp2 = d2 - along * along
        if along <= 0 or perp2 >= rm * rm:
            continue
        if along - math.sqrt(rm * rm - perp2) < reach:
            return True
    return False


def _ref_velocity_obstacle(v, r, obstacles, radii, p=P):
    s = math.hypot(v[0], v[1])
    theta = math.atan2(v[1], v[0])
    reach = _reach(s, p)
    if s <= p.speed_eps or not _ref_blocked(theta, r, obstacles, radii, reach):
        return v, False
    best = None
    for (ox, oy), rad in zip(obstacles, radii, strict=True):
        d = math.hypot(ox - r[0], oy - r[1])
        rm = rad + p.margin
        if d <= rm or d - rm >= reach:
            continue
        beta = math.atan2(oy - r[1], ox - r[0])
        for side in (1, -1):
            phi = beta + side * (math.asin(rm / d) + p.edge)
            turn = math.remainder(phi - theta, 2 * math.pi)
            key = (abs(turn), turn < 0)
            free = not _ref_blocked(phi, r, obstacles, radii, reach)
            if free and (best is None or key < best[0]):
                best = (key, phi)
    if best is None:
        return v, True
    return (s * math.cos(best[1]), s * math.sin(best[1])), False


def test_velocity_obstacle_matches_an_independent_implementation_on_random_states():
    rng = np.random.default_rng(14)
    n, m = 400, 6
    r = rng.uniform(-1, 1, (n, 2))
    obstacles = rng.uniform(-6, 6, (n, m, 2))
    radii = rng.uniform(0.3, 1.5, (n, m))
    v = rng.normal(0, 2.0, (n, 2))
    v[:20] = v[:20] * 1e-9  # still commands
    out, boxed = velocity_obstacle(v, r, obstacles, radii=radii)
    turned = 0
    for i in range(n):
        ref, ref_boxed = _ref_velocity_obstacle(tuple(v[i]), r[i], obstacles[i], radii[i])
        np.testing.assert_allclose(out[i], ref, rtol=0, atol=1e-12)
        assert boxed[i] == ref_boxed
        turned += not np.array_equal(out[i], v[i])
    assert turned > 50  # the states exercise the turn


def test_batched_equals_singles_and_inputs_are_not_modified():
    rng = np.random.default_rng(3)
    r = rng.uniform(-1, 1, (5, 3))
    rd = rng.normal(size=(5, 3))
    o = rng.uniform(-4, 4, (5, 4, 2))
    v = rng.normal(0, 2, (5, 3))
    keep = v.copy()
    out = safety_filter(v, r, rd, o, radii=0.8)
    np.testing.assert_array_equal(v, keep)
    for i in range(5):
        np.testing.assert_array_equal(out[i], safety_filter(v[i], r[i], rd[i], o[i], radii=0.8))


def test_bad_input():
    with pytest.raises(ValueError, match="v \\(velocity command\\)"):
        velocity_obstacle([np.nan, 0], [0, 0], [[1, 1]])
    with pytest.raises(ValueError, match="obstacles"):
        velocity_obstacle([0, 1], [0, 0], [1, 1])
    with pytest.raises(ValueError, match="radii"):
        velocity_obstacle([0, 1], [0, 0], [[1, 1]], radii=-1.0)
    with pytest.raises(ValueError, match="r_dot"):
        braking_barrier([0, 1], [0, 0], [np.inf, 0], [[1, 1]])
    with pytest.raises(TypeError, match="SafetyParams"):
        velocity_obstacle([0, 1], [0, 0], [[1, 1]], params={"margin": 1})
    with pytest.raises(ValueError, match="SafetyParams.brake_accel"):
        SafetyParams(brake_accel=0.0)
    with pytest.raises(ValueError, match="SafetyParams.edge"):
        SafetyParams(edge=2.0)
    with pytest.raises(TypeError, match="SafetyParams.passes"):
        SafetyParams(passes=1.5)
