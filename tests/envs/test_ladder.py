"""The ladder of Mission 7a (iarc_gym/envs/ladder.py): registered levels from one target
to the full mission, each pinned to its definition."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import iarc_gym  # noqa: F401  (registers the ids)
from iarc_gym import agents
from iarc_gym.envs import ladder
from iarc_gym.envs.ladder import RUNGS, base_id, rung

IDS = [r.id for r in RUNGS]
MACRO = [r.id for r in RUNGS if r.family == "Mission7aMacro"]

PINNED = {
    # id: (changes, max_episode_steps, fingerprint of Rung.definition())
    "iarc_gym/Mission7a-Herd1-v0": (
        {"n_targets": 1, "n_obstacles": 0, "time_limit": 120.0, "success_herded": 1}, 1200,
        "714e46236480d1a6ccbcd89608ef8e46d4f5fc2b306ff0e73925ed8d982dc3f7"),
    "iarc_gym/Mission7a-Herd3-v0": (
        {"n_targets": 3, "n_obstacles": 0, "time_limit": 300.0, "success_herded": 3}, 3000,
        "b733b95787daadbd26252650a6d1660cf296843d6ed58526700d646e3c930075"),
    "iarc_gym/Mission7a-Herd3Obstacles-v0": (
        {"n_targets": 3, "n_obstacles": 4, "time_limit": 300.0, "max_faults": 3,
         "success_herded": 3}, 3000,
        "de938d82913a355afde12810742e75829dd1c8899901507ea7a48f6a72d4a57b"),
    "iarc_gym/Mission7a-Herd10-v0": (
        {"n_targets": 10, "n_obstacles": 4, "time_limit": 600.0, "max_faults": 3,
         "success_herded": 9}, 6000,
        "ab3b9a00d1e0605932941ce4abde48ad779b9408b77a395a1701e0c92fd1d7ab"),
    "iarc_gym/Mission7aMacro-Herd1-v0": (
        {"n_targets": 1, "n_obstacles": 0, "time_limit": 120.0, "success_herded": 1}, 1200,
        "50439e07e0241123346a004c2b502f0351694f9d5c161e02afa384b5233e2710"),
    "iarc_gym/Mission7aMacro-Herd3-v0": (
        {"n_targets": 3, "n_obstacles": 0, "time_limit": 300.0, "success_herded": 3}, 3000,
        "4a7f322060604a192dea5011ad19ac97bd91c47c21beba15dd65aed20cce2b07"),
    "iarc_gym/Mission7aMacro-Herd3Obstacles-v0": (
        {"n_targets": 3, "n_obstacles": 4, "time_limit": 300.0, "max_faults": 3,
         "success_herded": 3}, 3000,
        "1bfc7515be5efc608cbf065aa7e340b55889d34397d0be6327e2b53810f94491"),
}  # fmt: skip
"""The definitions the ids were released with. A rung whose definition changes is a new
task: bump its version in iarc_gym/envs/ladder.py and pin the new id here (never edit
the pin of a released id; a retired id's pin stays)."""


def test_every_rung_is_registered_and_pinned():
    for r in RUNGS:  # a retired id's pin stays, as the record of what it was
        assert r.id in PINNED, (
            f"{r.id} is not pinned: add {r.id!r}: ({dict(r.changes)!r}, "
            f"{r.max_episode_steps}, {r.fingerprint()!r}) to PINNED"
        )
    assert [r.name for r in RUNGS] == ladder.rung_names()
    for r in RUNGS:
        spec = gym.spec(r.id)
        assert spec.entry_point == r.entry_point
        assert spec.vector_entry_point == r.vector_entry_point
        assert spec.max_episode_steps == r.max_episode_steps
        assert rung(r.id) is rung(r.name) is r and base_id(r.id) == r.base_id
    assert base_id("iarc_gym/Mission7a-v0") == "iarc_gym/Mission7a-v0"
    # max_episode_steps is the clock over the worlds' default step
    from iarc_gym.envs.mission7a import Mission7Batch

    assert inspect.signature(Mission7Batch).parameters["dt"].default == ladder.DEFAULT_DT
    with pytest.raises(ValueError, match="unknown rung 'Mission7a-Herd2-v0'; valid: Mission7a-"):
        rung("Mission7a-Herd2-v0")


@pytest.mark.parametrize("r", RUNGS, ids=IDS)
def test_a_rung_is_pinned_to_its_definition_and_a_change_needs_a_new_version(r):
    changes, steps, fingerprint = PINNED[r.id]
    now = r.definition()
    got = (dict(r.changes), r.max_episode_steps, r.fingerprint())
    assert got == (changes, steps, fingerprint), (
        f"the definition of {r.id} changed (now {json.dumps(now, sort_keys=True)}): a changed "
        f"rung is a new task, so bump its version in iarc_gym/envs/ladder.py "
        f"(-v{r.version} -> -v{r.version + 1}) and pin the new id in tests/envs/test_ladder.py"
    )


@pytest.mark.parametrize("field,value", [("time_limit", 90.0), ("n_targets", 2), ("max_faults", 2)])
def test_any_change_of_a_definition_changes_its_fingerprint(field, value):
    r = RUNGS[0]
    changes = tuple((k, v) for k, v in r.changes if k != field) + ((field, value),)
    steps = math.ceil(dict(changes)["time_limit"] / ladder.DEFAULT_DT - 1e-9)
    other = dataclasses.replace(r, changes=changes, max_episode_steps=steps)
    assert other.fingerprint() != r.fingerprint()
    # the description is documentation, not the task
    assert dataclasses.replace(r, description="x").fingerprint() == r.fingerprint()


def test_bad_rungs_are_refused_naming_the_field():
    r = RUNGS[0]
    with pytest.raises(ValueError, match=r"unknown MissionRules fields \['n_robots'\]"):
        dataclasses.replace(r, changes=(("n_robots", 2),))
    with pytest.raises(ValueError, match="max_episode_steps 100 is not the clock over 0.1 s"):
        dataclasses.replace(r, max_episode_steps=100)
    with pytest.raises(ValueError, match="success_herded"):  # MissionRules' own check
        dataclasses.replace(r, changes=(("n_targets", 1), ("success_herded", 2)))
    with pytest.raises(ValueError, match="Rung.family"):
        dataclasses.replace(r, family="Mission7b")
    with pytest.raises(ValueError, match="Rung.version"):
        dataclasses.replace(r, version=-1)


@pytest.mark.parametrize("r", RUNGS, ids=IDS)
def test_the_world_is_the_rungs(r):
    env = gym.make(r.id)
    u = env.unwrapped
    ru = u.rules
    assert type(u).__name__ == f"{r.stem}Env" and r.id in type(u).__doc__
    for k, v in r.changes:
        assert getattr(ru, k) == v
    assert ru.name == f"firmware/{r.level}"
    env.reset(seed=3)
    ws = u.world_state()
    assert ws["target_pos"].shape == (ru.n_targets, 2)
    assert ws["obstacle_pos"].shape == (ru.n_obstacles, 2)
    n = ru.n_targets
    if r.family == "Mission7aMacro":
        assert env.action_space == gym.spaces.Discrete(2 * n + 1)
        assert u.action_masks().shape == (2 * n + 1,)
    else:
        assert u.layout.slice(np.zeros(u.layout.size), "target_pos").size == 2 * n


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_env_checker_passes_without_warnings(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    relevant = [
        w for w in caught if "iarc_gym" in str(w.filename) or "env_checker" in str(w.filename)
    ]
    assert not relevant, [str(w.message) for w in relevant]


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_env_checker_passes(env_id):
    checker = pytest.importorskip("stable_baselines3.common.env_checker")
    checker.check_env(gym.make(env_id), warn=True)


def _actions(env_id, rng, n):
    """n actions: uniform velocity commands, or uniform macro actions."""
    if env_id in MACRO:
        return rng.integers(0, 2 * rung(env_id).rules().n_targets + 1, n)
    return rng.uniform(-0.6, 0.6, (n, 3)).astype(np.float32)


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if te or tr:
            obs, _ = env.reset()
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_run_bit_for_bit_and_another_seed_differs(env_id):
    steps = 12 if env_id in MACRO else 200
    a = _actions(env_id, np.random.default_rng(0), steps)
    t1, r1 = _rollout(gym.make(env_id), 7, a)
    t2, r2 = _rollout(gym.make(env_id), 7, a)
    t3, _ = _rollout(gym.make(env_id), 8, a)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(t1, t3)


@pytest.mark.parametrize("env_id", IDS)
def test_the_native_vector_env_runs_each_world_as_the_single_env(env_id):
    r = rung(env_id)
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    assert type(venv).__name__ == f"{r.stem}VectorEnv"
    assert venv.max_episode_steps == r.max_episode_steps
    steps = 6 if env_id in MACRO else 60
    a = np.stack([_actions(env_id, np.random.default_rng(i), steps) for i in range(3)], 1)
    obs, _ = venv.reset(seed=[11, 12, 13])
    got, ended = [obs], np.full(3, steps + 1)
    for k in range(steps):
        obs, _, te, tr, _ = venv.step(a[k])
        got.append(obs)
        ended = np.where((te | tr) & (ended > steps), k + 1, ended)
    got = np.array(got)
    for i in range(3):  # up to the end of the world's first episode
        want, _ = _rollout(gym.make(env_id), 11 + i, a[:, i])
        np.testing.assert_array_equal(got[: ended[i] + 1, i], want[: ended[i] + 1])
    assert ended.min() > min(10, steps)


def test_the_clock_truncates_at_max_episode_steps():
    r = rung("Mission7a-Herd1-v0")
    env = gym.make(r.id)  # the UAV stays on the floor; on seed 0 the target stays in
    env.reset(seed=0)
    steps, tr = 0, False
    while not tr and steps <= r.max_episode_steps:
        _, _, te, tr, info = env.step(np.zeros(3, np.float32))
        steps += 1
        assert not te
    assert steps == r.max_episode_steps and info["time"] == pytest.approx(120.0)
    assert info["herded"] == info["lost"] == 0


def test_rules_is_the_base_the_changes_apply_to():
    env = gym.make("iarc_gym/Mission7a-Herd1-v0", rules="thesis")
    ru = env.unwrapped.rules
    assert ru.instant_turns and ru.n_targets == 1 and ru.time_limit == 120.0
    assert ru.name == "thesis/Herd1"
    custom = iarc_gym.get_rules("firmware").replace(target_speed=0.3)
    ru = gym.make("iarc_gym/Mission7aMacro-Herd3-v0", rules=custom).unwrapped.task.rules
    assert ru.target_speed == 0.3 and ru.n_targets == 3 and ru.n_obstacles == 0
    with pytest.raises(ValueError, match="unknown rules preset 'nope'"):
        gym.make("iarc_gym/Mission7a-Herd3-v0", rules="nope")


@pytest.mark.parametrize(
    "env_id,n",
    [
        ("iarc_gym/Mission7a-Herd1-v0", 1),
        ("iarc_gym/Mission7a-Herd3-v0", 3),
        ("iarc_gym/Mission7a-Herd10-v0", 9),
    ],
)
def test_an_episode_is_a_success_at_90_percent_of_its_targets_herded(env_id, n):
    env = gym.make(env_id)
    env.reset(seed=0)
    w = env.unwrapped.task.world
    for j in range(n - 1):
        w.place_target(0, j, -4.0 + 0.5 * j, 9.99, heading=math.pi / 2)
    _, _, te, _, info = env.step(np.zeros(3, np.float32))
    assert info["herded"] == n - 1 and not info["is_success"] and not te
    w.place_target(0, n - 1, 4.0, 9.99, heading=math.pi / 2)
    _, r, te, _, info = env.step(np.zeros(3, np.float32))
    assert info["herded"] == n and info["is_success"] and r == pytest.approx(2.0)
    assert te == (n == env.unwrapped.rules.n_targets)  # no target left in play


def test_on_the_obstacle_rungs_the_third_fault_ends_the_run():
    """Three crossings of the ceiling: the first two cost -1 each and the run goes on;
    the third ends it and costs the three targets still in play (docs/rewards.md)."""
    env = gym.make("iarc_gym/Mission7a-Herd3Obstacles-v0")
    env.reset(seed=0)
    rewards = []
    for fault in (1, 2, 3):
        for _ in range(100):
            _, r, te, _, info = env.step(np.array([0, 0, 1], np.float32))
            if info["faults"] == fault:
                break
            assert not te
        rewards.append(r)
        assert te == (fault == 3)
        while fault < 3 and env.unwrapped.world_state()["uav_pos"][2] > 2.0:
            env.step(np.array([0, 0, -1], np.float32))
    assert rewards == [pytest.approx(-1.0), pytest.approx(-1.0), pytest.approx(-4.0)]


def test_the_env_pickles_and_goes_on_the_same():
    env = gym.make("iarc_gym/Mission7a-Herd3-v0").unwrapped
    env.reset(seed=4)
    copy = pickle.loads(pickle.dumps(env))
    a = np.array([0.3, 0.5, 0.2], np.float32)
    for _ in range(20):
        o1, *_ = env.step(a)
        o2, *_ = copy.step(a)
    np.testing.assert_array_equal(o1, o2)


def test_the_scripted_policies_of_a_family_drive_its_rungs():
    assert "planner" in agents.names("iarc_gym/Mission7a-Herd1-v0")
    assert "planner_macro" in agents.names("iarc_gym/Mission7aMacro-Herd1-v0")
    assert "planner" not in agents.names("iarc_gym/Mission7aMacro-Herd1-v0")


@pytest.mark.parametrize(
    "env_id,policy,herded",
    [
        ("iarc_gym/Mission7a-Herd1-v0", "planner", 4),
        ("iarc_gym/Mission7a-Herd3-v0", "planner", 11),
        ("iarc_gym/Mission7aMacro-Herd1-v0", "planner_macro", 4),
    ],
)
def test_the_planner_herds_on_the_small_rungs(env_id, policy, herded):
    """The scripted expert on four development seeds, a target of 1 or 3 and no obstacles:
    at least ``herded`` targets in all (of 4 or 12), no faults."""
    venv = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point")
    act = agents.make(policy, venv)
    obs, _ = venv.reset(seed=[0, 1, 2, 3])
    running = np.ones(4, np.bool_)
    total, faults = 0, 0
    while running.any():
        obs, _, te, tr, info = venv.step(act(obs))
        for i in np.flatnonzero(running & (te | tr)):
            total += int(info["herded"][i])
            faults += int(info["faults"][i])
            running[i] = False
    assert total >= herded and faults == 0


def test_the_docs_table_names_every_rung():
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "ladder.md").read_text()
    for r in RUNGS:
        assert f"`{r.id}`" in text, r.id
