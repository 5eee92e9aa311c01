"""The referee: exits, score, faults, the end of a run (docs/rules.md, "Scoring and exits")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from world_helpers import make_world, place_target, quiet_rules, run

from iarc_gym.sim import Edge, Fault


@pytest.mark.parametrize(
    "x, y, heading, edge",
    [
        (0.0, 9.9, math.pi / 2, Edge.NORTH),
        (0.0, -9.9, -math.pi / 2, Edge.SOUTH),
        (9.9, 0.0, 0.0, Edge.EAST),
        (-9.9, 0.0, math.pi, Edge.WEST),
    ],
)
def test_exits_and_score(x, y, heading, edge):
    w = make_world(n_uavs=1, **quiet_rules(n_targets=2))
    w.state.uav_pos[0, 0] = (0.0, -5.0, 1.0)
    place_target(w, 0, x, y, heading)
    place_target(w, 1, 0.0, 0.0, 0.0)
    run(w, 1.0, dt=0.1)
    s = w.state
    assert not s.target_in_play[0, 0] and s.target_in_play[0, 1]
    assert s.target_exit_edge[0, 0] == edge
    green = edge == Edge.NORTH
    assert s.herded[0, 0] == int(green) and s.lost[0, 0] == int(not green)
    assert s.score[0, 0] == (2000.0 if green else -1000.0)
    assert s.edge_exits[0, edge] == 1
    # removed for the rest of the run: position frozen, never scored again
    p = s.target_pos[0, 0].copy()
    run(w, 1.0, dt=0.1)
    np.testing.assert_array_equal(s.target_pos[0, 0], p)
    assert s.score[0, 0] == (2000.0 if green else -1000.0)


def test_exit_happens_when_the_centre_crosses_the_edge_line():
    w = make_world(**quiet_rules())
    place_target(w, 0, 0.0, 10.0 - 0.033 * 5 - 1e-6, math.pi / 2)
    run(w, 0.5, dt=0.1)
    assert w.state.target_in_play[0, 0]
    w.step(0.1)
    assert not w.state.target_in_play[0, 0]


def test_exit_margin_is_a_rule():
    w = make_world(**quiet_rules(exit_margin=0.5))
    place_target(w, 0, 0.0, 9.95, math.pi / 2)
    run(w, 1.0, dt=0.1)  # centre at 10.28: beyond the edge but within the margin
    assert w.state.target_in_play[0, 0]
    run(w, 1.0, dt=0.1)  # 10.61
    assert not w.state.target_in_play[0, 0]


def test_run_terminates_when_no_target_is_in_play():
    w = make_world(**quiet_rules())
    place_target(w, 0, 0.0, 9.95, math.pi / 2)
    w.step(0.1)
    w.step(0.1)
    assert w.state.terminated[0] and not w.state.truncated[0]
    t = w.state.time[0]
    w.step(0.1)  # an ended world is not stepped
    assert w.state.time[0] == t


def test_truncated_at_600s():
    w = make_world(n_uavs=1, n_targets=1, n_obstacles=0)
    w.state.uav_pos[0, 0] = (-8.0, -8.0, 1.0)
    place_target(w, 0, 0.0, 0.0, 0.0)
    while not (w.state.terminated[0] or w.state.truncated[0]):
        # keep the target inside by putting it back at the centre
        if abs(w.state.target_pos[0, 0]).max() > 8:
            place_target(w, 0, 0.0, 0.0, w.state.target_heading[0, 0])
        w.step(0.5)
    assert w.state.truncated[0] and not w.state.terminated[0]
    assert w.state.time[0] == pytest.approx(600.0)


def test_ceiling_fault_ends_the_run():
    w = make_world(n_uavs=1)
    w.state.uav_pos[0, 0] = (0.0, -5.0, 2.99)
    w.step(0.1)
    assert w.state.uav_faults[0, 0] == 0
    w.state.uav_pos[0, 0, 2] = 3.01
    w.step(0.1)
    assert w.state.uav_faults[0, 0] == 1
    assert w.state.uav_fault_flags[0, 0] & Fault.CEILING
    assert w.state.terminated[0]


def test_pole_contact_is_a_fault_and_flying_over_the_pole_is_not():
    for dz, fault in ((-0.01, True), (0.01, False)):
        w = make_world(n_uavs=1)
        pole = w.state.pole_height[0, 0]
        p = w.state.obstacle_pos[0, 0]
        w.state.uav_pos[0, 0] = (p[0] + 0.4, p[1], pole + dz)
        w.step(0.1)
        assert bool(w.state.uav_fault_flags[0, 0] & Fault.OBSTACLE) == fault
        assert w.state.terminated[0] == fault


def test_max_faults_allows_several_contacts_counted_once_each():
    w = make_world(n_uavs=1, max_faults=3)
    p = w.state.obstacle_pos[0, 0]
    for i in range(3):
        w.state.uav_pos[0, 0] = (*w.state.obstacle_pos[0, 0], 0.02)
        w.step(0.1)
        w.step(0.1)  # still in contact: not counted again
        assert w.state.uav_faults[0, 0] == i + 1
        assert w.state.terminated[0] == (i == 2)
        w.state.uav_pos[0, 0] = (0.0, -8.0, 2.5)
        if i < 2:
            w.step(0.1)
    assert p.shape == (2,)


def test_leaving_the_arena_is_a_fault_after_the_allowed_time():
    w = make_world(n_uavs=1)
    w.state.uav_pos[0, 0] = (10.5, 0.0, 1.0)
    w.step(0.1)
    assert w.state.uav_fault_flags[0, 0] & Fault.OUT_OF_ARENA and w.state.terminated[0]
    w = make_world(n_uavs=1, outside_time_allowed=5.0)
    w.state.uav_pos[0, 0] = (10.5, 0.0, 1.0)
    run(w, 5.0, dt=0.1)
    assert w.state.uav_faults[0, 0] == 0
    run(w, 0.2, dt=0.1)
    assert w.state.uav_faults[0, 0] == 1


def test_uav_uav_collision_faults_both():
    w = make_world(n_uavs=2, max_faults=5)
    w.state.uav_pos[0, 0] = (-3.0, -8.0, 1.0)
    w.state.uav_pos[0, 1] = (-2.7, -8.0, 1.1)
    w.step(0.1)
    assert np.all(w.state.uav_fault_flags[0] == Fault.UAV_COLLISION)
    w.state.uav_pos[0, 1] = (-2.7, -8.0, 1.5)  # 0.5 m above: clear
    w.step(0.1)
    assert np.all(w.state.uav_faults[0] == 1)


def test_uavs_start_on_the_floor_opposite_their_green_line():
    w = make_world(n_uavs=2)
    np.testing.assert_allclose(w.state.uav_pos[0, 0], (0.0, -9.0, 0.0))
    np.testing.assert_allclose(w.state.uav_pos[0, 1], (0.0, 9.0, 0.0))


def test_two_sides_score_their_own_green_lines():
    w = make_world(n_uavs=2, **quiet_rules(n_targets=3))
    w.state.uav_pos[0, :, 2] = 2.0
    w.state.uav_pos[0, 0, :2] = (-5.0, 0.0)
    w.state.uav_pos[0, 1, :2] = (5.0, 0.0)
    place_target(w, 0, 0.0, 9.95, math.pi / 2)
    place_target(w, 1, 0.0, -9.95, -math.pi / 2)
    place_target(w, 2, 0.0, 0.0, 0.0)
    run(w, 0.5, dt=0.1)
    np.testing.assert_array_equal(w.state.herded[0], [1, 1])
    np.testing.assert_array_equal(w.state.lost[0], [1, 1])
    np.testing.assert_array_equal(w.state.score[0], [1000.0, 1000.0])


def test_no_uav_runs_have_one_scoring_side():
    w = make_world(n_uavs=0)
    assert w.state.score.shape == (1, 1)
    run(w, 30.0, dt=0.1)
    assert np.all(np.isfinite(w.state.target_pos))


def _left_world(ends_match=False):
    """Two UAVs, three quiet targets; UAV 1 faults above the ceiling at the first step."""
    w = make_world(n_uavs=2, **quiet_rules(n_targets=3), fault_ends_match=ends_match)
    w.state.uav_pos[0, 0] = (-5.0, -5.0, 2.0)
    w.state.uav_pos[0, 1] = (5.0, 5.0, 3.5)
    place_target(w, 0, 0.0, 0.0, 0.0)
    place_target(w, 1, 3.0, 0.0, 0.0)
    place_target(w, 2, -3.0, 0.0, 0.0)
    w.step(0.1)
    assert w.state.uav_fault_flags[0, 1] == Fault.CEILING
    return w


def test_a_fault_that_ends_the_match_ends_it_for_both():
    w = _left_world(ends_match=True)
    assert w.state.terminated[0]


def test_a_uav_that_left_takes_no_part_and_its_side_scores_nothing_more():
    w = _left_world()
    s = w.state
    assert not s.terminated[0] and s.uav_faults[0, 0] == 0
    # on the floor in a target's path, under the other UAV, above the ceiling again:
    # no block, no collision, no new fault
    s.uav_pos[0, 1] = (0.6, 0.0, 0.0)
    s.uav_pos[0, 0] = (0.6, 0.0, 0.25)
    run(w, 1.0, dt=0.1)
    assert s.uav_blocks[0, 1] == 0 and s.target_mode[0, 0] == 0  # drives on (FORWARD)
    assert s.uav_faults[0, 1] == 1 and s.uav_fault_flags[0, 0] == 0
    assert s.target_pos[0, 0, 0] > 0.25  # through where the body stands
    s.uav_pos[0, 0] = (-5.0, -5.0, 2.0)
    # a target out through the left UAV's green line scores for the other side only
    place_target(w, 1, 0.0, -9.95, -math.pi / 2)
    run(w, 0.5, dt=0.1)
    assert s.edge_exits[0, Edge.SOUTH] == 1
    np.testing.assert_array_equal(s.score[0], [-1000.0, 0.0])
    np.testing.assert_array_equal(s.herded[0], [0, 0])
    np.testing.assert_array_equal(s.lost[0], [1, 0])
    # the match ends once the other UAV leaves too
    s.uav_pos[0, 0, 2] = 3.5
    w.step(0.1)
    assert s.terminated[0] and s.uav_faults[0].tolist() == [1, 1]


def test_a_uav_that_has_not_left_blocks_the_same_target():
    """The control of the test above: the same body, not faulted, blocks."""
    w = make_world(n_uavs=2, **quiet_rules(n_targets=3))
    s = w.state
    s.uav_pos[0, 0] = (-5.0, -5.0, 2.0)
    s.uav_pos[0, 1] = (0.6, 0.0, 0.0)
    place_target(w, 0, 0.0, 0.0, 0.0)
    place_target(w, 1, 3.0, 0.0, 0.0)
    place_target(w, 2, -3.0, 0.0, 0.0)
    run(w, 1.0, dt=0.1)
    assert s.uav_blocks[0, 1] == 1 and s.target_pos[0, 0, 0] < 0.25
