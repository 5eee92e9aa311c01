"""iarc_gym/Intercept-v0 and its native vector env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from extras import needs
from gymnasium.utils.env_checker import check_env

import iarc_gym  # noqa: F401
from iarc_gym.envs.intercept import LAYOUTS, InterceptEnv, InterceptVectorEnv
from iarc_gym.sim.intercept import Outcome

ENV_ID = "iarc_gym/Intercept-v0"


def test_gymnasium_check_env():
    check_env(gym.make(ENV_ID).unwrapped, skip_render_check=True)
    check_env(
        gym.make(ENV_ID, layout="random", target_motion="random").unwrapped, skip_render_check=True
    )


def test_sb3_check_env():
    import warnings

    checker = needs("stable_baselines3.common.env_checker")
    # every warning of the checker (and of Gymnasium's passive checker under gym.make) fails
    for kw in ({"layout": "random"}, {"layout": "random", "target_motion": "random"}, {}):
        env = gym.make(ENV_ID, **kw)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            checker.check_env(env, warn=True)


def test_spaces_and_info():
    env = gym.make(ENV_ID)
    assert env.action_space == gym.spaces.Box(-1, 1, (3,), np.float32)
    obs, info = env.reset(seed=0)
    assert obs.shape == (45,) and env.observation_space.contains(obs)
    lay = env.unwrapped.layout
    np.testing.assert_allclose(lay.slice(obs, "uav_pos") * 100, [0.0, 0.0, 2.0], atol=1e-5)
    assert lay.slice(obs, "obstacle_valid").sum() == 8
    for key in ("is_success", "time_to_contact", "path_length", "min_clearance", "outcome"):
        assert key in info
    obs, r, te, tr, info = env.step(env.action_space.sample())
    assert np.isfinite(obs).all() and isinstance(r, float)


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_every_layout_resets_and_steps(layout):
    env = gym.make(ENV_ID, layout=layout)
    obs, _ = env.reset(seed=1)
    for _ in range(3):
        obs, *_ = env.step(np.zeros(3, np.float32))
    assert env.observation_space.contains(obs)


def test_vector_env_equals_single_envs_bit_for_bit():
    kw = dict(layout="random", density=0.004, target_motion="random")
    n = 3
    venv = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    assert isinstance(venv.unwrapped, InterceptVectorEnv)
    singles = [gym.make(ENV_ID, **kw) for _ in range(n)]
    vobs, _ = venv.reset(seed=7)
    sobs = np.stack([e.reset(seed=7 + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(vobs, sobs)
    rng = np.random.default_rng(0)
    for _ in range(40):
        a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        vobs, vr, vte, vtr, _ = venv.step(a)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(a[i])
            np.testing.assert_array_equal(vobs[i], o)
            assert vr[i] == r and vte[i] == te and vtr[i] == tr


def test_target_speed_per_world_equals_single_envs():
    speeds = [0.5, 1.5, 2.0]
    venv = InterceptVectorEnv(3, layout="grid49", target_speed=speeds)
    vobs, _ = venv.reset(seed=3)
    a = np.tile(np.array([0.2, 0.4, 0.0], np.float32), (3, 1))
    for _ in range(10):
        vobs, *_ = venv.step(a)
    for i, v in enumerate(speeds):
        env = InterceptEnv(layout="grid49", target_speed=v)
        obs, _ = env.reset(seed=3 + i)
        for _ in range(10):
            obs, *_ = env.step(a[i])
        np.testing.assert_array_equal(vobs[i], obs)
        np.testing.assert_allclose(env.unwrapped.world_state()["target_vel"][:2], [v, 0.0])
    with pytest.raises(ValueError, match="target_speed"):
        InterceptVectorEnv(2, target_speed=[1.0, -1.0])
    with pytest.raises(ValueError, match="target_speed"):
        InterceptVectorEnv(2, target_speed=[1.0, 2.0, 3.0])


def test_vector_env_next_step_autoreset():
    venv = InterceptVectorEnv(2, layout=[[3.0, 0.0, 1.0]], uav_start=[[1.6, 0, 1.0], [-9, 0, 1.0]])
    obs0, _ = venv.reset(seed=0)
    a = np.array([[1.0, 0, 0], [0, 0, 0]], np.float32)
    for _ in range(20):
        obs, r, te, tr, info = venv.step(a)
        if te[0]:
            break
    assert te[0] and info["outcome"][0] == Outcome.OBSTACLE and r[0] < 0
    obs, r, te, tr, info = venv.step(a)
    assert not te[0] and r[0] == 0.0
    np.testing.assert_array_equal(obs[0], obs0[0])


def test_seeded_runs_repeat_bit_for_bit():
    def run():
        env = gym.make(ENV_ID, layout="random", target_motion="random")
        obs, _ = env.reset(seed=11)
        out = [obs]
        for _ in range(30):
            out.append(env.step(np.array([0.3, 0.5, 0.0], np.float32))[0])
        return np.array(out)

    np.testing.assert_array_equal(run(), run())


def test_x8_model_flies():
    env = gym.make(ENV_ID, uav_model="x8")
    obs, _ = env.reset(seed=0)
    for _ in range(10):
        obs, *_ = env.step(np.array([0.0, 1.0, 0.0], np.float32))
    assert env.unwrapped.world_state()["uav_vel"][1] > 0.1


def test_bad_input():
    with pytest.raises(ValueError, match="valid layouts: grid49, random, los_obstacle"):
        gym.make(ENV_ID, layout="moon")
    with pytest.raises(TypeError, match="unknown keyword argument"):
        InterceptEnv(colour="red")
    with pytest.raises(ValueError, match="target_motion"):
        InterceptEnv(target_motion="teleport")
    with pytest.raises(ValueError, match="NaN or inf"):
        InterceptEnv(layout=[[0.0, np.nan, 1.0]])
    with pytest.raises(ValueError, match="density"):
        InterceptEnv(layout="random", density=-1.0)
    # task_params as a mapping of its fields (a YAML file, --env-kwargs)
    assert InterceptEnv(task_params={"time_penalty": -0.2}).task.task_params.time_penalty == -0.2
    with pytest.raises(ValueError, match="task_params has unknown InterceptTaskParams fields"):
        InterceptEnv(task_params={"time_penalt": -0.2})
    with pytest.raises(TypeError, match="task_params must be InterceptTaskParams or a mapping"):
        InterceptEnv(task_params=3)
    env = InterceptEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(4))


def test_observe_fills_only_the_active_rows():
    venv = InterceptVectorEnv(3, layout="random", density=0.004)
    venv.reset(seed=2)
    task = venv.task
    full = task.observe()
    out = np.full_like(full, -7.0)
    task.observe(out, np.array([True, False, True]))
    np.testing.assert_array_equal(out[[0, 2]], full[[0, 2]])
    assert (out[1] == -7.0).all()
