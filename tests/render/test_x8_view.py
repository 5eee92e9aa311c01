"""The X8Velocity-v0 view draws the velocity against its setpoint and never changes a state."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import iarc_gym  # noqa: F401
from iarc_gym.render.topdown import _GREEN, _UAV
from iarc_gym.render.x8 import render_x8_velocity


def _colour_px(img, col):
    return int((np.abs(img.astype(int) - np.array(col)).sum(axis=-1) < 30).sum())


def test_env_renders_velocity_and_setpoint():
    env = gym.make("iarc_gym/X8Velocity-v0", render_mode="rgb_array", render_size=256)
    env.reset(seed=0)
    ws = env.unwrapped.world_state()
    img = env.render()
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(img, env.render())
    assert _colour_px(img, _GREEN) > 20 and _colour_px(img, _UAV[0]) > 20
    # a faster velocity draws a longer arrow: more velocity-coloured pixels
    fast = dict(ws, vel=np.array([3.0, 0.0, 0.0]))
    slow = dict(ws, vel=np.array([0.5, 0.0, 0.0]))
    n_fast = _colour_px(render_x8_velocity(fast, 3.0, 0.5, 256), _UAV[0])
    n_slow = _colour_px(render_x8_velocity(slow, 3.0, 0.5, 256), _UAV[0])
    assert n_fast > n_slow


def test_rejects_tiny_images():
    env = gym.make("iarc_gym/X8Velocity-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="size"):
        render_x8_velocity(env.unwrapped.world_state(), 3.0, 0.5, size=10)


def test_gymnasium_render_check():
    """Gymnasium's checker, render check included (it rebuilds the env per render mode)."""
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make("iarc_gym/X8Velocity-v0", render_mode="rgb_array").unwrapped)
