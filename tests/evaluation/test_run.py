"""Episodes into rows: paired seeds, the referee's figures, one row per finished episode."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.evaluation.run import ROW_FIELDS, mission7a_episodes
from iarc_gym.rules import get_rules

SHORT = get_rules("firmware").replace(time_limit=40.0)


def test_rows_match_single_env_episodes_with_the_same_seeds():
    rows = mission7a_episodes("greedy_touch", [11, 12, 13], rules=SHORT, batch=2)
    assert [r.seed for r in rows] == [11, 12, 13]
    for r in rows:
        env = gym.make("iarc_gym/Mission7a-v0", rules=SHORT)
        pol = agents.make("greedy_touch", env)
        obs, _ = env.reset(seed=r.seed)
        steps, done = 0, False
        while not done:
            obs, _, te, tr, info = env.step(pol(obs))
            steps += 1
            done = te or tr
        assert (r.herded, r.lost, r.score, r.faults, r.touches, r.steps) == (
            info["herded"],
            info["lost"],
            info["score"],
            info["faults"],
            info["touches"],
            steps,
        )
        assert r.end == ("terminated" if te else "truncated")
        assert r.latency_mean_ms > 0 and r.latency_p99_ms >= r.latency_mean_ms * 0.5


def test_faults_by_kind_and_herded_times_come_from_the_referee():
    class Up:  # climbs through the ceiling at once
        def __call__(self, obs):
            a = np.zeros(obs.shape[:-1] + (3,), np.float32)
            a[..., 2] = 1.0
            return a

    agents.register("test_up", lambda env: Up())
    (r,) = mission7a_episodes("test_up", [5], rules=SHORT, batch=1)
    assert r.faults == 1 and r.faults_ceiling == 1 and r.faults_obstacle == r.faults_arena == 0
    assert r.end == "terminated" and r.time < 5.0
    (h,) = mission7a_episodes("hover", [5], rules=get_rules("thesis"), batch=1)
    times = [float(t) for t in h.herded_times.split(";") if t]
    assert len(times) == h.herded and times == sorted(times)
    assert math.isnan(h.time_to_4) if h.herded < 4 else h.time_to_4 == times[3]


def test_rows_are_handed_over_as_episodes_end():
    seen = []
    rows = mission7a_episodes("hover", [1, 2], rules=SHORT, batch=2, on_row=seen.append)
    assert sorted(seen, key=lambda r: r.seed) == rows
    assert list(rows[0].as_dict()) == ROW_FIELDS


def test_an_unknown_policy_is_named():
    with pytest.raises(ValueError, match="unknown policy"):
        mission7a_episodes("nope", [1], rules=SHORT)


def test_intercept_rows_match_the_single_env():
    from iarc_gym.evaluation.run import INTERCEPT_ROW_FIELDS, intercept_episodes

    rows = intercept_episodes("pfpn", [3, 4], batch=2)
    assert list(rows[0].as_dict()) == INTERCEPT_ROW_FIELDS
    for r in rows:
        env = gym.make("iarc_gym/Intercept-v0", layout="random", target_motion="random")
        pol = agents.make("pfpn", env)
        obs, _ = env.reset(seed=r.seed)
        done, steps = False, 0
        while not done:
            obs, _, te, tr, info = env.step(pol(obs))
            steps += 1
            done = te or tr
        assert (r.success, r.steps, r.path_length) == (
            int(info["is_success"]),
            steps,
            round(info["path_length"], 6),
        )
        assert r.outcome == ("rendezvous" if r.success else r.outcome)
        assert (r.time_to_contact == info["time_to_contact"]) or not math.isfinite(
            info["time_to_contact"]
        )


def test_the_arena_without_a_uav_is_seeded_as_mission7a():
    from gymnasium.utils import seeding

    from iarc_gym.evaluation.run import NO_UAV, no_uav_episodes
    from iarc_gym.rules import get_rules
    from iarc_gym.sim import World

    env = gym.make("iarc_gym/Mission7a-v0")
    env.reset(seed=11)
    w = World(1, 0, get_rules("firmware"), uav_radius=0.3)
    w.reset(rngs=[seeding.np_random(11)[0]])
    np.testing.assert_array_equal(
        w.state.pole_height[0], env.unwrapped.world_state()["pole_height"]
    )
    assert w.state.rng_key[0] == env.unwrapped.world_state()["rng_key"]
    rows = no_uav_episodes([11, 12], batch=2)
    assert [r.policy for r in rows] == [NO_UAV, NO_UAV] and [r.seed for r in rows] == [11, 12]
    for r in rows:
        assert r.touches == 0 and r.faults == 0 and r.herded + r.lost <= 10
        assert r.score == 2000 * r.herded - 1000 * r.lost
    assert rows == no_uav_episodes([11, 12], batch=1)  # the batch does not matter


def test_progress_comes_in_fractions_of_episodes_that_sum_to_the_episodes(monkeypatch):
    from iarc_gym.evaluation import run

    monkeypatch.setattr(run, "PROGRESS_INTERVAL", 0.0)  # credit at every step
    got = []
    mission7a_episodes("hover", [1, 2, 3], rules=SHORT, batch=2, progress=got.append)
    assert math.isclose(sum(got), 3.0, rel_tol=0, abs_tol=1e-9)
    assert all(g > 0 for g in got) and sum(0 < g < 1 for g in got) > 100  # as the worlds fly
    assert max(np.cumsum(got)[:-1]) < 3.0  # whole only once every episode has ended
    fewer = []
    run.no_uav_episodes([1, 2], rules=SHORT, progress=fewer.append)
    assert math.isclose(sum(fewer), 2.0, abs_tol=1e-9) and sum(0 < g < 1 for g in fewer) > 100
