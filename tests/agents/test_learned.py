"""Learned policies load safely: shipped ones after a hash check, other files only when
trusted, the algorithm from the card (docs: iarc_gym.agents.learned)."""

from __future__ import annotations

import json
import zipfile

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym import agents
from iarc_gym.agents import learned

torch = pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")


def _saved(tmp_path, env_id="iarc_gym/Intercept-v0"):
    from iarc_gym.envs.sb3 import make_sb3_vec_env

    model = sb3.PPO("MlpPolicy", make_sb3_vec_env(env_id, num_envs=2, seed=0), n_steps=16,
                    batch_size=32, n_epochs=1, device="cpu", seed=0)  # fmt: skip
    path = tmp_path / "model.zip"
    model.save(path)
    return model, path


def test_a_file_that_is_not_shipped_needs_trust_and_nothing_of_it_runs(tmp_path):
    marker = tmp_path / "ran"
    evil = tmp_path / "evil.zip"
    code = f"open({str(marker)!r}, 'w').write('x')"
    with zipfile.ZipFile(evil, "w") as z:  # a pickle that runs code when it is loaded
        z.writestr("data", json.dumps({"policy_class": {":serialized:": "00"}}))
        z.writestr("pytorch_variables.pth", b"cos\nsystem\n(S'" + code.encode() + b"'\ntR.")
    env = gym.make("iarc_gym/Intercept-v0")
    with pytest.raises(ValueError, match="arbitrary code.*trust=True"):
        agents.learned.LearnedPolicy(env, evil)
    assert not marker.exists()


def test_the_algorithm_comes_from_the_card_never_by_trying(tmp_path):
    model, path = _saved(tmp_path)
    env = gym.make("iarc_gym/Intercept-v0")
    with pytest.raises(ValueError, match="names its algorithm"):
        learned.LearnedPolicy(env, path, trust=True)
    (tmp_path / "card.json").write_text(json.dumps({"algorithm": "ppo"}))
    pol = learned.LearnedPolicy(env, path, trust=True)
    obs, _ = env.reset(seed=1)
    np.testing.assert_array_equal(pol(obs), model.predict(obs[None], deterministic=True)[0][0])
    (tmp_path / "card.json").write_text(json.dumps({"algorithm": "sac"}))
    with pytest.raises(Exception):  # noqa: B017 - SB3's own error: a PPO file is not SAC
        learned.LearnedPolicy(env, path, trust=True)


def test_a_shipped_policy_loads_by_name_only_while_its_hash_matches(tmp_path, monkeypatch):
    _, path = _saved(tmp_path / "src")
    folder = tmp_path / "policies" / "ppo_test"
    folder.mkdir(parents=True)
    (folder / "model.zip").write_bytes(path.read_bytes())
    card = {"algorithm": "ppo", "env_id": "iarc_gym/Intercept-v0", "env_kwargs": {},
            "sha256": learned.file_sha256(folder / "model.zip")}  # fmt: skip
    (folder / "card.json").write_text(json.dumps(card))
    monkeypatch.setattr(learned, "shipped_dir", lambda: tmp_path / "policies")
    assert "ppo_test" in agents.names()
    env = gym.make("iarc_gym/Intercept-v0")
    pol = agents.make("ppo_test", env)
    obs, _ = env.reset(seed=0)
    assert env.action_space.contains(np.asarray(pol(obs), np.float32))
    # a changed file is refused
    with open(folder / "model.zip", "ab") as f:
        f.write(b"\0")
    with pytest.raises(ValueError, match="does not match its card's SHA-256"):
        agents.make("ppo_test", env)


def test_a_policy_refuses_an_env_with_a_smaller_observation(tmp_path):
    _, path = _saved(tmp_path, "iarc_gym/Mission7a-v0")
    (tmp_path / "card.json").write_text(
        json.dumps({"algorithm": "ppo", "env_id": "iarc_gym/Mission7a-v0"})
    )
    with pytest.raises(ValueError, match="reads 115 observation values"):
        learned.LearnedPolicy(gym.make("iarc_gym/Intercept-v0"), path, trust=True)


def test_a_card_s_shield_filters_the_actions_and_an_unknown_one_is_refused(tmp_path):
    from iarc_gym.agents.shield import SafetyShield

    model, path = _saved(tmp_path)
    env = gym.make("iarc_gym/Intercept-v0", layout="random")
    (tmp_path / "card.json").write_text(json.dumps({"algorithm": "ppo", "shield": "wall"}))
    with pytest.raises(ValueError, match="unknown shield 'wall'"):
        learned.LearnedPolicy(env, path, trust=True)
    (tmp_path / "card.json").write_text(json.dumps({"algorithm": "ppo", "shield": "safety"}))
    pol = learned.LearnedPolicy(env, path, trust=True)
    obs, _ = env.reset(seed=2)
    raw = model.predict(obs[None], deterministic=True)[0][0]
    np.testing.assert_allclose(pol(obs), SafetyShield(env)(obs, raw), atol=1e-6)
    with pytest.raises(ValueError, match="reads Intercept-v0's obstacles"):
        learned.LearnedPolicy(gym.make("iarc_gym/Mission7a-v0"), path, trust=True)
