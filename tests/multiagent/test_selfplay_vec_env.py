"""Mission 7b self-play for SB3 (docs/training.md): 2N seats of N matches, zero-sum, each
seat exactly what PettingZoo's mission7b_v0 gives that agent; against an opponent, N
seats with sides alternating."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.multiagent import mission7b_v0

pytest.importorskip("stable_baselines3")
from iarc_gym.multiagent.sb3 import SelfPlayVecEnv  # noqa: E402


def test_each_seat_sees_what_the_pettingzoo_env_gives_that_agent():
    venv = SelfPlayVecEnv(2, seed=7, zero_sum=False)
    obs = venv.reset()
    assert obs.shape == (4, venv.layout.size) and venv.num_envs == 4
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (30, 4, 3)).astype(np.float32)
    for a in acts:
        obs, r, d, _ = venv.step(a)
    for m in range(2):
        pz = mission7b_v0.parallel_env()
        o, _ = pz.reset(seed=7 + m)
        for a in acts:
            o, rr, *_ = pz.step({"uav_0": a[2 * m], "uav_1": a[2 * m + 1]})
        np.testing.assert_allclose(obs[2 * m], o["uav_0"], atol=1e-6)
        np.testing.assert_allclose(obs[2 * m + 1], o["uav_1"], atol=1e-6)
        assert r[2 * m] == pytest.approx(rr["uav_0"]) and r[2 * m + 1] == pytest.approx(rr["uav_1"])


def test_zero_sum_seats_and_a_finished_match_restarts_both_seats():
    venv = SelfPlayVecEnv(3, seed=0, max_cycles=40)
    venv.reset()
    hover = agents.make("greedy_touch", venv)
    total = np.zeros(6)
    obs = venv.reset()
    for _ in range(40):
        obs, r, d, infos = venv.step(hover(obs))
        np.testing.assert_allclose(r[0::2], -r[1::2])
        total += r
    assert d.all()  # every match hit max_cycles at step 40, both seats together
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] and info["episode"]["l"] == 40
        assert info["agent"] == ("uav_0" if i % 2 == 0 else "uav_1")
        assert info["episode"]["r"] == pytest.approx(total[i], abs=1e-5)


def test_against_an_opponent_the_learner_alternates_sides():
    venv = SelfPlayVecEnv(4, seed=3, opponent=lambda env: agents.make("hover", env), max_cycles=5)
    obs = venv.reset()
    assert obs.shape == (4, venv.layout.size)
    for _ in range(5):
        obs, r, d, infos = venv.step(np.zeros((4, 3), np.float32))
    assert [i["agent"] for i in infos] == ["uav_0", "uav_1", "uav_0", "uav_1"]
    with pytest.raises(TypeError, match="factory"):
        SelfPlayVecEnv(2, opponent="pfpn")
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 3), np.float32))


def test_ppo_learns_a_few_steps_on_it():
    from stable_baselines3 import PPO

    model = PPO(
        "MlpPolicy",
        SelfPlayVecEnv(2, seed=0),
        n_steps=32,
        batch_size=64,
        n_epochs=1,
        device="cpu",
        seed=0,
    )
    model.learn(128)
    assert model.num_timesteps >= 128


def test_a_seat_whose_uav_left_is_paid_nothing_until_its_match_ends():
    venv = SelfPlayVecEnv(1, seed=0)
    venv.reset()
    s = venv.task.batch.state
    s.uav_pos[0, 1, 2] = 3.5  # uav_1 faults above the ceiling and leaves
    zero = np.zeros((2, 3), np.float32)
    obs, r, d, _ = venv.step(zero)
    assert r.tolist() == pytest.approx([11.0, -11.0]) and not d.any()
    for _ in range(3):
        obs, r, d, _ = venv.step(np.ones((2, 3), np.float32))
        assert r[1] == 0.0 and not d.any() and np.isfinite(obs).all()
    s.uav_pos[0, 0, 2] = 3.5  # the other leaves too: the match ends for both seats
    obs, r, d, infos = venv.step(zero)
    assert d.all() and [i["left"] for i in infos] == [True, True]
    assert infos[1]["episode"]["r"] == pytest.approx(-11.0)
