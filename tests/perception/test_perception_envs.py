"""obs_mode="perception" and "camera" in Mission7a-v0, its vector env and mission7b_v0."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from extras import needs
from gymnasium.utils.env_checker import check_env

import iarc_gym  # noqa: F401
from iarc_gym.envs.obs import mission7a_layout
from iarc_gym.envs.perception import perception_layout

ENV_ID = "iarc_gym/Mission7a-v0"


def checked(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    relevant = [
        w for w in caught if "iarc_gym" in str(w.filename) or "env_checker" in str(w.filename)
    ]
    assert not relevant, [str(w.message) for w in relevant]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"obs_mode": "perception"},
        {"obs_mode": "perception", "obs_format": "dict"},
        {"obs_mode": "perception", "degradations": {"noise": 2, "motion_blur": 1}},
        {"obs_mode": "camera"},
        {"obs_mode": "camera", "camera_size": (84, 84)},
    ],
)
def test_gymnasium_env_checker_passes(kwargs):
    checked(gym.make(ENV_ID, **kwargs))


def test_camera_observation_is_uint8_rgb_and_downscales():
    env = gym.make(ENV_ID, obs_mode="camera")
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.uint8 and obs.shape == (480, 640, 3)
    assert env.observation_space == gym.spaces.Box(0, 255, (480, 640, 3), np.uint8)
    small = gym.make(ENV_ID, obs_mode="camera", camera_size=(64, 48))
    o, _ = small.reset(seed=0)
    assert o.shape == (48, 64, 3) and small.observation_space.contains(o)


def lift_to(env, xyz):
    """Put the (kinematic) UAV at ``xyz`` and hold it there with zero actions."""
    env.unwrapped.task.state.uav_pos[0, 0] = xyz
    env.unwrapped.task.state.uav_floor[0, 0] = 0.0


def test_perception_targets_come_from_the_tracker_and_match_the_truth():
    env = gym.make(ENV_ID, obs_mode="perception")
    u = env.unwrapped
    obs, _ = env.reset(seed=3)
    lay = u.layout
    base = mission7a_layout(u.rules, u.uav_model)
    assert lay.size == 145 and lay.names == perception_layout(base, 10).names
    assert not lay.slice(obs, "target_in_play").any()  # on the floor at (0, -9): nothing seen
    np.testing.assert_array_equal(lay.slice(obs, "target_age"), 1.0)
    lift_to(env, (0.0, 0.0, 2.5))
    for _ in range(6):
        obs, *_ = env.step(np.zeros(3, np.float32))
    truth = u.world_state()["target_pos"]
    live = lay.slice(obs, "target_in_play") > 0
    est = lay.slice(obs, "target_pos")[live] * u.rules.half_size
    sigma = lay.slice(obs, "target_sigma")[live] * u.perception.params.sigma_scale_m
    assert len(est) >= 5
    for p, sg in zip(est, sigma, strict=True):
        # within 5 cm, or 3 sigma for a track of a robot cut by the image border
        assert np.min(np.hypot(*(truth - p).T)) < max(0.05, 3 * sg)
    seen = lay.slice(obs, "target_seen")
    assert np.all(seen <= lay.slice(obs, "target_in_play"))
    assert np.all(lay.slice(obs, "target_mode") == 0.0)
    # the truth observation still sits in the batch, and info keeps the true score
    assert u.task.layout.size == 115
    assert "score" in env.step(np.zeros(3, np.float32))[4]


def test_same_seed_same_observations_with_degradations():
    def run():
        env = gym.make(ENV_ID, obs_mode="perception", degradations={"noise": 3, "defocus": 1})
        env.reset(seed=11)
        lift_to(env, (0.0, 0.0, 2.0))
        return np.array([env.step(np.array([0.1, 0.0, 0.0], np.float32))[0] for _ in range(5)])

    np.testing.assert_array_equal(run(), run())


def test_truth_mode_is_unchanged_and_bad_options_are_rejected():
    env = gym.make(ENV_ID)
    assert env.observation_space.shape == (115,)
    assert env.unwrapped.perception is None
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make(ENV_ID, obs_mode="lidar")
    with pytest.raises(ValueError, match="camera_size"):
        gym.make(ENV_ID, camera_size=(84, 84))
    with pytest.raises(ValueError, match="flat"):
        gym.make(ENV_ID, obs_mode="camera", obs_format="dict")
    with pytest.raises(ValueError, match="camera_size"):
        gym.make(ENV_ID, obs_mode="camera", camera_size=(4000, 10))
    with pytest.raises(TypeError, match="camera_size"):
        gym.make(ENV_ID, obs_mode="camera", camera_size=84)
    with pytest.raises(ValueError, match="unknown degradation"):
        gym.make(ENV_ID, obs_mode="perception", degradations={"rain": 1})


@pytest.mark.parametrize("mode", ["perception", "camera"])
def test_vector_env_matches_single_envs(mode):
    kw = {"camera_size": (64, 48)} if mode == "camera" else {}
    venv = gym.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", obs_mode=mode, **kw
    )
    assert venv.single_observation_space.shape == ((145,) if mode == "perception" else (48, 64, 3))
    single = gym.make(ENV_ID, obs_mode=mode, **kw)
    ov, _ = venv.reset(seed=[4, 5])
    os_, _ = single.reset(seed=5)
    np.testing.assert_array_equal(ov[1], os_)
    act = np.array([0.0, 0.5, 1.0], np.float32)
    for _ in range(8):
        ov, *_ = venv.step(np.stack([act, act]))
        os_, *_ = single.step(act)
        assert venv.observation_space.contains(ov)
    np.testing.assert_array_equal(ov[1], os_)


def test_mission7b_perception_passes_the_parallel_api_test():
    from pettingzoo.test import parallel_api_test

    from iarc_gym.multiagent import mission7b_v0

    parallel_api_test(
        mission7b_v0.parallel_env(obs_mode="perception", max_cycles=40), num_cycles=50
    )
    parallel_api_test(
        mission7b_v0.parallel_env(obs_mode="camera", camera_size=(32, 24), max_cycles=10),
        num_cycles=12,
    )


def test_mission7b_perception_is_in_each_agents_own_frame():
    from iarc_gym.multiagent import mission7b_v0

    env = mission7b_v0.parallel_env(obs_mode="perception")
    env.reset(seed=2)
    s = env.core.batch.state
    s.uav_pos[0, 0] = (-0.6, 0.0, 2.5)
    s.uav_pos[0, 1] = (0.6, 0.0, 2.5)  # apart: no UAV collision
    s.uav_floor[0] = 0.0
    zero = {a: np.zeros(3, np.float32) for a in env.agents}
    for _ in range(5):
        obs, *_ = env.step(zero)
    lay = env.layout
    assert lay.size == 151
    truth = env.world_state()["target_pos"]
    h = env.rules.half_size
    for k, agent in enumerate(("uav_0", "uav_1")):
        o = obs[agent]
        live = lay.slice(o, "target_in_play") > 0
        est = lay.slice(o, "target_pos")[live] * h
        sigma = lay.slice(o, "target_sigma")[live]  # over sigma_scale_m = 1 m
        assert len(est) >= 3
        sg = -1.0 if k == 1 else 1.0
        for p, s_m in zip(est, sigma, strict=True):
            assert np.min(np.hypot(*(truth - sg * p).T)) < max(0.05, 3 * s_m)
    assert env.state().shape == (121,)


def test_camera_pose_follows_the_x8_attitude():
    from iarc_gym.perception.observer import uav_euler
    from iarc_gym.vehicle import X8Model, X8State, make_uav_model

    extra = np.zeros(len(X8State))
    extra[[X8State.PHI, X8State.THETA, X8State.PSI]] = (0.1, -0.2, 1.5)
    assert uav_euler(X8Model(), extra) == pytest.approx((0.1, -0.2, 1.5))
    assert uav_euler(make_uav_model("kinematic"), np.zeros(0)) == (0.0, 0.0, 0.0)
    env = gym.make(ENV_ID, obs_mode="perception", uav_model="x8")
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(np.array([0.2, 0.4, 0.3], np.float32))
    assert env.observation_space.contains(obs)


def test_vector_masked_reset_keeps_the_other_worlds_tracks():
    venv = gym.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", obs_mode="perception"
    )
    venv.reset(seed=[1, 2])
    for i in range(2):
        venv.unwrapped.task.state.uav_pos[i, 0] = (0.0, 0.0, 2.5)
        venv.unwrapped.task.state.uav_floor[i, 0] = 0.0
    for _ in range(4):
        obs, *_ = venv.step(np.zeros((2, 3), np.float32))
    tracks_before = venv.unwrapped.perception.observers[1].tracker.tracks()
    obs2, _ = venv.reset(options={"reset_mask": np.array([True, False])})
    np.testing.assert_array_equal(obs2[1], obs[1])  # no new frame for world 1
    after = venv.unwrapped.perception.observers[1].tracker.tracks()
    np.testing.assert_array_equal(after.pos, tracks_before.pos)
    assert not venv.unwrapped.perception.observers[0].tracker.alive.any()


def test_sb3_env_checker_accepts_the_image_and_perception_observations():
    needs("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check(gym.make(ENV_ID, obs_mode="camera", camera_size=(84, 84)), warn=True)
        sb3_check(gym.make(ENV_ID, obs_mode="perception"), warn=True)
    assert not caught, [str(w.message) for w in caught]
