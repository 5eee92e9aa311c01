"""RLlib's faces of the suite: Mission7a-v0 through its native vector env, mission7b_v0
through ParallelPettingZooEnv with one shared module, one PPO iteration. Marked rllib:
they need ray[rllib], which pins gymnasium 1.2.2 (tests/conftest.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = pytest.mark.rllib
RLLIB_GYMNASIUM = "1.2.2"


@pytest.fixture(scope="module")
def rllib(ray_session):
    import gymnasium

    if gymnasium.__version__ != RLLIB_GYMNASIUM:
        pytest.skip(
            f"RLlib pins gymnasium {RLLIB_GYMNASIUM}; this is {gymnasium.__version__} "
            f"(pip install 'iarc-gym[rllib]' installs that gymnasium)"
        )
    return pytest.importorskip("ray.rllib")


def test_mission7a_is_made_as_its_native_vector_env_or_one_env(rllib):
    from gymnasium.vector import AutoresetMode

    from iarc_gym.training.rllib import make_mission7a

    v = make_mission7a({"num_envs": 3, "rules": "thesis"})
    assert v.num_envs == 3 and v.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert type(v.unwrapped).__module__.startswith("iarc_gym.")  # not a sync of 3 envs
    obs, _ = v.reset(seed=[0, 1, 2])
    single = make_mission7a({"rules": "thesis"})
    o1, _ = single.reset(seed=1)
    np.testing.assert_array_equal(obs[1], o1)  # world 1 of the batch is the env of seed 1
    v.close()
    single.close()


def test_the_env_runner_steps_one_batched_env(rllib):
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    from iarc_gym.training.rllib import mission7a_ppo

    runner = SingleAgentEnvRunner(config=mission7a_ppo(num_envs_per_env_runner=4))
    assert runner.num_envs == 4
    assert type(runner.env.unwrapped).__module__.startswith("iarc_gym.")
    episodes = runner.sample(num_timesteps=40, random_actions=True)
    assert sum(len(e) for e in episodes) >= 40
    assert all(e.get_observations(-1).shape == (115,) for e in episodes)
    runner.stop()


def test_the_env_clips_the_actions_rllib_passes_on_unnormalised(rllib):
    """mission7a_ppo turns RLlib's per-world action unsquash off (docs/training.md): the
    env's own clip to [-1, 1] is then what a sampled action beyond the box meets."""
    from iarc_gym.training.rllib import make_mission7a, mission7a_ppo

    cfg = mission7a_ppo(num_envs_per_env_runner=4)
    assert cfg.normalize_actions is False and cfg.clip_actions is False
    a, b = make_mission7a({"num_envs": 2}), make_mission7a({"num_envs": 2})
    a.reset(seed=[3, 4])
    b.reset(seed=[3, 4])
    beyond = np.array([[1.7, -2.5, 0.4], [-0.3, 3.0, -9.0]], np.float32)
    for _ in range(20):
        oa, ra, *_ = a.step(beyond)
        ob, rb, *_ = b.step(np.clip(beyond, -1, 1))
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
    a.close()
    b.close()


def test_mission7b_self_play_maps_both_agents_to_one_module(rllib):
    from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner

    from iarc_gym.training.rllib import SHARED, make_mission7b, mission7b_self_play

    env = make_mission7b()
    assert set(env.possible_agents) == {"uav_0", "uav_1"}
    runner = MultiAgentEnvRunner(config=mission7b_self_play())
    episodes = runner.sample(num_timesteps=20, random_actions=True)
    modules = {e.module_for(a) for e in episodes for a in e.agent_ids}
    agents = {a for e in episodes for a in e.agent_ids}
    assert modules == {SHARED} and agents == {"uav_0", "uav_1"}
    runner.stop()


def test_a_trained_policy_is_saved_with_its_card_and_loads_by_name(rllib, tmp_path, monkeypatch):
    import gymnasium as gym

    from iarc_gym import agents
    from iarc_gym.agents import learned
    from iarc_gym.training.rllib import mission7a_ppo, save_policy

    cfg = mission7a_ppo(num_envs_per_env_runner=4, rollout_fragment_length=16).training(
        minibatch_size=32, num_epochs=1
    )
    algo = cfg.build_algo()
    try:
        result = algo.train()
        assert result["env_runners"]["num_env_steps_sampled"] >= 64
        shipped = tmp_path / "policies"  # a policies folder: it has a manifest
        shipped.mkdir()
        (shipped / learned.MANIFEST).write_text("{}\n")
        save_policy(algo, shipped / "rllib_test", steps=64)
    finally:
        algo.stop()
    monkeypatch.setattr(learned, "shipped_dir", lambda: shipped)
    assert "rllib_test" in agents.names("iarc_gym/Mission7a-v0")
    venv = gym.make_vec(
        "iarc_gym/Mission7a-v0", num_envs=3, vectorization_mode="vector_entry_point"
    )
    obs, _ = venv.reset(seed=[0, 1, 2])
    act = agents.make("rllib_test", venv)
    a = act(obs)
    assert a.shape == (3, 3) and np.all(np.abs(a) <= 1) and np.array_equal(a, act(obs))
    one = act(obs[1])  # one world alone: the same action, to float32's last bits (torch's
    assert one.shape == (3,)  # matrix product of 1 row may round otherwise than of 3)
    np.testing.assert_allclose(one, a[1], rtol=1e-5, atol=1e-7)
    assert json.loads((shipped / learned.MANIFEST).read_text()) == {
        "rllib_test": learned.file_sha256(shipped / "rllib_test" / "card.json")
    }
    (shipped / "rllib_test" / "module" / "extra").write_text("tampered")
    with pytest.raises(ValueError, match="SHA-256"):
        agents.make("rllib_test", venv)
    venv.close()


def test_a_residual_7b_env_acts_on_its_base_policy(rllib):
    from iarc_gym import agents
    from iarc_gym.agents.residual import combine
    from iarc_gym.multiagent import mission7b_v0
    from iarc_gym.training.rllib import make_mission7b

    wrapped = make_mission7b({"residual": {"base": "pfpn", "scale": 0.5}})
    plain = mission7b_v0.parallel_env()
    base = {a: agents.make("pfpn", plain) for a in plain.possible_agents}
    obs_w, _ = wrapped.reset(seed=3)
    obs_p, _ = plain.reset(seed=3)
    r = np.array([0.4, -2.0, 0.1], np.float32)  # -2 is clipped to -1 before scaling
    for _ in range(5):
        obs_w, *_ = wrapped.step({a: r for a in obs_w})
        acts = {}
        for a, o in obs_p.items():
            space = plain.action_space(a)
            acts[a] = combine(
                base[a](o[None]).reshape(-1), r, scale=0.5, low=space.low, high=space.high
            )
        obs_p, *_ = plain.step(acts)
    for a in obs_p:
        np.testing.assert_array_equal(obs_w[a], obs_p[a])
    with pytest.raises(ValueError):
        make_mission7b({"residual": {"base": "nope", "scale": 0.5}})


def test_a_self_play_policy_ships_with_its_residual(rllib, tmp_path, monkeypatch):
    from iarc_gym.agents import learned
    from iarc_gym.training.rllib import SHARED, mission7b_self_play, save_policy
    from iarc_gym.versus import load_policy

    cfg = (
        mission7b_self_play(env_config={"residual": {"base": "hover", "scale": 0.5}})
        .env_runners(rollout_fragment_length=50)
        .training(train_batch_size_per_learner=100, minibatch_size=50, num_epochs=1)
    )
    algo = cfg.build_algo()
    try:
        algo.train()
        (tmp_path / "policies").mkdir()
        (tmp_path / "policies" / learned.MANIFEST).write_text("{}\n")
        save_policy(algo, tmp_path / "policies" / "rllib_7b_test", steps=100)
    finally:
        algo.stop()
    card = json.loads((tmp_path / "policies" / "rllib_7b_test" / "card.json").read_text())
    assert card["residual"] == {"base": "hover", "scale": 0.5} and card["module_id"] == SHARED
    assert card["env_id"] == "mission7b_v0" and "residual" not in card["env_kwargs"]
    monkeypatch.setattr(learned, "shipped_dir", lambda: tmp_path / "policies")
    from iarc_gym.multiagent import mission7b_v0

    obs, _ = mission7b_v0.parallel_env().reset(seed=0)
    o = np.stack([obs["uav_0"], obs["uav_1"]])
    act = load_policy("rllib_7b_test")  # as versus and the benchmark load it
    a, base = act(o), load_policy("hover")(o)
    assert a.shape == (2, 3) and np.all(np.abs(a - base) <= 0.5 + 1e-6)  # hover + 0.5 x [-1, 1]
    assert not np.array_equal(a, base)  # the module's part


def test_a_policy_started_at_its_base_acts_as_the_base(rllib, tmp_path, monkeypatch):
    from ray.rllib.core.columns import Columns

    from iarc_gym.agents import learned
    from iarc_gym.multiagent import mission7b_v0
    from iarc_gym.training.rllib import SHARED, mission7b_self_play, save_policy, start_at_base
    from iarc_gym.versus import load_policy

    algo = mission7b_self_play(env_config={"residual": {"base": "pfpn", "scale": 0.3}}).build_algo()
    try:
        start_at_base(algo, log_std=-2.0)
        module = algo.get_module(SHARED)  # the env runner's copy was synced
        obs, _ = mission7b_v0.parallel_env().reset(seed=4)
        o = np.stack([obs["uav_0"], obs["uav_1"]])
        import torch

        out = module.forward_inference({Columns.OBS: torch.as_tensor(o)})
        logits = out[Columns.ACTION_DIST_INPUTS].detach().numpy()
        np.testing.assert_array_equal(logits[:, :3], 0.0)
        np.testing.assert_allclose(logits[:, 3:], -2.0)
        (tmp_path / "policies").mkdir()
        (tmp_path / "policies" / learned.MANIFEST).write_text("{}\n")
        save_policy(algo, tmp_path / "policies" / "rllib_base_test", steps=0)
        with pytest.raises(ValueError, match="log_std"):
            start_at_base(algo, log_std=float("nan"))
    finally:
        algo.stop()
    monkeypatch.setattr(learned, "shipped_dir", lambda: tmp_path / "policies")
    np.testing.assert_array_equal(load_policy("rllib_base_test")(o), load_policy("pfpn")(o))
