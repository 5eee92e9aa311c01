"""Scripted policies: the shared contract, and the demo policy actually touches targets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from extras import make_policy

import iarc_gym  # noqa: F401
from iarc_gym import agents


@pytest.mark.parametrize("name", agents.names("iarc_gym/Mission7a-v0"))
def test_every_policy_maps_observations_to_valid_actions(name):
    env = gym.make("iarc_gym/Mission7a-v0")
    policy = make_policy(name, env)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        a = policy(obs)
        assert a.shape == (3,) and env.action_space.contains(a.astype(np.float32))
        obs, _, te, tr, _ = env.step(a)
        if te or tr:
            obs, _ = env.reset()
    venv = gym.make_vec(
        "iarc_gym/Mission7a-v0", num_envs=3, vectorization_mode="vector_entry_point"
    )
    vobs, _ = venv.reset(seed=0)
    va = agents.make(name, venv)(vobs)
    assert va.shape == (3, 3) and np.all(np.abs(va) <= 1)


@pytest.mark.parametrize("name", agents.names("iarc_gym/X8Velocity-v0"))
def test_every_x8_velocity_policy_gives_attitude_actions(name):
    env = gym.make("iarc_gym/X8Velocity-v0")
    policy = make_policy(name, env)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        a = policy(obs)
        assert a.shape == (4,) and env.action_space.contains(np.asarray(a, np.float32))
        obs, *_ = env.step(a)
    assert "pfpn" not in agents.names("iarc_gym/X8Velocity-v0")


def test_unknown_policy_lists_the_names():
    with pytest.raises(ValueError, match="greedy_touch"):
        agents.make("nope", gym.make("iarc_gym/Mission7a-v0"))


def test_greedy_touch_touches_targets():
    env = gym.make("iarc_gym/Mission7a-v0")
    policy = agents.make("greedy_touch", env)
    obs, _ = env.reset(seed=0)
    for _ in range(600):
        obs, _, te, tr, info = env.step(policy(obs))
        if te or tr:
            break
    assert info["touches"] >= 3
