"""Behaviour cloning with DAgger (docs/training.md): the clone's actions approach the
expert's, with the observation statistics it was fitted with frozen; each DAgger round
adds the states the clone visits, labelled by the expert."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")


def _setup(seed=123):
    from stable_baselines3 import PPO

    from iarc_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("iarc_gym/X8Velocity-v0", num_envs=8, seed=seed)
    model = PPO("MlpPolicy", venv, device="cpu", seed=0, policy_kwargs=dict(net_arch=[64, 64]))
    return venv, model


def test_the_clone_follows_the_expert_on_states_it_never_saw():
    from iarc_gym import agents
    from iarc_gym.envs.sb3 import make_sb3_vec_env
    from iarc_gym.training.imitation import ImitationParams, behaviour_clone

    venv, model = _setup()
    expert = agents.make("x8_pd", venv)
    penv = make_sb3_vec_env("iarc_gym/X8Velocity-v0", num_envs=32, seed=999)
    probe = [penv.reset()]
    for _ in range(200):  # other worlds: starts and states along the expert's flights
        probe.append(penv.step(expert(probe[-1]))[0])
    probe = np.concatenate(probe[::20])

    def error(norm):  # the median state's (a clone this small errs at a few of them)
        got = model.predict(norm(probe).astype(np.float32), deterministic=True)[0]
        return float(np.median(((got - expert(probe)) ** 2).sum(axis=1)))

    before = error(lambda o: o)
    norm, report = behaviour_clone(
        model, venv, "x8_pd", ImitationParams(steps=1500, rounds=0, epochs=10)
    )
    assert not norm.training and not norm.norm_reward and report["samples"] == 8 * 1500
    mean = norm.obs_rms.mean.copy()
    norm.step(np.zeros((8, 4), np.float32))  # frozen: stepping does not move them
    np.testing.assert_array_equal(norm.obs_rms.mean, mean)
    assert error(norm.normalize_obs) < 0.15 * before


def test_each_dagger_round_adds_the_clones_states():
    from iarc_gym.training.imitation import ImitationParams, behaviour_clone

    venv, model = _setup()
    _, report = behaviour_clone(
        model, venv, "x8_pd", ImitationParams(steps=50, rounds=2, round_steps=20, epochs=1)
    )
    assert report["samples"] == 8 * (50 + 2 * 20) and len(report["mse"]) == 3
    assert report["expert"] == "x8_pd" and report["params"]["rounds"] == 2


def test_imitation_params_are_checked():
    from iarc_gym.training.imitation import ImitationParams

    with pytest.raises(ValueError, match="epochs"):
        ImitationParams(epochs=0)
    with pytest.raises(ValueError, match="noise_fraction"):
        ImitationParams(noise_fraction=2.0)


def test_a_maskable_policy_clones_the_planners_skill_choices():
    pytest.importorskip("sb3_contrib")
    from sb3_contrib import MaskablePPO

    from iarc_gym.envs.sb3 import make_sb3_vec_env
    from iarc_gym.training.imitation import ImitationParams, behaviour_clone

    venv = make_sb3_vec_env(
        "iarc_gym/Mission7aMacro-v0",
        num_envs=8,
        seed=5,
        n_targets=3,
        time_limit=60.0,
        airborne=True,
    )
    model = MaskablePPO(
        "MlpPolicy", venv, device="cpu", seed=0, policy_kwargs=dict(net_arch=[64, 64])
    )
    p = ImitationParams(steps=40, rounds=1, round_steps=20, epochs=40, batch_size=64)
    _, report = behaviour_clone(model, venv, "planner_macro", p)
    ce = report["cross_entropy"]
    assert "mse" not in report and report["samples"] == 8 * (40 + 20)
    # 7 actions: a uniform guess costs ln 7 = 1.95 nats; the fits explain most choices
    assert ce[0] < 0.6 * np.log(7) and report["agreement"] > 0.5
