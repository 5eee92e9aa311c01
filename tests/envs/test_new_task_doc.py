"""docs/new_task.md: its example task runs as written, in under 150 lines, on every face."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from extras import needs
from gymnasium.utils.env_checker import check_env

DOC = Path(__file__).resolve().parents[2] / "docs" / "new_task.md"


@pytest.fixture(scope="module")
def example():
    code = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)[0]
    if "example/Reach-v0" in gym.registry:
        del gym.registry["example/Reach-v0"]
    ns: dict = {}
    exec(compile(code, str(DOC), "exec"), ns)  # noqa: S102 - the project's own page
    return code, ns


def test_the_example_is_a_whole_task_in_under_150_lines(example):
    code, ns = example
    assert len(code.strip().splitlines()) < 150
    from iarc_gym.envs.task import Task

    assert isinstance(ns["ReachTask"](3), Task)


def test_the_example_passes_gymnasium_checks_and_its_keywords_are_checked(example):
    env = gym.make("example/Reach-v0", time_limit=5.0)
    check_env(env.unwrapped, skip_render_check=True)
    # no perception or render options for a task without a scene or a renderer
    valid = "valid keyword arguments: render_mode, dt, half_size, max_speed, time_limit, "
    valid += r"obs_format\b(?!,)"
    with pytest.raises(TypeError, match=valid):
        gym.make("example/Reach-v0", time_limt=5.0)
    with pytest.raises(TypeError, match="time_limit"):
        gym.make("example/Reach-v0", time_limit="5")
    obs, _ = env.reset(seed=0)
    goal = env.unwrapped.layout.value(obs, "goal")
    for _ in range(200):  # a proportional controller reaches the goal
        pos = env.unwrapped.layout.value(obs, "pos")
        obs, r, te, tr, info = env.step(np.clip(goal - pos, -1, 1).astype(np.float32))
        if te or tr:
            break
    assert te and info["is_success"] and r > 0


def test_the_example_vector_env_equals_single_envs(example):
    venv = gym.make_vec("example/Reach-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=[4, 5, 6])
    singles = [gym.make("example/Reach-v0").unwrapped for _ in range(3)]
    for e, s, o in zip(singles, [4, 5, 6], obs, strict=True):
        np.testing.assert_array_equal(e.reset(seed=s)[0], o)
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        obs, r, te, tr, _ = venv.step(a)
        for i, e in enumerate(singles):
            o, ri, tei, tri, _ = e.step(a[i])
            np.testing.assert_array_equal(o, obs[i])
            assert (ri, tei, tri) == (r[i], te[i], tr[i])
        if (te | tr).any():
            break


def test_the_example_through_sb3(example):
    needs("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check

    from iarc_gym.envs.sb3 import make_sb3_vec_env

    sb3_check(gym.make("example/Reach-v0").unwrapped, warn=False)
    venv = make_sb3_vec_env("example/Reach-v0", num_envs=4, seed=0, time_limit=1.0)
    venv.reset()
    for _ in range(10):
        _, _, dones, infos = venv.step(np.zeros((4, 2), np.float32))
    assert dones.all() and all(i["episode"]["l"] == 10 for i in infos)
