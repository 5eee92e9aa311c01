"""mission7b_v0: PettingZoo conformance, mirror symmetry, collisions, determinism, bad input."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from extras import needs
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
)

from iarc_gym.multiagent import AGENTS, Mission7bMatches, mission7b_v0


def test_parallel_api():
    parallel_api_test(mission7b_v0.parallel_env(), num_cycles=300)


def test_parallel_seed():
    parallel_seed_test(lambda: mission7b_v0.parallel_env())


def test_aec_api():
    api_test(mission7b_v0.env(), num_cycles=200)


def test_render():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        render_test(lambda render_mode=None: mission7b_v0.env(render_mode=render_mode))


def test_max_cycles():
    max_cycles_test(mission7b_v0)


def test_metadata_agents_and_spaces():
    env = mission7b_v0.parallel_env()
    assert env.metadata["name"] == "mission7b_v0"
    assert env.possible_agents == ["uav_0", "uav_1"]
    assert env.observation_space("uav_0") is env.observation_space("uav_0")
    obs, infos = env.reset(seed=0)
    assert obs["uav_0"].shape == (121,) and env.state().shape == env.state_space.shape
    np.testing.assert_array_equal(env.state(), obs["uav_0"])
    with pytest.raises(KeyError, match="uav_0"):
        env.observation_space("uav_2")


def test_each_agent_sees_itself_at_the_start_of_its_own_frame():
    env = mission7b_v0.parallel_env()
    obs, _ = env.reset(seed=0)
    lay = env.layout
    for a in AGENTS:
        np.testing.assert_allclose(lay.slice(obs[a], "uav_pos"), [0, -0.9, 0], atol=1e-6)
        np.testing.assert_allclose(lay.slice(obs[a], "opponent_pos"), [0, 0.9, 0], atol=1e-6)
    # the first 115 values are Mission7a-v0's layout
    import gymnasium as gym

    import iarc_gym  # noqa: F401

    o7a, _ = gym.make("iarc_gym/Mission7a-v0").reset(seed=0)
    np.testing.assert_array_equal(obs["uav_0"][:115], o7a)


def mirror(m: Mission7bMatches) -> None:
    """Turn world 0 by pi and swap the two UAVs, in place."""
    s = m.batch.state
    s.target_pos[0] *= -1
    s.target_dir[0] *= -1
    s.target_heading[0] = (s.target_heading[0] + 2 * math.pi) % (2 * math.pi) - math.pi
    s.obstacle_pos[0] *= -1
    s.obstacle_heading[0] = (s.obstacle_heading[0] + 2 * math.pi) % (2 * math.pi) - math.pi
    for arr in (s.uav_pos, s.uav_vel):
        arr[0] = arr[0, ::-1].copy()
        arr[0, :, :2] *= -1


def test_mirror_symmetry_swaps_the_observations_exactly():
    m = Mission7bMatches(1)
    m.seed(0, 3)
    m.reset()
    rng = np.random.default_rng(0)
    for _ in range(30):
        m.set_actions({a: rng.uniform(-0.3, 0.3, (1, 3)) for a in AGENTS})
        m.step()
    before = m.observe().copy()
    mirror(m)
    after = m.observe()
    np.testing.assert_array_equal(after[0], before[1])
    np.testing.assert_array_equal(after[1], before[0])


def test_mirrored_actions_give_mirrored_motion():
    a = Mission7bMatches(1)
    a.seed(0, 1)
    a.reset()
    act = {"uav_0": np.array([[0.5, 0.2, 0.3]]), "uav_1": np.array([[0.1, -0.4, 0.2]])}
    for _ in range(5):  # (uav_1 backs out of the arena after about 10 steps)
        a.set_actions(act)
        a.step()
    assert not a.left().any()
    s = a.batch.state
    # uav_1 commanded (0.1, -0.4) in its own frame: (-0.1, +0.4) in the world
    assert s.uav_vel[0, 1, 0] < 0 and s.uav_vel[0, 1, 1] > 0
    assert s.uav_vel[0, 0, 0] > 0 and s.uav_vel[0, 0, 1] > 0


def collide(mode):
    env = mission7b_v0.parallel_env(uav_collision=mode, collision_penalty=0.5)
    env.reset(seed=0)
    s = env.core.batch.state
    s.uav_pos[0, 0] = (-4.0, -8.0, 1.0)
    s.uav_pos[0, 1] = (-3.8, -8.0, 1.05)
    return env, env.step({a: np.zeros(3, np.float32) for a in AGENTS})


def test_uav_collision_faults_both_and_ends_the_match_by_default():
    env, (obs, rew, te, tr, infos) = collide("end")
    assert all(te.values()) and env.agents == []
    assert infos["uav_0"]["faults"] == 1 and infos["uav_1"]["uav_collision"]
    assert infos["uav_0"]["left"] and infos["uav_1"]["left"]


def test_uav_collision_penalty_mode_goes_on():
    env, (obs, rew, te, tr, infos) = collide("penalty")
    assert not any(te.values()) and env.agents == list(AGENTS)
    assert rew["uav_0"] == pytest.approx(-0.5) and rew["uav_1"] == pytest.approx(-0.5)
    assert infos["uav_0"]["faults"] == 0
    _, rew, _, _, _ = env.step({a: np.zeros(3, np.float32) for a in AGENTS})
    assert rew["uav_0"] == 0.0  # still in contact: counted once


def test_rewards_per_side_and_zero_sum():
    for zero_sum in (False, True):
        env = mission7b_v0.parallel_env(zero_sum=zero_sum)
        env.reset(seed=0)
        w = env.core.batch.world
        w.place_target(0, 0, 0.0, 9.99, heading=math.pi / 2)  # uav_0's green line
        _, rew, _, _, infos = env.step({a: np.zeros(3, np.float32) for a in AGENTS})
        if zero_sum:
            assert rew["uav_0"] == pytest.approx(3.0) and rew["uav_1"] == pytest.approx(-3.0)
        else:
            assert rew["uav_0"] == pytest.approx(2.0) and rew["uav_1"] == pytest.approx(-1.0)
        assert infos["uav_0"]["herded"] == 1 and infos["uav_1"]["lost"] == 1


def test_same_seed_same_match():
    def play(seed):
        env = mission7b_v0.parallel_env()
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(1)
        traj = [obs["uav_0"], obs["uav_1"]]
        for _ in range(120):  # gentle flight near the start: no fault, past the first noise
            assert env.agents
            a = {
                a: (rng.uniform(-0.05, 0.05, 3) + [0, 0, 0.1]).astype(np.float32)
                for a in env.agents
            }
            obs, *_ = env.step(a)
            traj += [obs["uav_0"], obs["uav_1"]]
        return np.array(traj)

    np.testing.assert_array_equal(play(4), play(4))
    assert not np.array_equal(play(4), play(5))


def test_bad_actions_raise_clear_errors():
    env = mission7b_v0.parallel_env()
    env.reset(seed=0)
    ok = np.zeros(3, np.float32)
    before = env.world_state()
    with pytest.raises(ValueError, match="missing action.*uav_1"):
        env.step({"uav_0": ok})
    with pytest.raises(ValueError, match="unknown agent.*uav_9"):
        env.step({"uav_0": ok, "uav_1": ok, "uav_9": ok})
    with pytest.raises(ValueError, match="uav_1 contains NaN"):
        env.step({"uav_0": ok, "uav_1": np.array([0, np.nan, 0])})
    with pytest.raises(ValueError, match="shape"):
        env.step({"uav_0": ok, "uav_1": np.zeros(5)})
    after = env.world_state()
    for k, v in before.items():
        np.testing.assert_array_equal(np.asarray(after[k]), np.asarray(v))
    with pytest.raises(TypeError, match="zero_sum"):
        mission7b_v0.parallel_env(zerosum=True)
    with pytest.raises(ValueError, match="end"):
        mission7b_v0.parallel_env(uav_collision="bounce")


@pytest.mark.parametrize("bad", ["stay", "LEAVE", 1, None])
def test_a_bad_on_fault_is_a_value_error_naming_it(bad):
    for make in (
        lambda: mission7b_v0.parallel_env(on_fault=bad),
        lambda: Mission7bMatches(2, on_fault=bad),
    ):
        with pytest.raises(ValueError, match=f"on_fault must be one of .*leave.*end.*{bad!r}"):
            make()
    assert mission7b_v0.ON_FAULT_MODES == ("leave", "end")


def fault_uav_1(**kwargs):
    """A match where uav_1 faults above the ceiling at the first step."""
    env = mission7b_v0.parallel_env(**kwargs)
    env.reset(seed=0)
    s = env.core.batch.state
    s.uav_pos[0, 1] = (4.0, 8.0, 3.5)
    out = env.step({a: np.zeros(3, np.float32) for a in AGENTS})
    return env, s, out


def test_a_uav_that_faults_leaves_and_the_other_plays_on_and_scores():
    env, s, (obs, rew, te, tr, infos) = fault_uav_1()
    assert te == {"uav_0": False, "uav_1": True} and not any(tr.values())
    assert env.agents == ["uav_0"] and set(obs) == set(rew) == set(infos) == set(AGENTS)
    # its final reward: the fault and the forfeit of the 10 targets still in play
    assert rew["uav_1"] == pytest.approx(-1.0 - 10 * 1.0) and rew["uav_0"] == 0.0
    assert infos["uav_1"]["left"] and not infos["uav_0"]["left"]
    held = s.uav_pos[0, 1].copy()
    w = env.core.batch.world
    w.place_target(0, 0, 0.0, 9.99, heading=math.pi / 2)  # out through uav_0's green line
    obs, rew, te, tr, infos = env.step({"uav_0": np.zeros(3, np.float32)})
    assert set(obs) == set(rew) == set(te) == set(tr) == set(infos) == {"uav_0"}
    assert rew["uav_0"] == pytest.approx(2.0) and infos["uav_0"]["herded"] == 1
    assert not te["uav_0"] and env.agents == ["uav_0"]
    # uav_1 kept its score (the exit is not counted against it), held at rest
    assert s.score[0, 1] == 0.0 and s.lost[0, 1] == 0
    np.testing.assert_array_equal(s.uav_pos[0, 1], held)
    assert not s.uav_vel[0, 1].any()
    # an action for the agent that left is ignored; one for the other is still needed
    env.step({"uav_0": np.zeros(3, np.float32), "uav_1": np.ones(3, np.float32)})
    np.testing.assert_array_equal(s.uav_pos[0, 1], held)
    with pytest.raises(ValueError, match="missing action.*uav_0"):
        env.step({"uav_1": np.zeros(3, np.float32)})
    # uav_0 plays to the end: its own fault ends the match
    s.uav_pos[0, 0, 2] = 3.5
    obs, rew, te, tr, infos = env.step({"uav_0": np.zeros(3, np.float32)})
    assert te == {"uav_0": True} and env.agents == []


def test_on_fault_end_ends_the_match_for_both():
    env, s, (obs, rew, te, tr, infos) = fault_uav_1(on_fault="end")
    assert te == {"uav_0": True, "uav_1": True} and env.agents == []
    assert (
        env.core.rules.fault_ends_match and not mission7b_v0.parallel_env().rules.fault_ends_match
    )
    assert rew["uav_0"] == 0.0 and rew["uav_1"] == pytest.approx(-11.0)


def test_the_api_tests_pass_with_agents_leaving():
    """PettingZoo's API tests on matches where agents leave one at a time (random
    actions fault the UAVs early: no obstacle margin, the ceiling low)."""
    from iarc_gym.rules import get_rules

    rules = get_rules("firmware").replace(ceiling=0.5, success_herded=1)
    parallel_api_test(mission7b_v0.parallel_env(rules=rules), num_cycles=400)
    api_test(mission7b_v0.env(rules=rules), num_cycles=200)
    env = mission7b_v0.parallel_env(rules=rules)
    env.reset(seed=1)
    climb = {"uav_0": np.array([0, 0, 0.1], np.float32), "uav_1": np.array([0, 0, 1.0], np.float32)}
    seen = []
    while env.agents:
        env.step({a: climb[a] for a in env.agents})
        seen.append(tuple(env.agents))
    # uav_1 reaches the ceiling first; uav_0 plays on alone, then faults too
    assert seen.count(("uav_0",)) > 10 and seen[-1] == () and ("uav_1",) not in seen


@pytest.mark.parametrize("on_fault", ["leave", "end"])
def test_same_seed_same_match_bit_for_bit_in_both_modes(on_fault):
    def play(seed):
        env = mission7b_v0.parallel_env(on_fault=on_fault, shaping=True)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        traj, rewards, alone = [], [], 0
        for t in range(400):
            if not env.agents:
                break
            a = {a: rng.uniform(-0.3, 0.3, 3).astype(np.float32) for a in env.agents}
            if t > 50 and "uav_1" in a:
                a["uav_1"][2] = 1.0  # uav_1 climbs through the ceiling
            obs, rew, te, tr, infos = env.step(a)
            alone += len(env.agents) == 1
            traj += [o.tobytes() for o in obs.values()]
            rewards += list(rew.values())
        return traj, rewards, alone, env.world_state()

    t1, r1, alone, w1 = play(7)
    t2, r2, _, w2 = play(7)
    assert t1 == t2 and r1 == r2
    for k, v in w1.items():
        assert np.array_equal(np.asarray(w2[k]), np.asarray(v), equal_nan=True), k
    assert (alone > 10) == (on_fault == "leave")
    assert play(8)[0] != t1


def test_batched_matches_follow_the_leave_rule():
    m = Mission7bMatches(2, zero_sum=True)
    for i in range(2):
        m.seed(i, 20 + i)
    m.reset()
    s = m.batch.state
    s.uav_pos[0, 1, 2] = 3.5  # match 0: uav_1 faults
    zero = np.zeros((2, 2, 3))
    m.set_actions(zero)
    m.step()
    assert m.left().tolist() == [[False, True], [False, False]]
    assert m.rewards()[0, 1] == pytest.approx(-11.0) and m.rewards()[0, 0] == pytest.approx(11.0)
    assert not m.terminated().any()
    m.batch.world.place_target(0, 0, 0.0, 9.99, heading=math.pi / 2)
    m.set_actions(np.ones((2, 2, 3)))
    m.step()
    # the seat that left: zero reward (not minus the other's), a finite observation
    assert m.rewards()[0, 1] == 0.0 and m.rewards()[0, 0] == pytest.approx(2.0)
    assert np.isfinite(m.observe()).all() and not m.terminated().any()
    assert m.info_arrays(1)["left"].tolist() == [True, False]
    s.uav_pos[0, 0, 2] = 3.5
    m.set_actions(zero)
    m.step()
    assert m.terminated().tolist() == [True, False]
    end = Mission7bMatches(2, on_fault="end")
    end.reset()
    end.batch.state.uav_pos[1, 0, 2] = 3.5
    end.set_actions(zero)
    end.step()
    assert end.terminated().tolist() == [False, True]


@pytest.mark.parametrize(
    "bad, err",
    [(np.array([0.0, np.nan, 0.0]), ValueError), (np.zeros(5), ValueError), ("fast", TypeError)],
)
def test_aec_bad_action_raises_at_its_agent_who_may_act_again(bad, err):
    env = mission7b_v0.env()
    env.reset(seed=0)
    ok = np.zeros(3, np.float32)
    assert env.agent_selection == "uav_0"
    before = env.unwrapped.world_state()
    with pytest.raises(err, match="uav_0"):
        env.step(bad)
    assert env.agent_selection == "uav_0"  # nothing was stored: uav_0 acts again
    env.step(ok)
    assert env.agent_selection == "uav_1"
    with pytest.raises(err, match="uav_1"):
        env.step(bad)
    after = env.unwrapped.world_state()
    assert all(np.array_equal(after[k], v, equal_nan=True) for k, v in before.items())
    env.step(ok)  # the cycle completes and the match steps
    assert env.agent_selection == "uav_0"
    assert env.unwrapped.world_state()["time"] > before["time"]


def test_batched_matches_equal_single_matches():
    n = 4
    m = Mission7bMatches(n)
    for i in range(n):
        m.seed(i, 100 + i)
    m.reset()
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (60, 2, n, 3)) * np.array([1, 1, 0.2])
    for t in range(60):
        m.set_actions({a: acts[t, k] for k, a in enumerate(AGENTS)})
        m.step()
    batched = m.observe().copy()
    for i in range(n):
        env = mission7b_v0.parallel_env()
        env.reset(seed=100 + i)
        for t in range(60):
            if not env.agents:
                break
            obs, *_ = env.step({a: acts[t, k, i] for k, a in enumerate(AGENTS)})
        np.testing.assert_array_equal(env.core.observe()[:, 0], batched[:, i])


def test_supersuit_parameter_sharing_ppo_trains():
    ss = needs("supersuit")
    needs("stable_baselines3")
    from stable_baselines3 import PPO

    # SuperSuit's vector env needs every agent in every step (its black_death_v3 wrapper
    # would stand in for one that left, but ends a match only when terminated and
    # truncated at once): the first fault ends the match
    env = mission7b_v0.parallel_env(shaping=True, max_cycles=64, on_fault="end")
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="stable_baselines3")
    # SuperSuit's ConcatVecEnv has no seed(): seed torch instead of passing seed=
    import torch

    torch.manual_seed(0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, verbose=0, device="cpu")
    model.learn(300)
    assert model.num_timesteps >= 256


def test_the_parallel_env_takes_exactly_the_declared_keywords():
    """The face's keywords and Mission7bMatches' (declared once, in its constructor) are
    the env's signature and all it accepts; an unknown one is named with the valid ones."""
    import inspect

    from iarc_gym.envs.faces import _OBS_KWARGS
    from iarc_gym.envs.task import keyword_names
    from iarc_gym.rules import get_rules

    declared = ["render_mode", *keyword_names(Mission7bMatches), *_OBS_KWARGS, "render_size"]
    sig = inspect.signature(mission7b_v0.Mission7bParallelEnv)
    assert list(sig.parameters) == declared
    given = dict(
        render_mode="rgb_array",
        rules="thesis",
        dt=0.05,
        uav_model="x8",
        shaping=True,
        zero_sum=True,
        uav_collision="penalty",
        collision_penalty=2.0,
        max_cycles=7,
        on_fault="end",
        obs_format="dict",
        obs_mode="truth",
        camera_size=None,
        perception=None,
        degradations=None,
        render_size=64,
    )
    assert sorted(given) == sorted(declared)  # every declared keyword is given
    env = mission7b_v0.parallel_env(**given)
    core = env.core
    thesis = get_rules("thesis").replace(uav_collision_is_fault=False, fault_ends_match=True)
    assert core.dt == 0.05 and core.rules == thesis and core.uav.name == "x8"
    assert core.zero_sum and core.uav_collision == "penalty" and core.collision_penalty == 2.0
    assert core.max_cycles == 7 and core.on_fault == "end"
    assert env.obs_format == "dict" and env.render_size == 64
    env.reset(seed=0)
    assert env.render().shape == (64, 64, 3)
    with pytest.raises(TypeError, match=r"mission7b_v0 got unknown keyword argument\(s\) 'bogus'"):
        mission7b_v0.parallel_env(bogus=1)
    with pytest.raises(TypeError, match=r"valid keyword arguments: render_mode, rules, dt.*"):
        mission7b_v0.parallel_env(num_envs=2)  # a vector face's keyword is not the env's
    for make in (mission7b_v0.env, mission7b_v0.raw_env):
        with pytest.raises(TypeError, match="'shaping_gamma'"):
            make(shaping_gamma=0.9)  # Mission7Batch's, not Mission7bMatches'
