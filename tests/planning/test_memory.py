"""The camera's target memory follows the firmware model (docs/rules.md, "Ground robots")."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.planning.memory import MemoryParams, TargetMemory
from iarc_gym.rules import get_rules
from iarc_gym.sim import TargetMode

RULES = get_rules("firmware")
HIGH = np.array([[5.0, 5.0, 2.5]])  # a UAV far off and high: no events of its own


def _seen(mem, t, pos, head, uav=HIGH, target=None):
    pos = np.asarray(pos, float).reshape(1, 1, 2)
    head = np.asarray(head, float).reshape(1, 1, 2)
    one = np.ones((1, 1), bool)
    return mem.update(np.array([t]), uav, pos, head, play=one, seen=one, target=target)


def _unseen(mem, t, uav=HIGH, target=None):
    z = np.zeros((1, 1, 2))
    return mem.update(
        np.array([t]),
        uav,
        z,
        z,
        play=np.ones((1, 1), bool),
        seen=np.zeros((1, 1), bool),
        target=target,
    )


def test_an_unseen_target_drives_on_at_target_speed():
    mem = TargetMemory(RULES, 0.3)
    _seen(mem, 2.0, [1.0, 1.0], [1.0, 0.0])
    pos, head, known, mode = _unseen(mem, 7.0)
    np.testing.assert_allclose(pos[0, 0], [1.0 + 5.0 * RULES.target_speed, 1.0])
    assert known[0, 0] and mode[0, 0] == TargetMode.FORWARD


def test_every_belief_reverses_on_the_shared_clock_and_stands_while_it_turns():
    mem = TargetMemory(RULES, 0.3)
    _seen(mem, RULES.reverse_period - 0.1, [0.0, 0.0], [0.0, 1.0])
    pos0, *_ = _unseen(mem, RULES.reverse_period)
    pos, head, _, mode = _unseen(mem, RULES.reverse_period + 1.0)
    np.testing.assert_allclose(head[0, 0], [0.0, -1.0])
    assert mode[0, 0] == TargetMode.REVERSE
    np.testing.assert_allclose(pos[0, 0], pos0[0, 0])  # in place while reversing
    # the tracker's old heading is not trusted until the turn has settled
    _, head, *_ = _seen(mem, RULES.reverse_period + 1.1, pos[0, 0], [0.0, 1.0])
    np.testing.assert_allclose(head[0, 0], [0.0, -1.0])
    late = RULES.reverse_period + RULES.reverse_duration + MemoryParams().settle + 0.1
    _, head, *_ = _seen(mem, late, pos[0, 0], [1.0, 0.0])
    np.testing.assert_allclose(head[0, 0], [1.0, 0.0])


def test_a_top_touch_turns_the_belief_clockwise_once_per_contact():
    mem = TargetMemory(RULES, 0.3)
    _seen(mem, 3.0, [0.0, 0.0], [0.0, 1.0])
    on_plate = np.array([[0.05, 0.0, RULES.target_height + 0.01]])
    _, head, _, mode = _unseen(mem, 3.1, uav=on_plate, target=np.array([0]))
    a = np.pi / 2 - RULES.touch_angle
    np.testing.assert_allclose(head[0, 0], [np.cos(a), np.sin(a)], atol=1e-12)
    assert mode[0, 0] == TargetMode.TOUCH
    # still on the plate after the spin: the same contact, no second touch
    _, head2, *_ = _unseen(
        mem, 3.1 + RULES.touch_duration + 0.1, uav=on_plate, target=np.array([0])
    )
    np.testing.assert_allclose(head2[0, 0], head[0, 0])
    # a UAV above the touch band touches nothing
    mem2 = TargetMemory(RULES, 0.3)
    _seen(mem2, 3.0, [0.0, 0.0], [0.0, 1.0])
    above = np.array([[0.0, 0.0, RULES.target_height + RULES.touch_tolerance + 0.05]])
    _, head3, *_ = _unseen(mem2, 3.1, uav=above, target=np.array([0]))
    np.testing.assert_allclose(head3[0, 0], [0.0, 1.0])


def test_a_landed_uav_ahead_of_its_target_reverses_it():
    mem = TargetMemory(RULES, 0.3)
    _seen(mem, 3.0, [0.0, 0.0], [0.0, 1.0])
    landed_ahead = np.array([[0.0, 0.45, 0.0]])
    _, head, _, mode = _unseen(mem, 3.1, uav=landed_ahead, target=np.array([0]))
    np.testing.assert_allclose(head[0, 0], [0.0, -1.0])
    assert mode[0, 0] == TargetMode.TOUCH  # turning in place


def test_a_new_episode_forgets():
    mem = TargetMemory(RULES, 0.3)
    _seen(mem, 30.0, [0.0, 0.0], [0.0, 1.0])
    pos, head, known, _ = mem.update(
        np.array([0.2]),
        HIGH,
        np.full((1, 1, 2), 3.0),
        np.zeros((1, 1, 2)),
        play=np.ones((1, 1), bool),
        seen=np.zeros((1, 1), bool),
    )
    assert not known[0, 0]  # the clock went back: the old heading is forgotten
    np.testing.assert_allclose(pos[0, 0], [3.0, 3.0])  # the tracker's position instead


@pytest.mark.parametrize("n", [1, 4])
def test_the_beliefs_stay_in_the_arena(n):
    mem = TargetMemory(RULES, 0.3)
    one = np.ones((n, 1), bool)
    mem.update(
        np.full(n, 1.0),
        np.tile(HIGH, (n, 1)),
        np.full((n, 1, 2), 9.9),
        np.tile([[[1.0, 0.0]]], (n, 1, 1)),
        play=one,
        seen=one,
    )
    pos, *_ = mem.update(
        np.full(n, 15.0),
        np.tile(HIGH, (n, 1)),
        np.zeros((n, 1, 2)),
        np.zeros((n, 1, 2)),
        play=one,
        seen=~one,
    )
    assert (np.abs(pos) <= RULES.half_size).all()


def _step(mem, t, tracks, uav=HIGH, target=None):
    """One update with two tracker slots; ``tracks`` {slot: (pos, head, seen)}."""
    pos, head = np.zeros((1, 2, 2)), np.zeros((1, 2, 2))
    play, seen = np.zeros((1, 2), bool), np.zeros((1, 2), bool)
    for j, (p, h, s) in tracks.items():
        pos[0, j], head[0, j], play[0, j], seen[0, j] = p, h, True, s
    return mem.update(np.array([t]), uav, pos, head, play=play, seen=seen, target=target)


def test_a_target_whose_track_ended_is_remembered_and_its_next_track_takes_it_over():
    mem = TargetMemory(RULES, 0.3)
    _step(mem, 2.0, {0: ([1.0, 1.0], [1.0, 0.0], True)})
    _step(mem, 3.0, {})  # the tracker dropped it
    assert mem.alive[0, 0] and mem.known[0, 0]
    pos, head, known, _ = _step(mem, 8.0, {})
    np.testing.assert_allclose(pos[0, 0], [1.0 + 6.0 * RULES.target_speed, 1.0])
    assert known[0, 0] and mem.age[0, 0] == pytest.approx(6.0)
    # a new track in the other slot near the prediction is the same target, seen again
    near = [1.0 + 6.0 * RULES.target_speed + 0.3, 1.2]
    pos, head, known, _ = _step(mem, 8.1, {1: (near, [0.0, 1.0], True)})
    assert mem.link[0, 1] == 0 and mem.alive.sum() == 1
    assert known[0, 0] and mem.age[0, 0] == 0.0
    np.testing.assert_allclose(pos[0, 0], near)


def test_a_new_track_far_from_every_belief_is_a_new_target():
    mem = TargetMemory(RULES, 0.3)
    _step(mem, 2.0, {0: ([1.0, 1.0], [1.0, 0.0], True)})
    _step(mem, 3.0, {})
    pos, _, known, _ = _step(mem, 3.1, {0: ([-6.0, -6.0], [0.0, 0.0], True)})
    assert mem.alive[0].all() and mem.link[0, 0] == 1
    assert known[0, 0] and not known[0, 1]  # the remembered one, and one of unknown heading
    np.testing.assert_allclose(pos[0, 1], [-6.0, -6.0])


def test_a_remembered_target_not_found_where_the_camera_looks_is_forgotten():
    mem = TargetMemory(RULES, 0.3)
    _step(mem, 2.0, {0: ([1.0, 1.0], [0.0, 1.0], True)})
    _step(mem, 2.1, {})
    over = np.array([[1.0, 1.0 + 0.1 * RULES.target_speed, 2.5]])  # right above it, high
    t = 2.2
    while t < 2.2 + MemoryParams().view_miss_s - 0.15:
        _step(mem, t, {}, uav=over)
        assert mem.alive[0, 0]
        t += 0.1
    for _ in range(3):
        _step(mem, t, {}, uav=over)
        t += 0.1
    assert not mem.alive[0, 0]
    # out of view (far off) it is kept
    mem2 = TargetMemory(RULES, 0.3)
    _step(mem2, 2.0, {0: ([1.0, 1.0], [0.0, 1.0], True)})
    for k in range(30):
        _step(mem2, 2.1 + 0.1 * k, {})
    assert mem2.alive[0, 0]


def test_a_remembered_target_driving_out_of_the_arena_is_forgotten():
    mem = TargetMemory(RULES, 0.3)
    y = RULES.half_size - 0.5
    _step(mem, 2.0, {0: ([0.0, y], [0.0, 1.0], True)})
    _step(mem, 2.1, {})
    assert mem.alive[0, 0]
    _step(mem, 2.1 + 1.0 / RULES.target_speed, {})  # it drove 1 m: over the line
    assert not mem.alive[0, 0] and not mem.known[0, 0]
