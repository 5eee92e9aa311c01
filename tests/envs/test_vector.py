"""The native vector env: make_vec, auto-reset, seeding, batch equals singles."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import iarc_gym  # noqa: F401

ENV_ID = "iarc_gym/Mission7a-v0"


def make_vec(n, **kw):
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def test_make_vec_gives_the_native_vector_env():
    venv = make_vec(4)
    assert venv.unwrapped.__class__.__name__ == "Mission7aVectorEnv"
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.num_envs == 4
    assert venv.single_action_space == gym.spaces.Box(-1, 1, (3,), np.float32)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (4, 115) and venv.observation_space.contains(obs)
    assert info["score"].shape == (4,) and info["_score"].all()
    obs, r, te, tr, info = venv.step(venv.action_space.sample())
    assert r.shape == (4,) and te.dtype == np.bool_ and tr.dtype == np.bool_


def single_trajectory(seed, actions):
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rew = []
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        out.append(obs)
        rew.append(r)
        if te or tr:
            break
    return np.array(out), np.array(rew)


def test_batch_of_seeded_worlds_equals_single_envs_bit_for_bit():
    n, steps = 5, 250
    seeds = [11, 3, 42, 7, 1000]
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n, 3)).astype(np.float32)
    actions[:, :, 2] = np.abs(actions[:, :, 2]) * 0.2  # climb slowly: long episodes
    venv = make_vec(n)
    obs, _ = venv.reset(seed=seeds)
    vobs = [obs]
    vrew = []
    ended = np.zeros(n, bool)
    ends = [steps] * n
    for t in range(steps):
        obs, r, te, tr, _ = venv.step(actions[t])
        vobs.append(obs)
        vrew.append(r)
        for i in np.flatnonzero((te | tr) & ~ended):
            ends[i] = t + 1
        ended |= te | tr
    vobs = np.array(vobs)
    vrew = np.array(vrew)
    for i, s in enumerate(seeds):
        o, r = single_trajectory(s, actions[:, i])
        m = ends[i]
        np.testing.assert_array_equal(vobs[: m + 1, i], o[: m + 1])
        np.testing.assert_array_equal(vrew[:m, i], r[:m])


def test_int_seed_seeds_consecutive_worlds():
    a = make_vec(3)
    oa, _ = a.reset(seed=5)
    b = make_vec(3)
    ob, _ = b.reset(seed=[5, 6, 7])
    np.testing.assert_array_equal(oa, ob)
    wa = a.unwrapped.world_state(2)
    single = gym.make(ENV_ID)
    single.reset(seed=7)
    np.testing.assert_array_equal(wa["pole_height"], single.unwrapped.world_state()["pole_height"])
    with pytest.raises(ValueError, match="expected 3 seeds"):
        a.reset(seed=[1, 2])


def test_next_step_autoreset():
    venv = make_vec(2)
    venv.reset(seed=0)
    up = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]], np.float32)
    for _ in range(100):
        obs, r, te, tr, info = venv.step(up)
        if te[0]:
            break
    assert te[0] and not te[1]
    assert info["faults"][0] == 1
    # the next step resets world 0: zero reward, not done, its first observation
    obs, r, te, tr, info = venv.step(up)
    assert r[0] == 0.0 and not te[0] and not tr[0]
    assert info["time"][0] == 0.0 and info["time"][1] > 0.0
    np.testing.assert_allclose(
        venv.unwrapped.layout.slice(obs[0], "uav_pos"), [0, -0.9, 0], atol=1e-6
    )


def test_reset_mask_option_resets_only_those_worlds():
    venv = make_vec(3)
    venv.reset(seed=0)
    for _ in range(5):
        venv.step(np.zeros((3, 3), np.float32))
    _, info = venv.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_allclose(info["time"], [0.5, 0.0, 0.5])


def test_bad_actions_raise_and_leave_worlds_unchanged():
    venv = make_vec(3)
    venv.reset(seed=0)
    before = venv.unwrapped.world_state(1)
    a = np.zeros((3, 3), np.float32)
    a[2, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        venv.step(a)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 3)))
    after = venv.unwrapped.world_state(1)
    for k, v in before.items():
        np.testing.assert_array_equal(np.asarray(after[k]), np.asarray(v))


def test_unknown_kwarg_lists_valid_ones():
    with pytest.raises(TypeError, match="num_envs"):
        make_vec(2, colour="red")


def test_max_episode_steps_truncates():
    venv = make_vec(2, max_episode_steps=3)
    venv.reset(seed=0)
    for _ in range(2):
        _, _, te, tr, _ = venv.step(np.zeros((2, 3), np.float32))
        assert not tr.any()
    _, _, te, tr, _ = venv.step(np.zeros((2, 3), np.float32))
    assert tr.all()


def test_dict_obs_and_render():
    venv = make_vec(2, obs_format="dict", render_mode="rgb_array", render_size=128)
    obs, _ = venv.reset(seed=0)
    assert obs["target_pos"].shape == (2, 10, 2)
    assert venv.observation_space.contains(obs)
    frames = venv.render()
    assert len(frames) == 2 and frames[0].shape == (128, 128, 3)
