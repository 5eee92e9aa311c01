"""The safety shield (docs: iarc_gym.agents.shield): a learned Intercept-v0 policy's
velocity command through pfpn_safe's safety filter; the shipped shielded policy."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.agents.shield import SafetyShield, check_shield
from iarc_gym.guidance import reference_velocity
from iarc_gym.planning.observation import EnvView


def _intercept(**kw):
    return gym.make("iarc_gym/Intercept-v0", layout="random", target_motion="random", **kw)


def test_check_shield_names_what_is_wrong():
    assert check_shield(None) is None and check_shield("safety") == "safety"
    with pytest.raises(ValueError, match="unknown shield 'wall'.*safety"):
        check_shield("wall")
    with pytest.raises(TypeError, match="shield must be a shield's name, got int"):
        check_shield(1)


def test_pfpn_safe_is_the_shield_on_pfpn_s_attraction():
    """pfpn_safe (docs/guidance.md) is PF-PN's attraction, saturated, through the safety
    filter: the shield on that attraction flies it, step for step."""
    env = _intercept()
    shield, view, safe = SafetyShield(env), EnvView(env), agents.make("pfpn_safe", env)
    obs, _ = env.reset(seed=3)
    turned = 0
    for _ in range(300):
        o = obs[None].astype(np.float64)
        v = view.value
        att = reference_velocity(
            v(o, "uav_pos"),
            v(o, "uav_vel"),
            v(o, "target_pos"),
            v(o, "target_vel"),
            obstacles=None,
            radii=None,
            mask=None,
            params=safe.gp,
            law="pfpn_safe",
        )
        a_att = view.to_action(att)[0]
        want = safe(obs)
        np.testing.assert_allclose(shield(obs, a_att), want, atol=1e-6)
        turned += not np.allclose(a_att, want, atol=1e-3)
        obs, _, te, tr, _ = env.step(want)
        if te or tr:
            break
    assert turned > 0  # the filter acted on some steps: the comparison is not idle


def test_a_command_into_the_nearest_obstacle_is_turned_and_a_slow_clear_one_passes():
    env = _intercept()
    shield, view = SafetyShield(env), EnvView(env)
    obs, _ = env.reset(seed=0)
    o = obs[None].astype(np.float64)
    rel = view.value(o, "obstacle_rel")[0]
    valid = view.layout.slice(o, "obstacle_valid")[0] > 0.5
    gap = np.linalg.norm(rel, axis=-1) - view.value(o, "obstacle_radius")[0]
    j = np.argmin(np.where(valid, gap, np.inf))
    assert gap[j] < 8.0  # within the stopping distance at top speed (11.4 m)
    head = rel[j] / np.linalg.norm(rel[j])
    a = np.array([head[0], head[1], 0.0], np.float32)  # 6 m/s at the obstacle's centre
    out = shield(obs, a)
    assert np.linalg.norm(out[:2]) <= np.linalg.norm(a[:2]) + 1e-6  # no speed added
    assert out[:2] @ head < 0.99 * np.linalg.norm(out[:2])  # no longer heading at it
    # 0.1 m/s away from the obstacle: a stopping distance of a few cm, nothing to veto
    slow = np.array([-0.1 * head[0] / 6.0, -0.1 * head[1] / 6.0, 0.0], np.float32)
    if gap[j] > 3.0:
        np.testing.assert_allclose(shield(obs, slow), slow, atol=1e-7)
    # batched: each row as alone
    both = shield(np.stack([obs, obs]), np.stack([a, slow]))
    np.testing.assert_allclose(both, [out, shield(obs, slow)], atol=1e-7)


def test_the_shield_refuses_bad_input_and_other_envs():
    env = _intercept()
    shield = SafetyShield(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        shield(obs, np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"action has shape \(2,\); expected \(3,\)"):
        shield(obs, np.zeros(2))
    with pytest.raises(ValueError, match="observation has shape"):
        shield(obs[:-1], np.zeros(3))
    with pytest.raises(TypeError, match="params must be SafetyParams"):
        SafetyShield(env, params={"margin": 1.0})
    with pytest.raises(ValueError, match="reads Intercept-v0's obstacles"):
        SafetyShield(gym.make("iarc_gym/Mission7a-v0"))


pytest.importorskip("stable_baselines3")


def test_the_shipped_shielded_policy_is_the_network_through_the_shield():
    env = _intercept()
    pol = agents.make("ppo_intercept_shielded", env)
    assert pol.card["shield"] == "safety" and pol.card["imitation"]["expert"] == "pfpn_safe"
    shield = SafetyShield(env)
    obs, _ = env.reset(seed=7)
    for _ in range(50):
        raw = pol.model.predict(pol._norm_obs(obs[None]), deterministic=True)[0][0]
        np.testing.assert_allclose(pol(obs), shield(obs, raw), atol=1e-6)
        obs, _, te, tr, _ = env.step(pol(obs))
        if te or tr:
            break


def _fly(pol, venv, seeds):
    obs, _ = venv.reset(seed=seeds)
    done = np.zeros(len(seeds), bool)
    outcome = [None] * len(seeds)
    while not done.all():
        obs, _, te, tr, info = venv.step(pol(obs))
        for i in np.flatnonzero((te | tr) & ~done):
            done[i] = True
            outcome[i] = (bool(info["is_success"][i]), float(info["min_clearance"][i]))
    return outcome


def test_the_shield_saves_the_runs_its_network_loses_on_an_obstacle():
    """Development seeds on which the shipped network alone touches an obstacle (a few cm
    of penetration): behind the shield it reaches the target with clearance left."""
    seeds = [4, 12]
    venv = gym.make_vec(
        "iarc_gym/Intercept-v0",
        num_envs=len(seeds),
        vectorization_mode="vector_entry_point",
        layout="random",
        target_motion="random",
    )
    shielded = agents.make("ppo_intercept_shielded", venv)
    bare = agents.make("ppo_intercept_shielded", venv)
    bare.shield = None
    lost = _fly(bare, venv, seeds)
    saved = _fly(shielded, venv, seeds)
    assert not any(ok for ok, _ in lost) and all(c < 0 for _, c in lost)
    assert all(ok for ok, _ in saved) and all(c > 0 for _, c in saved)
