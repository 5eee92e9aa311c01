"""The greedy planner: observations only, every face, no faults, and it herds."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.evaluation.run import mission7a_episodes
from iarc_gym.multiagent import mission7b_v0
from iarc_gym.planning import PlannerParams
from iarc_gym.rules import get_rules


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


@pytest.mark.parametrize("preset", ["firmware", "create2", "thesis", "rules_text"])
def test_the_planners_times_follow_the_rules_it_flies(preset):
    ru = get_rules(preset)
    p = PlannerParams()
    spin = 0.0 if ru.instant_turns else 1.0
    assert p.leg_time(ru) == pytest.approx(ru.reverse_period - spin * ru.reverse_duration)
    assert p.touch_time(ru) == pytest.approx(p.touch_overhead + spin * ru.touch_duration)
    assert p.block_time(ru) == pytest.approx(p.block_overhead + spin * ru.reverse_duration)
    longer = ru.replace(reverse_period=30.0, reverse_duration=3.0, touch_duration=0.75)
    assert p.leg_time(longer) == pytest.approx(30.0 - 3.0 * spin)
    assert p.touch_time(longer) == pytest.approx(p.touch_overhead + 0.75 * spin)


def test_on_thesis_rules_it_climbs_off_the_plate_after_each_touch():
    """Instant turns show no spin: the UAV must leave the plate after a touch (on it,
    latched, it would ride the target and never touch it again). Blocks aside: a block
    that lands on its target's plate waits there for the reversal."""
    env = gym.make("iarc_gym/Mission7a-v0", rules="thesis")
    pol = agents.make("planner", env)
    obs, _ = env.reset(seed=5001)  # a development seed
    on, longest = 0, 0
    for _ in range(1500):
        a = pol(obs)
        obs, _, te, tr, info = env.step(a)
        latched = env.unwrapped.world_state()["uav_touch_latch"].any()
        on = on + 1 if latched and not pol.blocking[0] else 0
        longest = max(longest, on)
        if te or tr:
            break
    assert info["touches"] >= 10 and info["faults"] == 0
    assert longest * env.unwrapped.dt <= 1.0


def test_on_thesis_rules_it_herds_far_more_than_hovering_on_development_seeds():
    seeds = list(range(5000, 5004))  # development seeds, never the evaluation set
    plan = mission7a_episodes("planner", seeds, rules="thesis", batch=4)
    hover = mission7a_episodes("hover", seeds, rules="thesis", batch=4)
    assert all(r.faults == 0 for r in plan)
    assert np.mean([r.herded for r in plan]) >= 6.0
    assert np.mean([r.herded for r in plan]) > np.mean([r.herded for r in hover]) + 3.0
    assert np.mean([r.lost for r in plan]) <= np.mean([r.lost for r in hover])


def _camera_obs(pol, obs, t, uav, tracks):
    """``obs`` (one observation) with the UAV at ``uav`` (m), ``t`` s elapsed, the
    obstacles in the far corners and only ``tracks`` {slot: (pos m, heading, seen)}."""
    lay, ru = pol.view.layout, pol.rules
    o = np.array(obs, np.float64)[None].copy()

    def put(name, value):
        lay.slice(o, name)[...] = np.asarray(value, float) / np.asarray(lay.field(name).scale)

    n = lay.field("target_in_play").shape[0]
    put("uav_pos", uav)
    put("uav_vel", np.zeros(3))
    put("time_left", np.full(lay.field("time_left").shape, ru.time_limit - t))
    corners = np.array([[-9.0, -9.0], [9.0, -9.0], [-9.0, 9.0], [9.0, 9.0]])
    put("obstacle_pos", corners[: lay.field("obstacle_pos").shape[0]])
    pos, head = np.zeros((n, 2)), np.zeros((n, 2))
    play, seen = np.zeros(n), np.zeros(n)
    for j, (p, h, s) in tracks.items():
        pos[j], head[j], play[j], seen[j] = p, h, 1.0, float(s)
    put("target_pos", pos)
    put("target_heading", head)
    put("target_in_play", play)
    put("target_seen", seen)
    return o


def test_with_the_camera_it_looks_for_a_remembered_target_from_cruise_height():
    env = gym.make("iarc_gym/Mission7a-v0", obs_mode="perception", camera_size=(64, 48))
    pol = agents.make("planner", env)
    obs, _ = env.reset(seed=5)
    z = 1.0  # above the plates, below cruise height
    # seen heading east (a turn is needed), right below: the UAV descends to touch it
    o = _camera_obs(pol, obs, 2.0, [2.0, 0.0, z], {0: ([2.0, 0.0], [1.0, 0.0], True)})
    v = pol.command(o)
    assert pol.target[0] == 0 and v[0, 2] < 0
    # its track ended 5 s ago: the memory drove it on, and the UAV, right above where it
    # should be, climbs toward cruise height to find it instead of descending blind
    x = 2.0 + 5.0 * pol.rules.target_speed
    pol.command(_camera_obs(pol, obs, 6.9, [-5.0, -5.0, z], {}))  # elsewhere till then
    o = _camera_obs(pol, obs, 7.0, [x, 0.0, z], {})
    v = pol.command(o)
    assert pol.memory.alive[0, 0] and pol.target[0] == 0
    np.testing.assert_allclose(pol.memory.pos[0, 0], [x, 0.0])
    assert v[0, 2] > 0
