"""The greedy planner: observations only, every face, no faults, and it herds."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.evaluation.run import mission7a_episodes
from iarc_gym.multiagent import mission7b_v0


def test_the_vector_env_gets_the_single_envs_actions():
    venv = gym.make_vec(
        "iarc_gym/Mission7a-v0", num_envs=3, vectorization_mode="vector_entry_point"
    )
    pol_v = agents.make("planner", venv)
    singles = [gym.make("iarc_gym/Mission7a-v0") for _ in range(3)]
    pols = [agents.make("planner", e) for e in singles]
    obs, _ = venv.reset(seed=[3, 4, 5])
    so = [e.reset(seed=s)[0] for e, s in zip(singles, [3, 4, 5], strict=True)]
    for _ in range(150):
        a = pol_v(obs)
        for i, (e, p) in enumerate(zip(singles, pols, strict=True)):
            ai = p(so[i])
            np.testing.assert_allclose(a[i], ai, atol=1e-6)
            so[i] = e.step(ai)[0]
        obs, *_ = venv.step(a)
        np.testing.assert_allclose(obs, np.stack(so), atol=1e-6)


def test_it_flies_either_side_of_mission7b():
    env = mission7b_v0.parallel_env()
    pols = {a: agents.make("planner", env) for a in env.possible_agents}
    obs, _ = env.reset(seed=1)
    for _ in range(600):
        obs, _, te, tr, info = env.step({a: pols[a](o) for a, o in obs.items()})
        if any(te.values()) or any(tr.values()):
            break
    assert all(info[a]["faults"] == 0 for a in info)
    assert sum(info[a]["touches"] for a in info) > 0


def test_it_refuses_an_env_it_cannot_fly():
    from iarc_gym.planning import GreedyPlanner

    with pytest.raises(TypeError, match="Mission7a-v0"):
        GreedyPlanner(gym.make("iarc_gym/Intercept-v0"))
    with pytest.raises(TypeError, match="Mission7a-v0"):
        agents.make("planner", gym.make("iarc_gym/X8Velocity-v0"))


def test_no_faults_and_more_herded_than_hovering_on_development_seeds():
    seeds = list(range(100, 108))  # development seeds, never the evaluation set
    plan = mission7a_episodes("planner", seeds, batch=8)
    hover = mission7a_episodes("hover", seeds, batch=8)
    assert all(r.faults == 0 for r in plan)
    assert np.mean([r.herded for r in plan]) > np.mean([r.herded for r in hover]) + 0.5
    assert np.mean([r.score for r in plan]) > np.mean([r.score for r in hover])


def test_with_the_camera_it_searches_at_height_and_reads_the_shared_clock():
    env = gym.make("iarc_gym/Mission7a-v0", obs_mode="perception", camera_size=(64, 48))
    pol = agents.make("planner", env)
    assert pol.camera and pol.p.skills.cruise_altitude == pol.p.search_altitude
    obs, _ = env.reset(seed=5)
    heights = []
    for _ in range(120):
        obs, _, te, tr, info = env.step(pol(obs))
        heights.append(env.unwrapped.world_state()["uav_pos"][2])
    assert info["faults"] == 0 and max(heights) > 0.9 * pol.p.search_altitude
