"""Invariants of the batched world under random play (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from iarc_gym.envs.mission7a import Mission7Batch
from iarc_gym.rules import preset_names

TOL = 0.01  # m of overlap tolerated between bodies after a step


def overlaps(batch):
    """Largest overlap between any two ground bodies of each world, m."""
    s, r = batch.state, batch.rules
    worst = 0.0
    for b in range(batch.n_worlds):
        p = s.target_pos[b][s.target_in_play[b]]
        if len(p) > 1:
            d = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(len(p)) * 1e9
            worst = max(worst, 2 * r.target_radius - d.min())
        if len(p) and r.n_obstacles:
            d = np.linalg.norm(p[:, None] - s.obstacle_pos[b][None], axis=-1)
            worst = max(worst, r.target_radius + r.obstacle_radius - d.min())
    return worst


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31 - 1),
    preset=st.sampled_from(preset_names()),
    dt=st.sampled_from([0.05, 0.1, 0.2]),
    low_flight=st.booleans(),
)
def test_random_play_keeps_the_world_consistent(seed, preset, dt, low_flight):
    batch = Mission7Batch(3, rules=preset, dt=dt)
    for i in range(3):
        batch.seed(i, seed + i)
    batch.reset()
    rng = np.random.default_rng(seed)
    s = batch.state
    for _ in range(int(60 / dt)):
        a = rng.uniform(-1, 1, (3, 1, 3))
        # steer toward the targets near the floor so that blocks and touches happen
        a[:, 0, :2] = np.clip(-s.uav_pos[:, 0, :2] / 5 + a[:, 0, :2] * 0.5, -1, 1)
        a[:, 0, 2] = -0.5 if low_flight else np.clip(0.5 - s.uav_pos[:, 0, 2], -1, 1)
        batch.set_actions(a[:, 0])
        batch.step()
        for name, arr in s.arrays().items():
            if arr.dtype.kind == "f" and name != "target_exit_time":
                assert np.all(np.isfinite(arr)), name
        assert overlaps(batch) <= TOL
        in_play = s.target_in_play.sum(axis=1)
        np.testing.assert_array_equal(in_play + s.herded[:, 0] + s.lost[:, 0], 10)
        np.testing.assert_array_equal(s.score[:, 0], 2000 * s.herded[:, 0] - 1000 * s.lost[:, 0])
        np.testing.assert_array_equal(s.edge_exits.sum(axis=1), s.herded[:, 0] + s.lost[:, 0])
        assert np.all(s.uav_pos[:, :, 2] >= -1e-12)
        assert np.all((s.target_mode >= 0) & (s.target_mode <= 3))
        if batch.world.done.all():
            break


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), preset=st.sampled_from(preset_names()))
def test_without_a_uav_timers_stay_within_their_periods(seed, preset):
    batch = Mission7Batch(2, rules=preset, dt=0.1)
    batch.seed(0, seed)
    batch.seed(1, seed + 1)
    batch.reset()
    s = batch.state
    s.uav_pos[:, 0] = (0.0, -9.0, 2.5)  # out of the way, below the ceiling
    batch.set_actions(np.zeros((2, 3)))
    for _ in range(400):
        batch.step()
        r = batch.rules
        fwd = s.target_mode == 0
        # checked only while driving straight: a forward target is never overdue
        assert np.all(s.target_reverse_elapsed[fwd] <= r.reverse_period + 1e-9)
        assert np.all(s.target_noise_elapsed[fwd] <= r.noise_period + 1e-9)
        assert np.all(s.target_maneuver_left >= 0)
