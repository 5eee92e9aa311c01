"""Contacts: bumpers, push-apart, top touches, blocks (docs/rules.md, "UAV interactions";
thesis chapter 4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from world_helpers import UAV_RADIUS, angle_diff, make_world, place_target, quiet_rules, run

from iarc_gym.sim import TargetMode


def put_uav(w, x, y, z, k=0, b=0):
    w.state.uav_pos[b, k] = (x, y, z)


def test_top_touch_spins_45_degrees_clockwise_in_614ms():
    w = make_world(n_uavs=1, **quiet_rules())
    place_target(w, 0, 0.0, 0.0, 1.0)
    put_uav(w, 0.0, 0.0, w.rules.target_height)
    dt = 0.002
    w.step(dt)
    assert w.state.target_mode[0, 0] == TargetMode.TOUCH
    assert w.state.uav_touches[0, 0] == 1
    h_start = 1.0
    t_touch = float(w.state.time[0])
    p_touch = w.state.target_pos[0, 0].copy()
    put_uav(w, 0.0, 0.0, 2.0)  # rise
    while w.state.target_mode[0, 0] == TargetMode.TOUCH:
        w.step(dt)
    duration = float(w.state.time[0]) - t_touch
    assert duration == pytest.approx(0.614, abs=dt + 1e-9)
    # the spin ends exactly 45 degrees clockwise of the heading at the touch
    w2 = make_world(n_uavs=1, **quiet_rules())
    place_target(w2, 0, 0.0, 0.0, h_start)
    put_uav(w2, 0.0, 0.0, w2.rules.target_height)
    w2.step(0.1)
    put_uav(w2, 0.0, 0.0, 2.0)
    run(w2, 0.614, dt=0.001)
    assert abs(angle_diff(w2.state.target_heading[0, 0], h_start - math.pi / 4)) < 1e-6
    np.testing.assert_allclose(w.state.target_pos[0, 0], p_touch, atol=0.33 * dt * 2)


def test_one_turn_per_touch_until_the_uav_rises():
    w = make_world(n_uavs=1, **quiet_rules())
    place_target(w, 0, 0.0, 0.0, 1.0)
    h = w.rules.target_height
    put_uav(w, 0.0, 0.0, h)
    run(w, 0.5, dt=0.1)  # staying on the plate while the target spins in place
    assert w.state.uav_touches[0, 0] == 1
    put_uav(w, *w.state.target_pos[0, 0], 1.0)
    w.step(0.1)
    put_uav(w, *w.state.target_pos[0, 0], h + 0.02)
    w.step(0.1)
    assert w.state.uav_touches[0, 0] == 2
    assert w.state.target_mode[0, 0] == TargetMode.TOUCH


def test_hovering_above_the_plate_is_not_a_touch():
    w = make_world(n_uavs=1, **quiet_rules())
    place_target(w, 0, 0.0, 0.0, 1.0)
    put_uav(w, 0.0, 0.0, w.rules.target_height + w.rules.touch_tolerance + 0.05)
    w.step(0.1)
    assert w.state.uav_touches[0, 0] == 0
    assert w.state.target_mode[0, 0] == TargetMode.FORWARD


def test_touch_cuts_a_reversal_short():
    w = make_world(n_uavs=1, **quiet_rules())
    place_target(w, 0, 0.0, 0.0, 0.0)
    put_uav(w, 5.0, 5.0, 2.0)
    run(w, 21.0, dt=0.1)  # 1 s into the reversal
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    h_mid = w.state.target_heading[0, 0]
    assert angle_diff(h_mid, 0.0) == pytest.approx(-math.pi / 2.456, abs=1e-9)
    put_uav(w, *w.state.target_pos[0, 0], w.rules.target_height)
    w.step(0.001)
    assert w.state.target_mode[0, 0] == TargetMode.TOUCH
    put_uav(w, 5.0, 5.0, 2.0)
    run(w, 0.614, dt=0.001)
    assert w.state.target_mode[0, 0] == TargetMode.FORWARD
    total = angle_diff(w.state.target_heading[0, 0], 0.0)
    expected = angle_diff(-math.pi / 2.456 - 0.001 * math.pi / 2.456 - math.pi / 4, 0.0)
    assert total == pytest.approx(expected, abs=1e-6)


def test_touch_does_not_reset_the_reversal_timer():
    w = make_world(n_uavs=1, **quiet_rules())
    place_target(w, 0, -2.0, 0.0, 0.0)
    put_uav(w, 5.0, 5.0, 2.0)
    run(w, 10.0, dt=0.1)
    put_uav(w, *w.state.target_pos[0, 0], w.rules.target_height)
    w.step(0.1)
    put_uav(w, 5.0, 5.0, 2.0)
    run(w, 9.9, dt=0.1)  # t = 20.0
    assert w.state.target_mode[0, 0] == TargetMode.FORWARD
    w.step(0.1)
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE


def test_head_on_targets_both_reverse_and_do_not_overlap():
    w = make_world(**quiet_rules(n_targets=2))
    place_target(w, 0, -0.5, 0.0, 0.0)
    place_target(w, 1, 0.5, 0.0, math.pi)
    run(w, 1.4, dt=0.1)
    assert np.all(w.state.target_mode[0] == TargetMode.REVERSE)
    d = np.linalg.norm(w.state.target_pos[0, 0] - w.state.target_pos[0, 1])
    assert d >= 2 * w.rules.target_radius - 1e-9


def test_bump_does_not_reset_the_reversal_timer():
    w = make_world(**quiet_rules(n_targets=2))
    place_target(w, 0, -0.5, 0.0, 0.0)
    place_target(w, 1, 0.5, 0.0, math.pi)
    run(w, 1.4, dt=0.1)
    assert w.state.target_reverse_elapsed[0, 0] == pytest.approx(1.4, abs=1e-9)


def test_rear_contacts_push_apart_without_reversal():
    w = make_world(**quiet_rules(n_targets=2))
    place_target(w, 0, 0.0, 0.0, 0.0)  # facing +x
    place_target(w, 1, -0.30, 0.0, math.pi)  # overlapping, back to back
    w.step(0.1)
    assert np.all(w.state.target_mode[0] == TargetMode.FORWARD)
    d = np.linalg.norm(w.state.target_pos[0, 0] - w.state.target_pos[0, 1])
    assert d >= 2 * w.rules.target_radius - 1e-9


def test_bumper_is_ignored_while_reversing():
    w = make_world(**quiet_rules(n_targets=2))
    place_target(w, 0, 0.0, 0.0, 0.0)
    place_target(w, 1, 3.0, 3.0, 0.0)
    run(w, 20.5, dt=0.1)
    left = w.state.target_maneuver_left[0, 0]
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    # put the other robot right in front of it
    h = w.state.target_heading[0, 0]
    p = w.state.target_pos[0, 0]
    place_target(w, 1, p[0] + 0.34 * math.cos(h), p[1] + 0.34 * math.sin(h), h)
    w.state.target_mode[0, 1] = TargetMode.REVERSE  # keep it from driving away
    w.state.target_maneuver_left[0, 1] = 1.0
    w.state.target_turn_rate[0, 1] = 0.0
    w.step(0.1)
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    assert w.state.target_maneuver_left[0, 0] == pytest.approx(left - 0.1, abs=1e-9)


@pytest.mark.parametrize("mode", [TargetMode.NOISE, TargetMode.TOUCH])
def test_bump_during_noise_or_touch_spin_starts_a_reversal(mode):
    w = make_world(**quiet_rules(n_targets=2))
    place_target(w, 0, 0.0, 0.0, 0.0)
    place_target(w, 1, 0.3405, 0.0, math.pi / 2)  # just touching, in front
    w.state.target_mode[0, 1] = TargetMode.REVERSE
    w.state.target_maneuver_left[0, 1] = 5.0
    w.state.target_mode[0, 0] = mode
    w.state.target_maneuver_left[0, 0] = 0.5
    w.state.target_turn_rate[0, 0] = 0.0
    w.step(0.01)
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    assert w.state.target_maneuver_left[0, 0] == pytest.approx(w.rules.reverse_duration)


def test_target_hitting_an_obstacle_reverses_and_obstacle_stops():
    w = make_world(**quiet_rules(n_obstacles=4))
    # obstacle 0 starts at (5, 0) heading -y (clockwise); put a target in its path
    place_target(w, 0, 5.0, -0.5, math.pi / 2)  # facing the obstacle
    run(w, 0.5, dt=0.1)
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    assert w.state.obstacle_stopped[0, 0]
    d = np.linalg.norm(w.state.target_pos[0, 0] - w.state.obstacle_pos[0, 0])
    assert d >= w.rules.target_radius + w.rules.obstacle_radius - 1e-9
    # once the target has turned and driven away, the obstacle resumes
    run(w, 6.0, dt=0.1)
    assert not w.state.obstacle_stopped[0, 0]


def test_landed_uav_blocks_a_target_and_a_high_uav_does_not():
    for z, blocked in ((0.0, True), (1.0, False)):
        w = make_world(n_uavs=1, **quiet_rules())
        place_target(w, 0, 0.0, 0.0, 0.0)
        put_uav(w, 0.7, 0.0, z)
        run(w, 1.5, dt=0.1)
        assert (w.state.target_mode[0, 0] == TargetMode.REVERSE) == blocked
        assert w.state.uav_blocks[0, 0] == int(blocked)  # counted once: the spin ignores it
        if blocked:
            d = np.linalg.norm(w.state.target_pos[0, 0] - w.state.uav_pos[0, 0, :2])
            assert d >= w.rules.target_radius + UAV_RADIUS - 1e-9


def test_target_hitting_a_landed_uav_from_behind_is_pushed_not_reversed():
    w = make_world(n_uavs=1, **quiet_rules())
    place_target(w, 0, 0.0, 0.0, 0.0)
    put_uav(w, -0.4, 0.0, 0.0)  # behind, overlapping
    w.step(0.1)
    assert w.state.target_mode[0, 0] == TargetMode.FORWARD
    assert w.state.uav_blocks[0, 0] == 0
    d = np.linalg.norm(w.state.target_pos[0, 0] - w.state.uav_pos[0, 0, :2])
    assert d >= w.rules.target_radius + UAV_RADIUS - 1e-9


def test_floor_under_a_uav_is_the_top_plate_while_over_a_target():
    w = make_world(n_uavs=1, **quiet_rules())
    place_target(w, 0, 0.0, 0.0, 0.0)
    put_uav(w, 0.0, 0.0, 0.5)
    w.step(0.1)
    assert w.state.uav_floor[0, 0] == pytest.approx(w.rules.target_height)
    put_uav(w, 3.0, 3.0, 0.5)
    w.step(0.1)
    assert w.state.uav_floor[0, 0] == 0.0
