"""The ``x8_pd`` velocity loop of X8Velocity-v0 (docs/x8.md): the small-angle inverse of
the thrust direction (thesis eq. 2.9) turned into the body frame by the yaw."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents


def test_it_tilts_toward_the_velocity_error_in_the_body_frame():
    env = gym.make("iarc_gym/X8Velocity-v0")
    pol = agents.make("x8_pd", env)
    task = env.unwrapped.task
    lay = task.layout
    obs = np.zeros(lay.size, np.float32)
    lay.slice(obs, "yaw")[:] = (1.0, 0.0)  # yaw 0: body x = world x
    lay.slice(obs, "v_ref")[:] = (1.0 / 3.0, 0.0, 0.0)  # +1 m/s in x (scale 3 m/s)
    a = pol(obs)
    g, m = task.params.gravity, task.params.mass
    # gain 2 x 1 m/s = 2 m/s^2 forward: pitch 2 / g rad, over pi/8 rad per unit action
    assert a[1] == pytest.approx((2.0 / g) / (np.pi / 8), rel=1e-5) and a[0] == pytest.approx(0)
    assert a[3] == pytest.approx(2 * m * g / task.thrust_max - 1, rel=1e-5)
    lay.slice(obs, "yaw")[:] = (0.0, 1.0)  # yaw 90 deg: world x is body -y: roll
    a = pol(obs)
    assert a[0] == pytest.approx((2.0 / g) / (np.pi / 8), rel=1e-5) and a[1] == pytest.approx(0)


def test_it_holds_hover_and_tracks_a_step():
    from iarc_gym.evaluation.run import x8_episodes

    rows = x8_episodes("x8_pd", [1, 2])
    for r in rows:
        assert not r.failed and r.hover_drift < 0.05 and r.step_error < 0.05
        assert 0.2 < r.rise_time < 2.0


def test_it_refuses_other_envs_and_rotor_speed_actions():
    with pytest.raises(TypeError, match="X8Velocity"):
        agents.make("x8_pd", gym.make("iarc_gym/Intercept-v0"))
    with pytest.raises(ValueError, match="attitude"):
        agents.make("x8_pd", gym.make("iarc_gym/X8Velocity-v0", action_mode="rotor_speeds"))
