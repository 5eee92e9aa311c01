"""The look-ahead planner: copies rebuilt from the observation, plans rolled forward."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.multiagent import mission7b_v0
from iarc_gym.planning import LookaheadParams
from iarc_gym.rules import get_rules


def _flown(env, pol, steps, seed=3):
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = env.step(pol(obs))
    return obs


def test_a_copy_rebuilt_from_the_observation_observes_the_same():
    env = gym.make("iarc_gym/Mission7a-v0")
    pol = agents.make("planner_lookahead", env)
    obs = _flown(env, pol, 250)
    batch = pol._rollout_batch(3)
    pol._rebuild(batch, np.stack([obs] * 3))
    copy = batch.observe()
    lay = env.unwrapped.layout
    for name in lay.names:
        if name != "time_left":  # a copy's clock starts at 0; nothing reads it
            np.testing.assert_allclose(
                lay.slice(copy, name), np.stack([lay.slice(obs, name)] * 3), atol=1e-6, err_msg=name
            )
    # the noise the observation does not show is sampled per copy
    assert len(set(batch.state.rng_key.tolist())) == 3


def test_the_copies_follow_the_world_they_were_built_from():
    """Without noise turns (the one thing a copy samples), a copy flown with the same
    commands as the real world stays where the real world is: the clock's reversals, the
    touches and the obstacles all carry over."""
    quiet = dataclasses.replace(get_rules("firmware"), noise_turn_min=0.0, noise_turn_max=0.0)
    env = gym.make("iarc_gym/Mission7a-v0", rules=quiet)
    pol = agents.make("planner_lookahead", env)
    obs = _flown(env, pol, 100)
    batch = pol._rollout_batch(1)
    pol._rebuild(batch, obs[None])
    greedy = agents.make("planner_greedy", env)
    for _ in range(100):
        a = greedy(obs)
        batch.set_actions(a[None])
        batch.step()
        obs, *_ = env.step(a)
    ws = env.unwrapped.world_state()
    np.testing.assert_allclose(batch.state.uav_pos[0, 0], ws["uav_pos"], atol=1e-5)  # float32 obs
    np.testing.assert_allclose(batch.state.target_pos[0], ws["target_pos"], atol=1e-6)
    np.testing.assert_allclose(batch.state.obstacle_pos[0], ws["obstacle_pos"], atol=1e-6)


def test_it_flies_without_faults_and_herds():
    venv = gym.make_vec(
        "iarc_gym/Mission7a-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    pol = agents.make("planner_lookahead", venv, params=LookaheadParams(candidates=3, samples=1))
    obs, _ = venv.reset(seed=[100, 101])  # development seeds
    for _ in range(1200):
        obs, _, te, tr, info = venv.step(pol(obs))
    assert (info["faults"] == 0).all() and info["herded"].sum() >= 1
    assert (pol._plan >= -1).all() and pol._batch.n_worlds <= 2 * 3


def test_with_the_camera_or_an_opponent_it_is_the_greedy_planner():
    env = gym.make("iarc_gym/Mission7a-v0", obs_mode="perception", camera_size=(64, 48))
    assert not agents.make("planner_lookahead", env).active
    par = mission7b_v0.parallel_env()
    assert not agents.make("planner_lookahead", par).active


@pytest.mark.parametrize(
    "bad", [dict(candidates=0), dict(samples=1.5), dict(horizon=0.0), dict(replan=-1.0)]
)
def test_bad_params_are_named(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        LookaheadParams(**bad)


def test_spread_rounds_fly_one_chunk_per_call_and_whole_rounds_at_each_replan():
    for spread in (True, False):
        env = gym.make("iarc_gym/Mission7a-v0")
        p = LookaheadParams(candidates=2, samples=1, horizon=2.0, replan=1.0, spread=spread)
        pol = agents.make("planner_lookahead", env, params=p)
        made = pol._make_rollout
        steps = [0]

        def counted(n, made=made, steps=steps):
            batch = made(n)
            step = batch.step

            def one(active=None, step=step, steps=steps):
                steps[0] += 1
                step(active)

            batch.step = one
            return batch

        pol._make_rollout = counted
        obs, _ = env.reset(seed=100)
        counts = []
        for _ in range(40):
            steps[0] = 0
            obs, *_ = env.step(pol(obs))
            counts.append(steps[0])
        if spread:  # (10 lead + 20) steps over 10 calls: 3 a call, never a whole round
            assert max(counts) == 3 and sum(counts) == 4 * 30
        else:  # 20 steps at each replan (every 10 calls), none between
            assert counts == ([20] + [0] * 9) * 4
