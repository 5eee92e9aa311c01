"""X8VelocityEnv: API checks, bad actions, hover, termination and determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from extras import needs
from gymnasium.utils.env_checker import check_env

from iarc_gym.envs.x8_velocity import X8VelocityEnv


@pytest.mark.parametrize("mode", ["attitude", "rotor_speeds"])
def test_gymnasium_check_env(mode):
    check_env(X8VelocityEnv(action_mode=mode), skip_render_check=True)


@pytest.mark.parametrize("mode", ["attitude", "rotor_speeds"])
def test_sb3_check_env(mode):
    sb3_checker = needs("stable_baselines3.common.env_checker")
    sb3_checker.check_env(X8VelocityEnv(action_mode=mode), warn=True)


@pytest.mark.parametrize(
    "bad, err",
    [
        ([np.nan, 0, 0, 0], ValueError),
        ([0, np.inf, 0, 0], ValueError),
        ([0, 0, 0], ValueError),
        ([[0, 0], [0, 0, 0]], ValueError),
        ("abc", TypeError),
    ],
)
def test_bad_actions_raise(bad, err):
    env = X8VelocityEnv()
    env.reset(seed=0)
    before = env.world_state()
    with pytest.raises(err):
        env.step(bad)
    after = env.world_state()
    assert all(np.array_equal(after[k], v) for k, v in before.items())
    env.step(env.hover_action.astype(np.float32))  # the env still steps
    assert env.world_state()["time"] > before["time"]


def test_bad_arguments_raise():
    with pytest.raises(ValueError):
        X8VelocityEnv(action_mode="velocity")
    with pytest.raises(ValueError):
        X8VelocityEnv(dt=-0.1)
    with pytest.raises(ValueError):
        X8VelocityEnv(start_altitude=30.0)
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(ValueError, match="hold_fraction"):
            X8VelocityEnv(hold_fraction=bad)


def test_hover_action_hovers_and_truncates():
    env = X8VelocityEnv(episode_seconds=5.0)
    obs, info = env.reset(seed=1)
    task = env.unwrapped.task
    task.vel[:] = 0.0
    task.extra[0, :2] = 0.0
    steps, term, trunc = 0, False, False
    while not (term or trunc):
        obs, r, term, trunc, info = env.step(env.hover_action.astype(np.float32))
        steps += 1
        assert {"reward_alive", "reward_tracking", "reward_control", "reward_crash"} <= set(info)
        assert r == pytest.approx(sum(info[k] for k in info if k.startswith("reward_")))
    assert trunc and not term and steps == 100
    assert abs(info["pos"][2] - task.start_altitude) < 0.01


def test_rotor_mode_flip_terminates():
    env = X8VelocityEnv(action_mode="rotor_speeds")
    env.reset(seed=2)
    a = np.array([-1, 1, 1, -1], np.float32)  # left rotors full, right stopped: rolls over
    for _ in range(100):
        _, r, term, trunc, info = env.step(a)
        if term:
            break
    assert term and info["tilted"] and info["reward_crash"] < 0


def test_same_seed_same_episode():
    runs = []
    for _ in range(2):
        env = X8VelocityEnv()
        obs, _ = env.reset(seed=5)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(50):
            obs, *_ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
            out.append(obs)
        runs.append(np.array(out))
    assert np.array_equal(runs[0], runs[1])


def test_setpoint_resampled_on_schedule():
    env = X8VelocityEnv(setpoint_period=1.0)
    _, info = env.reset(seed=3)
    refs = [info["v_ref"]]
    for _ in range(40):
        _, _, _, _, info = env.step(env.hover_action.astype(np.float32))
        refs.append(info["v_ref"])
    changes = sum(not np.array_equal(a, b) for a, b in zip(refs, refs[1:], strict=False))
    assert changes == 2
    assert all(math.hypot(v[0], v[1]) <= env.unwrapped.task.max_setpoint_xy for v in refs)


def test_vector_env_equals_single_envs_and_autoresets():
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    import iarc_gym  # noqa: F401

    n, steps = 3, 120
    venv = gym.make_vec(
        "iarc_gym/X8Velocity-v0", num_envs=n, vectorization_mode="vector_entry_point"
    )
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    acts[:, 2] = venv.unwrapped.task.hover_action  # world 2 hovers: a long episode
    obs, _ = venv.reset(seed=[4, 5, 6])
    vobs, vrew, ends = [obs], [], [steps] * n
    for t in range(steps):
        obs, r, te, tr, info = venv.step(acts[t])
        assert info["reward_alive"].shape == (n,)
        vobs.append(obs)
        vrew.append(r)
        for i in np.flatnonzero(te | tr):
            ends[i] = min(ends[i], t + 1)
    vobs, vrew = np.array(vobs), np.array(vrew)
    assert min(ends) < steps  # random actions crash at least one vehicle
    for i, seed in enumerate([4, 5, 6]):
        env = X8VelocityEnv()
        o, _ = env.reset(seed=seed)
        assert np.array_equal(o, vobs[0, i])
        for t in range(ends[i]):
            o, r, *_ = env.step(acts[t, i])
            assert np.array_equal(o, vobs[t + 1, i]) and r == vrew[t, i]
    i = int(np.argmin(ends))
    if ends[i] < steps:  # the step after the end resets that world: reward 0
        assert vrew[ends[i], i] == 0.0


def test_unknown_argument_lists_the_valid_ones():
    with pytest.raises(TypeError, match="episode_seconds"):
        X8VelocityEnv(episode_secs=3.0)


def _setpoints(seed, **kw):
    env = X8VelocityEnv(setpoint_period=0.5, **kw)
    _, info = env.reset(seed=seed)
    refs = [info["v_ref"]]
    for _ in range(200):
        _, _, _, _, info = env.step(env.hover_action.astype(np.float32))
        refs.append(info["v_ref"])
    return np.array(refs[::10])  # one per setpoint: 10 steps of 0.05 s


def test_hold_fraction_makes_that_share_of_the_setpoints_zero():
    """``hold_fraction`` of the drawn setpoints are zero (hover holds); 0 keeps every
    seed's setpoints as they were, 1 makes them all zero."""
    zero = [np.all(r == 0.0) for s in range(20) for r in _setpoints(s, hold_fraction=0.4)]
    assert 0.3 < np.mean(zero) < 0.5  # 420 setpoints
    assert not any(np.all(r == 0.0) for r in _setpoints(5))
    assert np.array_equal(_setpoints(5), _setpoints(5, hold_fraction=0.0))
    assert np.all(_setpoints(5, hold_fraction=1.0) == 0.0)
