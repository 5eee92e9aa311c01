"""Residual actions (docs: iarc_gym.agents.residual): the executed action is
clip(base(obs) + scale * a), in the single wrapper, the vector wrapper and a learned
policy whose card names a residual."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from extras import needs

from iarc_gym import agents
from iarc_gym.agents.residual import ResidualAction, combine


def test_combine_adds_the_scaled_clipped_residual_and_clips_to_the_box():
    low, high = -np.ones(3), np.ones(3)
    base = np.array([0.2, -0.9, 0.5])
    out = combine(base, np.array([1.0, -5.0, 0.4]), scale=0.5, low=low, high=high)
    np.testing.assert_allclose(out, [0.7, -1.0, 0.7], atol=1e-7)
    assert out.dtype == np.float32
    with pytest.raises(ValueError, match="NaN or inf"):
        combine(base, np.array([np.nan, 0, 0]), scale=0.5, low=low, high=high)


def test_a_zero_residual_flies_exactly_the_base_policy():
    env = gym.make("iarc_gym/Intercept-v0")
    res = ResidualAction(gym.make("iarc_gym/Intercept-v0"), base="pfpn", scale=0.5)
    pfpn = agents.make("pfpn", env)
    o1, _ = env.reset(seed=3)
    o2, _ = res.reset(seed=3)
    for _ in range(50):
        o1, r1, *_ = env.step(pfpn(o1))
        o2, r2, *_ = res.step(np.zeros(3, np.float32))
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


def test_the_residual_moves_the_command_by_scale_of_the_range():
    res = ResidualAction(gym.make("iarc_gym/X8Velocity-v0"), base="x8_pd", scale=0.3)
    obs, _ = res.reset(seed=0)
    sent = []
    inner_step = res.env.step
    res.env.step = lambda a: sent.append(np.array(a)) or inner_step(a)
    base = res.base(obs)
    res.step(np.array([1.0, -1.0, 0.0, 0.0], np.float32))
    np.testing.assert_allclose(sent[0], np.clip(base + [0.3, -0.3, 0, 0], -1, 1), atol=1e-6)


@pytest.mark.parametrize(
    "kw, err, msg",
    [
        (dict(base="nope"), ValueError, "unknown residual base"),
        (dict(base=3), TypeError, "policy name"),
        (dict(scale=0.0), ValueError, "scale"),
        (dict(scale=float("nan")), ValueError, "scale"),
    ],
)
def test_bad_residual_arguments_are_named(kw, err, msg):
    with pytest.raises(err, match=msg):
        ResidualAction(gym.make("iarc_gym/Intercept-v0"), **kw)


def test_the_vector_wrapper_matches_the_single_one_world_by_world():
    needs("stable_baselines3")
    from iarc_gym.agents.residual import ResidualVecEnv
    from iarc_gym.envs.sb3 import make_sb3_vec_env

    venv = ResidualVecEnv(
        make_sb3_vec_env("iarc_gym/Intercept-v0", num_envs=3, seed=10), base="pfpn", scale=0.5
    )
    obs = venv.reset()
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (20, 3, 3)).astype(np.float32)
    for a in acts:
        obs, *_ = venv.step(a)
    for i in range(3):
        single = ResidualAction(gym.make("iarc_gym/Intercept-v0"), base="pfpn", scale=0.5)
        o, _ = single.reset(seed=10 + i)
        for a in acts:
            o, *_ = single.step(a[i])
        np.testing.assert_allclose(o, obs[i], atol=1e-6)


def test_a_learned_policy_with_a_residual_card_adds_its_base(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    from iarc_gym.agents.learned import LearnedPolicy
    from iarc_gym.envs.sb3 import make_sb3_vec_env

    model = sb3.PPO(
        "MlpPolicy",
        make_sb3_vec_env("iarc_gym/Intercept-v0", num_envs=2, seed=0),
        n_steps=16,
        batch_size=32,
        n_epochs=1,
        device="cpu",
        seed=0,
    )
    path = tmp_path / "model.zip"
    model.save(path)
    (tmp_path / "card.json").write_text(
        json.dumps({"algorithm": "ppo", "residual": {"base": "pfpn", "scale": 0.5}})
    )
    env = gym.make("iarc_gym/Intercept-v0")
    pol = LearnedPolicy(env, path, trust=True)
    obs, _ = env.reset(seed=4)
    raw = model.predict(obs[None], deterministic=True)[0][0]
    want = np.clip(agents.make("pfpn", env)(obs) + 0.5 * np.clip(raw, -1, 1), -1, 1)
    np.testing.assert_allclose(pol(obs), want, atol=1e-6)


@pytest.mark.parametrize("chain", [["loop_a"], ["loop_a", "loop_b"]], ids=["self", "a-b-a"])
def test_a_residual_chain_that_loops_is_refused_by_name(tmp_path, monkeypatch, chain):
    """A shipped card whose residual base is its own policy, or A on B on A, would load
    for ever; it is refused, naming the chain, before any base is made."""
    sb3 = needs("stable_baselines3")
    from iarc_gym.agents import learned
    from iarc_gym.envs.sb3 import make_sb3_vec_env

    model = sb3.PPO(
        "MlpPolicy",
        make_sb3_vec_env("iarc_gym/Intercept-v0", num_envs=2, seed=0),
        n_steps=16,
        batch_size=32,
        n_epochs=1,
        device="cpu",
        seed=0,
    )
    root = tmp_path / "policies"
    for i, name in enumerate(chain):
        folder = root / name
        folder.mkdir(parents=True)
        model.save(folder / "model.zip")
        base = chain[(i + 1) % len(chain)]
        (folder / "card.json").write_text(
            json.dumps(
                {
                    "algorithm": "ppo",
                    "env_id": "iarc_gym/Intercept-v0",
                    "residual": {"base": base, "scale": 0.5},
                    "sha256": learned.file_sha256(folder / "model.zip"),
                }
            )
        )
        learned.update_manifest(root, name)
    monkeypatch.setattr(learned, "shipped_dir", lambda: root)
    env = gym.make("iarc_gym/Intercept-v0")
    loop = " -> ".join([*chain, chain[0]])
    with pytest.raises(ValueError, match=f"the residual chain of loop_a loops: {loop}$"):
        agents.make("loop_a", env)
    path = tmp_path / "model.zip"  # a file standing on the loop is refused as well
    model.save(path)
    (tmp_path / "card.json").write_text(
        json.dumps({"algorithm": "ppo", "residual": {"base": "loop_a", "scale": 0.5}})
    )
    with pytest.raises(ValueError, match=f"loops: {path} -> {loop}$"):
        learned.LearnedPolicy(env, path, trust=True)
