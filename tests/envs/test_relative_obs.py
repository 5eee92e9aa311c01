"""Mission7a-v0's learning-friendly observation, ``obs_frame="relative"``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from iarc_gym.envs.mission7a import Mission7Batch
from iarc_gym.sim import TargetMode

ENV_ID = "iarc_gym/Mission7a-v0"


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
def test_the_checkers_pass(obs_format):
    env = gym.make(ENV_ID, obs_frame="relative", obs_format=obs_format)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("obs_format", ["flat", "dict"])
def test_the_sb3_checker_passes(obs_format):
    checker = pytest.importorskip("stable_baselines3.common.env_checker")
    checker.check_env(gym.make(ENV_ID, obs_frame="relative", obs_format=obs_format).unwrapped)


def _flown(steps=300, seed=4):
    env = gym.make(ENV_ID, obs_frame="relative")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = rng.uniform(-0.3, 0.3, 3).astype(np.float32)
        a[2] = 0.2 if env.unwrapped.world_state()["uav_pos"][2] < 1.0 else 0.0
        obs, *_ = env.step(a)
    return env, obs


def test_targets_are_relative_to_the_uav_nearest_first_with_what_the_goal_frame_hides():
    env, obs = _flown()
    lay, ws, ru = env.unwrapped.layout, env.unwrapped.world_state(), env.unwrapped.rules
    rel = lay.value(obs, "target_rel")
    dist = lay.value(obs, "target_dist")
    assert (np.diff(dist) >= -1e-5).all()  # nearest first
    true_rel = ws["target_pos"] - ws["uav_pos"][:2]
    order = np.argsort(np.hypot(*true_rel.T), kind="stable")
    np.testing.assert_allclose(rel, true_rel[order], atol=1e-5)
    np.testing.assert_allclose(dist, np.hypot(*true_rel[order].T), atol=1e-5)
    mode = ws["target_mode"][order]
    moving = (mode == TargetMode.FORWARD) | (mode == TargetMode.NOISE)
    vel = lay.value(obs, "target_vel")
    np.testing.assert_allclose(vel[moving], ru.target_speed * ws["target_dir"][order][moving],
                               atol=1e-6)  # fmt: skip
    assert (vel[~moving] == 0).all()
    np.testing.assert_allclose(lay.value(obs, "pole_height"), ws["pole_height"], atol=1e-6)
    np.testing.assert_allclose(
        lay.value(obs, "target_noise_in"),
        ru.noise_period - ws["target_noise_elapsed"][order],
        atol=1e-5,
    )
    np.testing.assert_allclose(
        lay.value(obs, "target_to_green"), ru.half_size - ws["target_pos"][order, 1], atol=1e-5
    )
    turning = lay.value(obs, "target_turn_left")
    np.testing.assert_allclose(turning[~moving], ws["target_maneuver_left"][order][~moving],
                               atol=1e-5)  # fmt: skip


def test_targets_out_of_play_are_padding_at_the_end():
    b = Mission7Batch(1, obs_frame="relative")
    b.seed(0, 1)
    b.reset()
    b.state.target_in_play[0, [0, 3]] = False
    o = b.observe()[0]
    valid = b.layout.slice(o, "target_valid")
    np.testing.assert_array_equal(valid, [1] * 8 + [0, 0])
    assert (b.layout.slice(o, "target_rel")[8:] == 0).all()


def test_the_second_side_sees_its_own_goal_frame():
    b = Mission7Batch(1, obs_frame="relative", n_uavs=2)
    b.seed(0, 2)
    b.reset()
    b.state.uav_pos[0, 0] = (1.0, -9.0, 1.0)
    b.state.uav_pos[0, 1] = (-1.0, 9.0, 1.0)  # the mirror image of UAV 0
    o0, o1 = b.observe(k=0)[0], b.observe(k=1)[0]
    lay = b.layout
    np.testing.assert_allclose(lay.slice(o0, "uav_pos"), lay.slice(o1, "uav_pos"), atol=1e-6)
    # the targets start point-symmetric about the centre: each side sees the same field
    np.testing.assert_allclose(np.sort(lay.slice(o0, "target_dist")),
                               np.sort(lay.slice(o1, "target_dist")), atol=1e-5)  # fmt: skip


def test_bad_frames_are_named():
    with pytest.raises(ValueError, match="obs_frame"):
        gym.make(ENV_ID, obs_frame="polar")
    with pytest.raises(ValueError, match="obs_mode must be 'truth'"):
        gym.make(ENV_ID, obs_frame="relative", obs_mode="perception")
