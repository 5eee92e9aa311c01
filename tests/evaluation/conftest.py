"""Fixtures of the benchmark's tests."""

from __future__ import annotations

import json

import pytest


@pytest.fixture
def tiny_model(tmp_path):
    """A barely trained Intercept-v0 PPO model file with a card naming its algorithm."""
    sb3 = pytest.importorskip("stable_baselines3")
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
    path = tmp_path / "m" / "model.zip"
    path.parent.mkdir()
    model.save(path)
    (path.parent / "card.json").write_text(json.dumps({"algorithm": "ppo"}))
    return path
