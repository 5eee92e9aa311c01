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

    model = sb3.PPO(
        "MlpPolicy",
        make_sb3_vec_env(env_id, num_envs=2, seed=0),
        n_steps=16,
        batch_size=32,
        n_epochs=1,
        device="cpu",
        seed=0,
    )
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
    card = {
        "algorithm": "ppo",
        "env_id": "iarc_gym/Intercept-v0",
        "env_kwargs": {},
        "sha256": learned.file_sha256(folder / "model.zip"),
    }
    (folder / "card.json").write_text(json.dumps(card))
    learned.update_manifest(tmp_path / "policies", "ppo_test")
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


def _evil_zip(path, marker):
    """A model file whose pickle writes ``marker`` when it is loaded."""
    code = f"open({str(marker)!r}, 'w').write('x')"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("data", json.dumps({"policy_class": {":serialized:": "00"}}))
        z.writestr("pytorch_variables.pth", b"cos\nsystem\n(S'" + code.encode() + b"'\ntR.")
    return path


def _shipped(tmp_path, monkeypatch, name="ppo_test", **card_fields):
    """A policies folder in ``tmp_path`` holding ``name`` (a PPO model of Intercept-v0 and
    its card, with ``card_fields``) in its manifest, made the shipped one."""
    _, path = _saved(tmp_path / "src")
    root = tmp_path / "policies"
    folder = root / name
    folder.mkdir(parents=True)
    (folder / "model.zip").write_bytes(path.read_bytes())
    card = {
        "algorithm": "ppo",
        "env_id": "iarc_gym/Intercept-v0",
        "env_kwargs": {},
        "sha256": learned.file_sha256(folder / "model.zip"),
        **card_fields,
    }
    (folder / "card.json").write_text(json.dumps(card))
    learned.update_manifest(root, name)
    monkeypatch.setattr(learned, "shipped_dir", lambda: root)
    return folder, card


def test_a_swapped_model_with_a_card_to_match_is_refused_and_never_loads(tmp_path, monkeypatch):
    """The attack the manifest stops: the model replaced, and the card's sha256 changed to
    the new file's, so that the card check alone would pass."""
    folder, card = _shipped(tmp_path, monkeypatch)
    env = gym.make("iarc_gym/Intercept-v0")
    agents.make("ppo_test", env)  # as shipped, it loads
    marker = tmp_path / "ran"
    _evil_zip(folder / "model.zip", marker)
    (folder / "card.json").write_text(
        json.dumps(dict(card, sha256=learned.file_sha256(folder / "model.zip")))
    )
    want = f"the card {folder / 'card.json'} does not match its SHA-256 in .*MANIFEST.json"
    with pytest.raises(ValueError, match=want):
        agents.make("ppo_test", env)
    with pytest.raises(ValueError, match=want):
        learned.load_model("ppo_test")
    assert not marker.exists()


@pytest.mark.parametrize(
    "edit",
    [
        {"residual": {"base": "hover", "scale": 2.0}},
        {"shield": None},
        {
            "obs_normalization": {
                "mean": [0.0] * 45,
                "var": [1e12] * 45,
                "clip": 10.0,
                "epsilon": 1e-8,
            }
        },
        {"algorithm": "sac"},
    ],
    ids=["residual", "shield", "obs_normalization", "algorithm"],
)
def test_an_edited_shipped_card_is_refused(tmp_path, monkeypatch, edit):
    folder, card = _shipped(tmp_path, monkeypatch, shield="safety")
    env = gym.make("iarc_gym/Intercept-v0", layout="random")
    assert agents.make("ppo_test", env).shield is not None
    (folder / "card.json").write_text(json.dumps({**card, "shield": "safety", **edit}))
    with pytest.raises(ValueError, match="does not match its SHA-256 in"):
        agents.make("ppo_test", env)
    with pytest.raises(ValueError, match="does not match its SHA-256 in"):
        agents.names("iarc_gym/Intercept-v0")  # the card's env id is not read either


def test_a_shipped_policy_outside_the_manifest_is_refused(tmp_path, monkeypatch):
    folder, _ = _shipped(tmp_path, monkeypatch)
    other = folder.parent / "ppo_other"
    other.mkdir()
    for f in ("model.zip", "card.json"):
        (other / f).write_bytes((folder / f).read_bytes())
    env = gym.make("iarc_gym/Intercept-v0")
    with pytest.raises(ValueError, match="'ppo_other' is not in .*MANIFEST.json"):
        agents.make("ppo_other", env)
    (folder.parent / "MANIFEST.json").unlink()
    with pytest.raises(ValueError, match="no manifest .*MANIFEST.json"):
        agents.make("ppo_test", env)
    (folder.parent / "MANIFEST.json").write_text("{not json")
    with pytest.raises(ValueError, match="MANIFEST.json is not JSON"):
        agents.make("ppo_test", env)


NORM = {"mean": [0.0] * 45, "var": [1.0] * 45, "clip": 10.0, "epsilon": 1e-8}


@pytest.mark.parametrize(
    "card, field, msg",
    [
        ({"algorithm": "dqn"}, "algorithm", "unknown algorithm 'dqn'"),
        ({"algorithm": ["ppo"]}, "algorithm", "unknown algorithm"),
        (
            {"algorithm": "ppo", "obs_normalization": dict(NORM, mean=[0.0] * 44)},
            "obs_normalization",
            "mean has 44 values and var 45",
        ),
        (
            {"algorithm": "ppo", "obs_normalization": dict(NORM, mean=[0.0] * 44, var=[1.0] * 44)},
            "obs_normalization",
            "holds 44 values, but the model reads 45",
        ),
        (
            {"algorithm": "ppo", "obs_normalization": dict(NORM, mean=["a"] * 45)},
            "obs_normalization",
            "mean must be a non-empty list of finite numbers",
        ),
        (
            {"algorithm": "ppo", "obs_normalization": dict(NORM, var=[float("nan")] * 45)},
            "obs_normalization",
            "var must be a non-empty list of finite numbers",
        ),
        (
            {"algorithm": "ppo", "obs_normalization": dict(NORM, var=[-1.0] * 45)},
            "obs_normalization",
            "var must be >= 0",
        ),
        (
            {"algorithm": "ppo", "obs_normalization": dict(NORM, clip="10")},
            "obs_normalization",
            "clip must be a finite number > 0",
        ),
        (
            {"algorithm": "ppo", "obs_normalization": {"mean": [0.0] * 45}},
            "obs_normalization",
            "must hold exactly mean, var, clip, epsilon",
        ),
        ({"algorithm": "ppo", "obs_normalization": [1, 2]}, "obs_normalization", "must hold"),
        (
            {"algorithm": "ppo", "residual": {"base": "nope", "scale": 0.5}},
            "residual",
            "unknown residual base 'nope'",
        ),
        ({"algorithm": "ppo", "residual": {"base": "pfpn"}}, "residual", "must be"),
        ({"algorithm": "ppo", "residual": {"base": 3, "scale": 0.5}}, "residual", "policy name"),
        ({"algorithm": "ppo", "residual": {"base": "pfpn", "scale": 9}}, "residual", "scale"),
        ({"algorithm": "ppo", "shield": 7}, "shield", "shield's name"),
        ({"algorithm": "ppo", "env_kwargs": [1]}, "env_kwargs", "must be a mapping"),
    ],
)
def test_a_bad_card_field_is_named_with_the_card(tmp_path, card, field, msg):
    _, path = _saved(tmp_path)
    (tmp_path / "card.json").write_text(json.dumps(card))
    env = gym.make("iarc_gym/Intercept-v0")
    with pytest.raises(ValueError) as e:
        learned.LearnedPolicy(env, path, trust=True)
    text = str(e.value)
    assert f"the card {tmp_path / 'card.json'}: field {field!r}" in text and msg in text, text


@pytest.mark.parametrize(
    "text, msg",
    [
        ("{not json", "is not JSON: Expecting property name"),
        ("[1, 2]", "must be a JSON object, got list"),
        ("", "is not JSON"),
    ],
)
def test_a_card_that_is_not_a_json_object_is_named(tmp_path, text, msg):
    _, path = _saved(tmp_path)
    (tmp_path / "card.json").write_text(text)
    with pytest.raises(ValueError, match=f"the card {tmp_path / 'card.json'} {msg}"):
        learned.load_model(path, trust=True)


@pytest.mark.parametrize("drop", ["algorithm", "sha256"])
def test_a_shipped_card_without_a_field_names_it(tmp_path, monkeypatch, drop):
    folder, card = _shipped(tmp_path, monkeypatch)
    del card[drop]
    (folder / "card.json").write_text(json.dumps(card))
    learned.update_manifest(folder.parent, "ppo_test")  # shipped so, by mistake
    want = f"the card {folder / 'card.json'}: field {drop!r}: missing"
    with pytest.raises(ValueError, match=want):
        learned.load_model("ppo_test")
