"""Push-apart keeps targets out of obstacles and landed UAVs, also when wedged between two."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from world_helpers import UAV_RADIUS

from iarc_gym.rules import get_rules
from iarc_gym.sim import TargetMode, World

EXACT = 1e-6  # m: a target never overlaps a body that does not yield to it
TOL = 0.01  # m: targets push each other half-way, so small overlaps between them remain


def overlaps(w):
    """(target-obstacle, target-target) largest overlap of each world, m."""
    s, r = w.state, w.rules
    tp, op, ip = s.target_pos, s.obstacle_pos, s.target_in_play
    n = tp.shape[1]
    d = np.linalg.norm(tp[:, :, None] - op[:, None], axis=-1)
    to = np.where(ip[:, :, None], r.target_radius + r.obstacle_radius - d, -1.0).max(axis=(1, 2))
    dtt = np.linalg.norm(tp[:, :, None] - tp[:, None], axis=-1) + np.eye(n) * 1e9
    both = ip[:, :, None] & ip[:, None]
    tt = np.where(both, 2 * r.target_radius - dtt, -1.0).max(axis=(1, 2))
    return to, tt


def reversing_target_beside_stopped_obstacle(uav=False):
    """A target spinning in place against stopped obstacle 0, with a second body closing
    on it from the other side: obstacle 1 driving toward it, or (``uav``) a landed UAV
    standing there and obstacle 0 pressing from behind."""
    r = get_rules().replace(
        n_targets=1, success_herded=1, n_obstacles=1 if uav else 2, max_faults=10**6
    )
    w = World(1, 1 if uav else 0, r, uav_radius=UAV_RADIUS)
    w.reset(raw=np.zeros((1, 1 + r.n_obstacles), np.uint64))
    s = w.state
    reach = r.target_radius + r.obstacle_radius
    s.obstacle_pos[0, 0] = (0.0, 0.0)
    s.obstacle_heading[0, 0] = 0.0
    s.obstacle_stopped[0, 0] = not uav
    w.place_target(0, 0, reach, 0.0, heading=0.3)
    s.target_mode[0, 0] = TargetMode.REVERSE
    s.target_maneuver_left[0, 0] = 2.0
    s.target_turn_rate[0, 0] = -r.reverse_angle / r.reverse_duration
    if uav:
        s.uav_pos[0, 0] = (2 * reach + UAV_RADIUS - r.obstacle_radius + 0.002, 0.03, 0.0)
    else:
        s.obstacle_pos[0, 1] = (2 * reach + 0.02, 0.03)
        s.obstacle_heading[0, 1] = math.pi
    return w


def test_reversing_target_squeezed_by_an_obstacle_against_a_stopped_one():
    # Before the fix the target was pushed out of obstacle 1 straight into obstacle 0 and
    # left there: 1.1 cm of overlap after the first step, for the whole reversal.
    w = reversing_target_beside_stopped_obstacle()
    p0 = w.state.target_pos[0, 0].copy()
    for _ in range(10):
        w.step(0.1)
        to, _ = overlaps(w)
        assert to[0] <= EXACT
        assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    # squeezed out sideways, by about the width of the wedge, not thrown away
    assert 0.01 < np.linalg.norm(w.state.target_pos[0, 0] - p0) < 0.1


def test_target_wedged_between_an_obstacle_and_a_landed_uav():
    w = reversing_target_beside_stopped_obstacle(uav=True)
    r = w.rules
    reach_u = r.target_radius + UAV_RADIUS
    for _ in range(10):
        w.step(0.1)
        to, _ = overlaps(w)
        assert to[0] <= EXACT
        d = np.linalg.norm(w.state.target_pos[0, 0] - w.state.uav_pos[0, 0, :2])
        assert d >= reach_u - EXACT


def dense_cluster(seed, n_worlds=8):
    """Worlds whose targets and obstacles start packed, without overlap, in a 2.4 m square;
    half the obstacles stopped, a third of the targets reversing."""
    r = get_rules()
    w = World(n_worlds, 0, r)
    w.reset(rngs=[np.random.default_rng(seed + b) for b in range(n_worlds)])
    s = w.state
    rng = np.random.default_rng(seed)
    rt, ro, n, m = r.target_radius, r.obstacle_radius, r.n_targets, r.n_obstacles
    for b in range(n_worlds):
        pts, rad = [], []
        for rr in [ro] * m + [rt] * n:
            for _ in range(500):
                q = rng.uniform(-1.2, 1.2, 2)
                if all(np.hypot(*(q - c)) >= rr + cr for c, cr in zip(pts, rad, strict=True)):
                    break
            pts.append(q)
            rad.append(rr)
        s.obstacle_pos[b] = pts[:m]
        s.obstacle_heading[b] = rng.uniform(-np.pi, np.pi, m)
        s.obstacle_stopped[b] = rng.random(m) < 0.5
        for j in range(n):
            w.place_target(b, j, *pts[m + j], heading=rng.uniform(-np.pi, np.pi))
    rev = rng.random((n_worlds, n)) < 0.3
    s.target_mode[rev] = TargetMode.REVERSE
    s.target_maneuver_left[rev] = r.reverse_duration
    s.target_turn_rate[rev] = -r.reverse_angle / r.reverse_duration
    return w


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1))
def test_packed_bodies_never_end_a_step_overlapping_an_obstacle(seed):
    # (targets pushed as a chain by an obstacle may stay overlapping each other by more
    # than TOL in such packs: half-way pushes need more than contact_iterations passes)
    w = dense_cluster(seed)
    for _ in range(20):
        w.step(0.1)
        to, _ = overlaps(w)
        assert to.max() <= EXACT


def test_long_crowded_runs_keep_bodies_apart():
    # 8 obstacles on a 2 m circle through the targets' area, a UAV landed on their path
    r = get_rules().replace(
        n_obstacles=8, obstacle_circle_radius=2.0, time_limit=150.0, max_faults=10**6
    )
    w = World(12, 1, r, uav_radius=UAV_RADIUS)
    w.reset(rngs=[np.random.default_rng(100 + b) for b in range(12)])
    w.state.uav_pos[:, 0] = (0.0, -2.0, 0.0)
    worst_to = worst_tt = -1.0
    while not w.done.all():
        w.step(0.1)
        to, tt = overlaps(w)
        worst_to = max(worst_to, to.max())
        worst_tt = max(worst_tt, tt.max())
    assert -1e-9 <= worst_to <= EXACT  # contacts happened, none left an overlap
    assert worst_tt < TOL
