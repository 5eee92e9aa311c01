"""The Intercept-v0 view draws a state, with its legend, and never changes it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import iarc_gym  # noqa: F401
from iarc_gym.render.intercept import _OBSTACLE, _TARGET, render_intercept
from iarc_gym.render.topdown import _UAV


def _colour_px(img, col):
    return int((np.abs(img.astype(int) - np.array(col)).sum(axis=-1) < 30).sum())


def test_env_renders_target_obstacles_and_uav_deterministically():
    env = gym.make("iarc_gym/Intercept-v0", render_mode="rgb_array", render_size=320)
    env.reset(seed=0)
    ws = env.unwrapped.world_state()
    before = {k: np.array(v, copy=True) for k, v in ws.items()}
    img = env.render()
    assert img.shape == (320, 320, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(img, env.render())
    for k, v in before.items():
        np.testing.assert_array_equal(np.asarray(ws[k]), v)
    assert _colour_px(img, _TARGET) > 10 and _colour_px(img, _OBSTACLE) > 49 * 4
    assert _colour_px(img, _UAV[0]) > 10
    # the UAV moves in the picture when it flies
    for _ in range(20):
        env.step(np.array([1.0, 0.0, 0.0], np.float32))
    assert not np.array_equal(img, env.render())


def test_rejects_tiny_images():
    env = gym.make("iarc_gym/Intercept-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="size"):
        render_intercept(env.unwrapped.world_state(), size=10)


def test_gymnasium_render_check():
    """Gymnasium's checker, render check included (it rebuilds the env per render mode)."""
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make("iarc_gym/Intercept-v0", render_mode="rgb_array").unwrapped)
