"""The Stable-Baselines3 VecEnv adapter over one batched world."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from extras import needs

import iarc_gym  # noqa: F401

needs("stable_baselines3")

from stable_baselines3.common.vec_env import VecEnv  # noqa: E402

from iarc_gym.envs.sb3 import make_sb3_vec_env  # noqa: E402


def test_is_an_sb3_vecenv_with_sb3_autoreset():
    venv = make_sb3_vec_env(num_envs=3, seed=0)
    assert isinstance(venv, VecEnv)
    obs = venv.reset()
    assert obs.shape == (3, 115)
    up = np.array([[0, 0, 1.0], [0, 0, 0], [0, 0, 0]], np.float32)
    for _ in range(100):
        obs, rew, dones, infos = venv.step(up)
        assert rew.dtype == np.float32 and dones.dtype == np.bool_
        if dones[0]:
            break
    assert dones[0] and not dones[1]
    info = infos[0]
    assert info["TimeLimit.truncated"] is False and info["faults"] == 1
    term = info["terminal_observation"]
    layout = venv.layout
    assert layout.slice(term, "uav_pos")[2] > 1.0  # above the ceiling when it ended
    np.testing.assert_allclose(layout.slice(obs[0], "uav_pos"), [0, -0.9, 0], atol=1e-6)


def test_seeded_adapter_matches_single_envs():
    venv = make_sb3_vec_env(num_envs=2, seed=10)
    obs = venv.reset()
    single = gym.make("iarc_gym/Mission7a-v0")
    o, _ = single.reset(seed=11)
    np.testing.assert_array_equal(obs[1], o)
    a = np.full((2, 3), 0.1, np.float32)
    for _ in range(20):
        obs, *_ = venv.step(a)
        o, *_ = single.step(a[1])
    np.testing.assert_array_equal(obs[1], o)


def test_ppo_learns_a_few_steps():
    from stable_baselines3 import PPO

    venv = make_sb3_vec_env(num_envs=4, seed=0, shaping=True)
    model = PPO(
        "MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, verbose=0, device="cpu", seed=0
    )
    model.learn(256)
    act, _ = model.predict(venv.reset(), deterministic=True)
    assert act.shape == (4, 3)


IDS = ["iarc_gym/Mission7a-v0", "iarc_gym/Intercept-v0", "iarc_gym/X8Velocity-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_every_env_id_gives_an_sb3_vecenv_with_monitor_episode_info(env_id):
    """By env id, for every env; ``episode`` holds the return and length as SB3's Monitor
    writes them, and the terminal observation and info are the ended episode's."""
    venv = make_sb3_vec_env(env_id, num_envs=3, seed=4, max_episode_steps=25)
    assert isinstance(venv, VecEnv) and venv.num_envs == 3
    obs = venv.reset()
    assert obs.shape == (3,) + venv.observation_space.shape
    rng = np.random.default_rng(0)
    ret, length, episodes = np.zeros(3), np.zeros(3, int), []
    for _ in range(60):
        a = rng.uniform(-1, 1, (3,) + venv.action_space.shape).astype(np.float32)
        obs, rew, dones, infos = venv.step(a)
        ret += rew
        length += 1
        for i in np.flatnonzero(dones):
            ep = infos[i]["episode"]
            assert ep["l"] == length[i] and ep["r"] == pytest.approx(ret[i], rel=1e-5, abs=1e-5)
            assert ep["t"] >= 0.0
            assert infos[i]["terminal_observation"].shape == venv.observation_space.shape
            assert isinstance(infos[i]["TimeLimit.truncated"], bool)
            episodes.append(ep)
            ret[i], length[i] = 0.0, 0
        for i in np.flatnonzero(~dones):
            assert infos[i] == {}
    assert len(episodes) >= 3  # the 25-step limit ends every world's episode


def test_the_first_argument_is_the_env_id():
    with pytest.raises(TypeError, match="env id"):
        make_sb3_vec_env(64)
    with pytest.raises(gym.error.Error):
        make_sb3_vec_env("iarc_gym/NoSuchEnv-v0")


def test_monitor_info_feeds_sb3_episode_statistics():
    from stable_baselines3 import PPO

    venv = make_sb3_vec_env("iarc_gym/Intercept-v0", num_envs=4, seed=0, max_episode_steps=8)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=64, n_epochs=1, device="cpu", seed=0)
    model.learn(64)
    assert len(model.ep_info_buffer) >= 4
    assert all(ep["l"] == 8 for ep in model.ep_info_buffer)
