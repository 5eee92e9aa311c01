"""Mission7aMacro-v0: one decision per planner skill."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from iarc_gym.envs.mission7a_macro import MacroParams

ENV_ID = "iarc_gym/Mission7aMacro-v0"


def test_the_gymnasium_checker_passes():
    env = gym.make(ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space == gym.spaces.Discrete(21)


def test_the_sb3_checker_passes():
    checker = pytest.importorskip("stable_baselines3.common.env_checker")
    checker.check_env(gym.make(ENV_ID).unwrapped)


def test_a_touch_turns_its_target_clockwise_by_the_touch_angle():
    env = gym.make(ENV_ID, airborne=True, macro=MacroParams(replan=None))
    obs, _ = env.reset(seed=2)
    ru = env.unwrapped.task.rules
    ws0 = env.unwrapped.world_state()
    # slot 0 is the nearest target in play
    j = int(np.argmin(np.hypot(*(ws0["target_pos"] - ws0["uav_pos"][:2]).T)))
    h0 = ws0["target_heading"][j]
    obs, r, te, tr, info = env.step(0)
    ws = env.unwrapped.world_state()
    assert info["touches"] >= 1 and info["faults"] == 0 and not te
    assert ws["target_mode"][j] == 0  # the skill ends once the spin has ended
    turned = np.mod(h0 - ws["target_heading"][j], 2 * np.pi)
    # one touch per contact, each pi/4; the noise turns (up to 0.65 rad) may add to it
    k = info["touches"]
    assert abs(turned - k * ru.touch_angle) < 0.7 or abs(turned - 2 * np.pi) < 0.7
    assert 0 < info["skill_seconds"] <= MacroParams().touch_cap + 1e-9


def test_a_skill_ends_at_the_next_decision_and_going_on_with_it_finishes_it():
    """With the default ``replan`` a decision lasts at most that long; choosing the same
    touch again goes on with it until the target has been touched and has spun, as the
    whole skill does at once with ``replan=None``."""
    replan = MacroParams().replan
    env = gym.make(ENV_ID, airborne=True)
    whole = gym.make(ENV_ID, airborne=True, macro={"replan": None})
    env.reset(seed=2)
    whole.reset(seed=2)
    ws0 = env.unwrapped.world_state()
    j = int(np.argmin(np.hypot(*(ws0["target_pos"] - ws0["uav_pos"][:2]).T)))
    _, _, _, _, one = whole.step(0)
    seconds, decisions, touched = 0.0, 0, False
    while not (touched and env.unwrapped.world_state()["target_mode"][j] == 0):
        _, _, te, _, info = env.step(0)  # slot 0 stays this target while it is the nearest
        assert info["skill_seconds"] <= replan + 1e-9 and not te
        seconds += info["skill_seconds"]
        decisions += 1
        touched = touched or info["touches"] >= 1
    assert decisions > 1 and info["touches"] == one["touches"]
    assert seconds == pytest.approx(one["skill_seconds"], abs=2 * replan)


def test_a_wait_lasts_its_time_and_masks_name_the_targets_in_play():
    env = gym.make(ENV_ID, macro=MacroParams(replan=None))
    env.reset(seed=1)
    _, _, _, _, info = env.step(20)
    assert info["skill_seconds"] == pytest.approx(MacroParams().wait_time)
    env = gym.make(ENV_ID)
    env.reset(seed=1)
    _, _, _, _, info = env.step(20)
    assert info["skill_seconds"] == pytest.approx(MacroParams().replan)
    m = env.unwrapped.action_masks()
    assert m.shape == (21,) and m.all()
    env.unwrapped.task.inner.state.target_in_play[0, :3] = False
    m = env.unwrapped.action_masks()
    np.testing.assert_array_equal(m[:10], [True] * 7 + [False] * 3)
    np.testing.assert_array_equal(m[10:20], [True] * 7 + [False] * 3)
    assert m[20]


def test_curriculum_options():
    env = gym.make(
        ENV_ID,
        n_targets=3,
        n_obstacles=0,
        airborne=True,
        time_limit=30.0,
        max_faults=3,
        macro=MacroParams(replan=None),
    )
    obs, _ = env.reset(seed=0)
    t = env.unwrapped.task
    assert env.action_space == gym.spaces.Discrete(7)
    assert t.rules.n_targets == 3 and t.rules.n_obstacles == 0 and t.rules.max_faults == 3
    assert env.unwrapped.world_state()["uav_pos"][2] == pytest.approx(
        MacroParams().skills.cruise_altitude
    )
    steps, tr = 0, False
    while not tr:
        obs, _, te, tr, info = env.step(6)
        steps += 1
        assert not te
    assert info["time"] == pytest.approx(30.0) and steps == 15


def test_the_vector_env_matches_single_envs_and_masks_per_world():
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    singles = [gym.make(ENV_ID) for _ in range(3)]
    obs, _ = venv.reset(seed=[5, 6, 7])
    so = [e.reset(seed=s)[0] for e, s in zip(singles, [5, 6, 7], strict=True)]
    np.testing.assert_array_equal(obs, np.stack(so))
    rng = np.random.default_rng(0)
    for _ in range(6):
        a = rng.integers(0, 21, 3)
        obs, r, *_ = venv.step(a)
        for i, e in enumerate(singles):
            o, ri, *_ = e.step(int(a[i]))
            np.testing.assert_array_equal(obs[i], o)
            assert r[i] == ri
    assert venv.action_masks().shape == (3, 21)


@pytest.mark.parametrize("bad", [21, -1, 2.5])
def test_bad_actions_are_named(bad):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="n_targets"):
        gym.make(ENV_ID, n_targets=11)
    with pytest.raises(TypeError, match="airborne"):
        gym.make(ENV_ID, airborne="yes")
    with pytest.raises(ValueError, match="touch_cap"):
        MacroParams(touch_cap=0.0)
    with pytest.raises(ValueError, match="replan"):
        MacroParams(replan=-1.0)
    with pytest.raises(ValueError, match="replan_s"):
        gym.make(ENV_ID, macro={"replan_s": 1.0})
    with pytest.raises(TypeError, match="macro"):
        gym.make(ENV_ID, macro=0.5)
    with pytest.raises(ValueError, match="macro.skills has unknown SkillParams fields"):
        gym.make(ENV_ID, macro={"skills": {"cruise": 1.0}})
    env = gym.make(ENV_ID, macro={"replan": 1.0, "skills": {"cruise_altitude": 1.2}})
    assert env.unwrapped.task.p.replan == 1.0
    assert env.unwrapped.task.p.skills.cruise_altitude == 1.2


def test_maskable_ppo_trains_on_the_sb3_adapter():
    sb3_contrib = pytest.importorskip("sb3_contrib")
    from sb3_contrib.common.maskable.utils import get_action_masks

    from iarc_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(ENV_ID, num_envs=4, seed=0, time_limit=60.0)
    masks = get_action_masks(venv)
    assert masks.shape == (4, 21)
    model = sb3_contrib.MaskablePPO(
        "MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu"
    )
    model.learn(64)
    assert model.num_timesteps >= 64
