"""Rewards that never pay for crashing (docs/rewards.md): crash < hover < a competent
policy in every env, and the shaping terms are what they say."""

from __future__ import annotations

import importlib.util
import pathlib

import gymnasium as gym
import numpy as np
import pytest

SEEDS = list(range(5000, 5008))  # development seeds, as scripts/reward_returns.py


def _script():
    path = pathlib.Path(__file__).parents[2] / "scripts" / "reward_returns.py"
    spec = importlib.util.spec_from_file_location("reward_returns", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("iarc_gym/Mission7a-v0", {}),
        ("iarc_gym/Mission7a-v0", {"shaping": True}),
        ("iarc_gym/Mission7a-v0", {"shaping": {"proximity": 1.0, "touch": 0.1}}),
        ("iarc_gym/X8Velocity-v0", {}),
        ("iarc_gym/Intercept-v0", {}),
    ],
)
def test_crashing_returns_less_than_hovering_and_hovering_less_than_the_task(env_id, kwargs):
    r = _script().returns(env_id, len(SEEDS), **kwargs)
    assert r["crash"] < r["hover"] < r["competent"], r
    assert r["random"] < r["competent"]


def _run(env, policy, seed=0):
    obs, _ = env.reset(seed=seed)
    rows = []
    while True:
        obs, r, te, tr, info = env.step(policy(obs))
        rows.append((r, info))
        if te or tr:
            return rows, te, tr


def test_a_fault_that_ends_the_run_costs_the_fault_and_every_target_in_play():
    env = gym.make("iarc_gym/Mission7a-v0")
    rows, te, _ = _run(env, lambda o: np.array([0, 0, 1], np.float32))  # up to the ceiling
    r, info = rows[-1]
    in_play = int(env.unwrapped.task.state.target_in_play[0].sum())
    assert te and info["faults"] == 1 and in_play == 10
    assert info["reward_shaping"] == pytest.approx(-1.0 - in_play)
    assert info["score"] == 0.0  # the referee's score is unchanged
    assert sum(x[0] for x in rows) == pytest.approx(-11.0)
    # shaping=False: the score alone
    rows, *_ = _run(
        gym.make("iarc_gym/Mission7a-v0", shaping=False), lambda o: np.array([0, 0, 1], np.float32)
    )
    assert sum(x[0] for x in rows) == 0.0


def test_potential_terms_telescope_over_a_run():
    """With gamma 1 the progress and proximity terms sum to phi(end) - phi(start); phi is
    0 once the run has terminated, and a truncated run keeps its last phi."""
    env = gym.make(
        "iarc_gym/Mission7a-v0",
        shaping={"progress": 1.0, "proximity": 2.0, "fault": 0.0, "forfeit": 0.0},
        max_episode_steps=300,
    )
    from iarc_gym import agents

    pol = agents.make("planner", env)
    obs, _ = env.reset(seed=7)
    b = env.unwrapped.task
    phi0 = b._potential()[0, 0]
    total = 0.0
    for _ in range(300):
        obs, r, te, tr, info = env.step(pol(obs))
        total += info["reward_shaping"]
        if te or tr:
            break
    s = b.state
    y = s.target_pos[0, :, 1].mean() / 10.0
    d = np.hypot(*(s.target_pos[0][s.target_in_play[0]] - s.uav_pos[0, 0, :2]).T).min()
    assert total == pytest.approx(y - 2.0 * d / 20.0 - phi0, abs=1e-9)
    assert abs(total) < 1.0 + 2.0


def test_touch_term_pays_each_top_touch():
    env = gym.make("iarc_gym/Mission7a-v0", shaping={"touch": 0.5})
    env.reset(seed=0)
    u = env.unwrapped
    u.task.world.place_target(0, 0, 0.0, -9.0, heading=0.0)  # under the UAV at (0, -9)
    u.task.state.uav_pos[0, 0, 2] = 0.12
    _, r, _, _, info = env.step(np.zeros(3, np.float32))
    assert info["touches"] == 1 and info["reward_shaping"] == pytest.approx(0.5)


def test_x8_velocity_a_step_alive_at_hover_is_worth_more_than_nothing():
    env = gym.make("iarc_gym/X8Velocity-v0")
    env.reset(seed=1)
    hover = env.unwrapped.task.hover_action.astype(np.float32)
    for _ in range(200):  # 10 s: setpoints up to 3 m/s away, never reached at hover
        _, r, te, tr, info = env.step(hover)
        assert r > 0.0 and not te
        assert -1.0 < info["reward_tracking"] <= 0.0


def test_intercept_approach_term_sums_to_its_weight_over_every_run():
    from iarc_gym.envs.intercept import InterceptTaskParams

    for w in (1.0, 2.5):
        env = gym.make(
            "iarc_gym/Intercept-v0",
            task_params=InterceptTaskParams(
                approach_weight=w, time_penalty=0.0, success_reward=0.0, failure_reward=0.0
            ),
            max_episode_steps=200,
        )
        rows, te, tr = _run(env, lambda o: np.array([0.3, 1.0, 0.0], np.float32), seed=3)
        total = sum(x[0] for x in rows)
        if te:  # the run ended: phi = 0 at the end
            assert total == pytest.approx(w)
        else:  # cut by the wrapper: phi(end) - phi(start)
            assert -w < total - w < w
    with pytest.raises(ValueError, match="approach_weight"):
        InterceptTaskParams(approach_weight=-1.0)
