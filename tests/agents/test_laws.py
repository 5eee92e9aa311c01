"""Every registered policy on Mission7a-v0 and Intercept-v0, single and vector."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from extras import make_policy

import iarc_gym  # noqa: F401
from iarc_gym import agents
from iarc_gym.agents.laws import POLICY_LAWS
from iarc_gym.sim.intercept import Outcome

GUIDANCE = ("khatib", "pf", "pf_scaled", "pfpn_unscaled", "pfpn", "true_pn", "pfpn_safe")
M7 = "iarc_gym/Mission7a-v0"
IC = "iarc_gym/Intercept-v0"


def test_names_list_the_guidance_laws():
    for name in GUIDANCE:
        assert name in agents.names()
    assert set(POLICY_LAWS) <= set(agents.names())


@pytest.mark.parametrize("env_id", [M7, IC])
def test_the_policies_of_each_env(env_id):
    names = agents.names(env_id)
    assert "x8_pd" not in names and "pfpn" in names


@pytest.mark.parametrize("env_id, name", [(e, n) for e in (M7, IC) for n in agents.names(e)])
def test_every_policy_runs_single_and_vector(env_id, name):
    env = gym.make(env_id)
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    pol = make_policy(name, env)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        a = pol(obs)
        assert a.shape == (3,) and env.action_space.contains(a), name
        obs, *_ = env.step(a)
    vpol = agents.make(name, venv)
    vobs, _ = venv.reset(seed=0)
    for _ in range(5):
        a = vpol(vobs)
        assert a.shape == (3, 3) and venv.action_space.contains(a), name
        vobs, *_ = venv.step(a)
    env.close()
    venv.close()


def test_guidance_policies_reject_other_envs_and_bad_observations():
    env = gym.make("iarc_gym/X8Velocity-v0")
    with pytest.raises(TypeError, match="Intercept-v0 and Mission7a-v0"):
        agents.make("pfpn", env)
    pol = agents.make("pfpn", gym.make(IC))
    with pytest.raises(ValueError, match="size"):
        pol(np.zeros(7, np.float32))


def test_pfpn_rendezvous_in_the_open():
    env = gym.make(IC, layout="random", density=0.0)
    pol = agents.make("pfpn", env)
    obs, info = env.reset(seed=0)
    for _ in range(1000):
        obs, r, te, tr, info = env.step(pol(obs))
        if te or tr:
            break
    assert info["is_success"] and info["outcome"] == Outcome.RENDEZVOUS
    assert info["contact_speed"] < 1.0


def test_pfpn_touches_a_target_in_mission7a():
    env = gym.make(M7)
    pol = agents.make("pfpn", env)
    obs, info = env.reset(seed=0)
    for _ in range(600):
        obs, r, te, tr, info = env.step(pol(obs))
        if info["touches"] > 0 or te or tr:
            break
    assert info["touches"] > 0 and info["faults"] == 0


@pytest.mark.parametrize("layout", ["los_obstacle", "goal_near_obstacle"])
def test_pfpn_safe_meets_the_target_where_pfpn_fails(layout):
    venv = gym.make_vec(IC, num_envs=2, vectorization_mode="vector_entry_point", layout=layout)
    pols = [agents.make(name, venv) for name in ("pfpn", "pfpn_safe")]
    obs, _ = venv.reset(seed=0)
    first = np.zeros(2, np.int64)
    for _ in range(400):
        act = np.stack([pols[i](obs[i]) for i in range(2)])
        obs, _, te, tr, info = venv.step(act)
        first = np.where((first == 0) & (te | tr), info["outcome"], first)
        if (first != 0).all():
            break
    assert first[0] != Outcome.RENDEZVOUS  # pfpn: obstacle contact or a local minimum
    assert first[1] == Outcome.RENDEZVOUS
