"""Every shipped policy (iarc_gym/policies/<name>/) loads by name on the env of its card,
after its hash check, acts in that env's action space, is under 5 MB, and has a card
README with its benchmark table and learning curve."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.agents.learned import file_sha256, shipped_dir, shipped_names

pytest.importorskip("stable_baselines3")
NAMES = shipped_names()


def _env(card):
    if card["env_id"] == "mission7b_v0":
        from iarc_gym.multiagent import mission7b_v0

        return mission7b_v0.parallel_env(**card["env_kwargs"])
    return gym.make(card["env_id"], **card["env_kwargs"])


def test_the_issue_s_policies_are_shipped():
    assert {"ppo_intercept", "bc_x8velocity", "ppo_selfplay_7b", "maskable_ppo_macro"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_a_shipped_policy_loads_by_name_and_acts(name):
    folder = shipped_dir() / name
    card = json.loads((folder / "card.json").read_text())
    assert card["sha256"] == file_sha256(folder / "model.zip")
    assert (folder / "model.zip").stat().st_size < 5e6
    readme = (folder / "README.md").read_text()
    assert "## Benchmark" in readme and "pooled" in readme and card["command"] in readme
    assert (folder / "curve.png").stat().st_size > 0
    env = _env(card)
    pol = agents.make(name, env)
    assert pol.model.tensorboard_log is None  # the file names no path of a machine
    if card["env_id"] == "mission7b_v0":
        obs, _ = env.reset(seed=0)
        a = pol(obs["uav_0"])
        assert env.action_space("uav_0").contains(np.asarray(a, np.float32))
        return
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        a = pol(obs)
        assert env.action_space.contains(np.asarray(a, env.action_space.dtype)), name
        obs, *_ = env.step(a)
    assert name in agents.names(card["env_id"])


def test_the_residual_intercept_policy_adds_pfpn():
    env = gym.make("iarc_gym/Intercept-v0", layout="random", target_motion="random")
    pol = agents.make("ppo_intercept", env)
    obs, _ = env.reset(seed=5)
    raw = pol.model.predict(pol._norm_obs(obs[None]), deterministic=True)[0][0]
    want = np.clip(agents.make("pfpn", env)(obs) + 0.5 * np.clip(raw, -1, 1), -1, 1)
    np.testing.assert_allclose(pol(obs), want, atol=1e-6)
