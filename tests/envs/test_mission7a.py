"""Mission7a-v0 through gym.make: API, spaces, reward, info, options, bad input."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from extras import needs
from gymnasium.utils.env_checker import check_env

import iarc_gym  # noqa: F401
from iarc_gym.sim import TargetMode

ENV_ID = "iarc_gym/Mission7a-v0"


def rollout(env, seed, steps, action_seed=0):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    traj = [obs]
    rewards = []
    for _ in range(steps):
        obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        traj.append(obs)
        rewards.append(r)
        if te or tr:
            obs, _ = env.reset()
            traj.append(obs)
    return np.array(traj), np.array(rewards)


def test_gymnasium_env_checker_passes_without_warnings():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    relevant = [
        w for w in caught if "iarc_gym" in str(w.filename) or "env_checker" in str(w.filename)
    ]
    assert not relevant, [str(w.message) for w in relevant]


def test_sb3_env_checker_passes():
    needs("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check

    sb3_check(gym.make(ENV_ID), warn=True)
    # the dict form keeps the fields' natural shapes (SB3 advises flat ones, and says so)
    sb3_check(gym.make(ENV_ID, obs_format="dict"), warn=False)


def test_make_with_module_prefix_imports_the_package():
    env = gym.make("iarc_gym:iarc_gym/Mission7a-v0")
    assert env.unwrapped.__class__.__name__ == "Mission7aEnv"


def test_spaces_and_named_layout():
    env = gym.make(ENV_ID)
    assert env.action_space == gym.spaces.Box(-1, 1, (3,), np.float32)
    obs, _ = env.reset(seed=1)
    u = env.unwrapped
    assert obs.shape == (115,) and obs.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low))
    assert np.all(np.isfinite(env.observation_space.high))
    assert env.observation_space.contains(obs)
    ws = u.world_state()
    np.testing.assert_allclose(
        u.layout.slice(obs, "target_pos") * 10.0, ws["target_pos"], atol=1e-5
    )
    np.testing.assert_allclose(u.layout.slice(obs, "uav_pos"), [0.0, -0.9, 0.0], atol=1e-6)
    h = ws["target_heading"]
    np.testing.assert_allclose(
        u.layout.slice(obs, "target_heading"), np.stack([np.cos(h), np.sin(h)], -1), atol=1e-6
    )
    np.testing.assert_array_equal(u.layout.slice(obs, "target_mode")[:, TargetMode.FORWARD], 1)
    assert u.layout.slice(obs, "time_left")[0] == 1.0
    with pytest.raises(KeyError, match="uav_pos"):
        u.layout.slice(obs, "nope")


def test_dict_format_holds_the_same_values():
    flat = gym.make(ENV_ID)
    dic = gym.make(ENV_ID, obs_format="dict")
    o1, _ = flat.reset(seed=3)
    o2, _ = dic.reset(seed=3)
    assert dic.observation_space.contains(o2)
    for name, v in flat.unwrapped.layout.unpack(o1).items():
        np.testing.assert_array_equal(o2[name], v)


def test_world_state_keys():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    ws = env.unwrapped.world_state()
    for key in (
        "time",
        "target_pos",
        "target_heading",
        "target_in_play",
        "target_mode",
        "obstacle_pos",
        "uav_pos",
        "uav_vel",
        "score",
        "herded",
        "lost",
    ):
        assert key in ws
    assert ws["target_pos"].shape == (10, 2) and ws["uav_pos"].shape == (3,)
    ws["target_pos"][:] = 99.0  # a copy: the world is unchanged
    assert np.abs(env.unwrapped.world_state()["target_pos"]).max() < 2.0


def test_reward_is_score_change_over_1000_and_info_reports_it():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    u = env.unwrapped
    u.task.world.place_target(0, 0, 0.0, 9.99, heading=math.pi / 2)
    u.task.world.place_target(0, 1, 9.99, 0.0, heading=0.0)
    _, r, te, tr, info = env.step(np.zeros(3, np.float32))
    assert r == pytest.approx((2000 - 1000) / 1000)
    assert info["score"] == 1000.0 and info["herded"] == 1 and info["lost"] == 1
    assert info["reward_score"] == pytest.approx(1.0) and info["reward_shaping"] == 0.0
    _, r, _, _, _ = env.step(np.zeros(3, np.float32))
    assert r == 0.0


def test_progress_shaping_is_potential_based():
    """gamma x phi' - phi, phi the targets' mean y over the half size (docs/rewards.md)."""
    env = gym.make(ENV_ID, shaping={"progress": 1.0}, shaping_gamma=0.9)
    env.reset(seed=0)
    s = env.unwrapped.task.state
    phi0 = s.target_pos[0, :, 1].mean() / 10.0
    _, r, _, _, info = env.step(np.zeros(3, np.float32))
    expected = 0.9 * s.target_pos[0, :, 1].mean() / 10.0 - phi0
    assert r == pytest.approx(expected) and info["reward_shaping"] == pytest.approx(expected)
    with pytest.raises(ValueError, match="fault, forfeit, progress, proximity, touch"):
        gym.make(ENV_ID, shaping={"speed": 1.0})
    with pytest.raises(ValueError, match="shaping_gamma"):
        gym.make(ENV_ID, shaping_gamma=1.5)


def test_terminates_on_fault_and_reports_it():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    up = np.array([0.0, 0.0, 1.0], np.float32)
    for _ in range(60):
        _, _, te, tr, info = env.step(up)
        if te:
            break
    assert te and not tr and info["faults"] == 1
    assert env.unwrapped.world_state()["uav_pos"][2] > 3.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(up)


def test_kinematic_uav_respects_its_limits():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    u = env.unwrapped
    u.task.state.uav_pos[0, 0] = (-9.0, -9.0, 0.0)
    speeds = []
    for _ in range(35):
        env.step(np.array([1.0, 0.0, 0.0], np.float32))
        speeds.append(np.hypot(*u.world_state()["uav_vel"][:2]))
    assert max(speeds) <= u.task.uav.max_speed_xy + 1e-9
    acc = np.diff(speeds) / 0.1
    assert acc.max() <= u.task.uav.params.max_accel_xy + 1e-6
    assert speeds[-1] > 0.9 * u.task.uav.max_speed_xy


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf]])
def test_nan_or_inf_action_raises_and_leaves_the_world_unchanged(bad):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.step(np.array([0.2, 0.2, 0.3], np.float32))
    before = env.unwrapped.world_state()
    with pytest.raises(ValueError, match="NaN or inf"):
        env.unwrapped.step(np.array(bad, np.float32))
    after = env.unwrapped.world_state()
    for k, v in before.items():
        np.testing.assert_array_equal(np.asarray(after[k]), np.asarray(v), err_msg=k)


@pytest.mark.parametrize(
    "bad, err",
    [
        (np.zeros(2), ValueError),
        (np.zeros((2, 3)), ValueError),
        ("abc", TypeError),
        ([[1, 2], [3]], ValueError),
    ],
)
def test_unreadable_action_shape_raises(bad, err):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.raises(err, match="action"):
        env.unwrapped.step(bad)


def test_out_of_range_actions_are_clipped():
    a = gym.make(ENV_ID)
    b = gym.make(ENV_ID)
    a.reset(seed=0)
    b.reset(seed=0)
    for _ in range(5):
        a.step(np.array([5.0, -7.0, 3.0], np.float32))
        b.step(np.array([1.0, -1.0, 1.0], np.float32))
    np.testing.assert_array_equal(
        a.unwrapped.world_state()["uav_pos"], b.unwrapped.world_state()["uav_pos"]
    )


def test_unknown_kwargs_and_choices_list_the_valid_ones():
    with pytest.raises(
        TypeError, match="rules, dt, uav_model, shaping, shaping_gamma, obs_frame, obs_format"
    ):
        gym.make(ENV_ID, rule="firmware")
    with pytest.raises(ValueError, match="firmware, create2, thesis, rules_text"):
        gym.make(ENV_ID, rules="fast")
    with pytest.raises(ValueError, match="kinematic"):
        gym.make(ENV_ID, uav_model="jet")
    with pytest.raises(ValueError, match="flat"):
        gym.make(ENV_ID, obs_format="image")
    with pytest.raises(ValueError, match="dt"):
        gym.make(ENV_ID, dt=0.0)


def test_options_are_used():
    from iarc_gym.rules import get_rules

    env = gym.make(ENV_ID, rules="create2", dt=0.05)
    assert env.unwrapped.rules.reverse_duration == 2.150
    assert env.unwrapped.task.dt == 0.05
    env = gym.make(ENV_ID, rules=get_rules().replace(time_limit=1.0))
    env.reset(seed=0)
    steps = 0
    tr = False
    while not tr:
        _, _, te, tr, _ = env.step(np.zeros(3, np.float32))
        steps += 1
        assert not te
    assert steps == 10


def test_same_seed_same_trajectory_bit_for_bit():
    t1, r1 = rollout(gym.make(ENV_ID), 7, 300)
    t2, r2 = rollout(gym.make(ENV_ID), 7, 300)
    t3, _ = rollout(gym.make(ENV_ID), 8, 300)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(t1, t3)


def test_render_rgb_array():
    env = gym.make(ENV_ID, render_mode="rgb_array", render_size=256)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    assert gym.make(ENV_ID).unwrapped.render() is None


def test_success_needs_four_targets_across_the_green_line():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    w = env.unwrapped.task.world
    for j in range(3):
        w.place_target(0, j, -3.0 + j, 9.99, heading=math.pi / 2)
    _, _, _, _, info = env.step(np.zeros(3, np.float32))
    assert info["herded"] == 3 and not info["is_success"]
    w.place_target(0, 3, 3.0, 9.99, heading=math.pi / 2)
    _, r, _, _, info = env.step(np.zeros(3, np.float32))
    assert info["herded"] == 4 and info["is_success"] and r == pytest.approx(2.0)
