"""The native PPO backend (``iarc-gym train --backend native``)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym.cli import main

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from iarc_gym.training.native import (  # noqa: E402
    ActorCritic,
    NativePPOParams,
    RunningStats,
    _gae,
    read_native_entry,
    read_native_params,
    train_native,
)

TINY = dict(n_envs=8, n_steps=16, n_timesteps=256, n_epochs=2, n_minibatches=2)


def test_running_stats_equal_the_moments_of_every_observation_seen():
    rng = np.random.default_rng(3)
    batches = [rng.normal(2.0, 3.0, (n, 5)) for n in (7, 30, 1, 12)]
    s = RunningStats(5, clip=10.0)
    for b in batches:
        s.update(b)
    allx = np.concatenate(batches)
    # the prior count 1e-4 at mean 0, var 1 moves the moments by ~1e-5 at most
    np.testing.assert_allclose(s.mean, allx.mean(axis=0), rtol=0, atol=1e-4)
    np.testing.assert_allclose(s.var, allx.var(axis=0), rtol=1e-4, atol=1e-4)


def test_gae_matches_its_recursion_and_stops_at_episode_ends():
    rng = np.random.default_rng(0)
    t_len, n, gamma, lam = 6, 3, 0.9, 0.8
    rew = rng.normal(size=(t_len, n))
    val = rng.normal(size=(t_len + 1, n))
    done = np.zeros((t_len, n))
    done[2, 0] = done[5, 1] = 1.0
    adv, ret = _gae(torch.tensor(rew), torch.tensor(val), torch.tensor(done), gamma, lam)
    want = np.zeros((t_len, n))
    for j in range(n):
        a = 0.0
        for t in reversed(range(t_len)):
            nv = 0.0 if done[t, j] else val[t + 1, j]
            a = rew[t, j] + gamma * nv - val[t, j] + (0.0 if done[t, j] else gamma * lam * a)
            want[t, j] = a
    np.testing.assert_allclose(adv.numpy(), want, atol=1e-12)
    np.testing.assert_allclose(ret.numpy(), want + val[:-1], atol=1e-12)
    # an episode that ended at step 2 takes nothing from step 3 on
    assert adv[2, 0].item() == pytest.approx(rew[2, 0] - val[2, 0])


@pytest.mark.parametrize(
    "field, value, msg",
    [
        ("n_envs", 0, "n_envs"),
        ("n_steps", 2.5, "n_steps"),
        ("gamma", 0.0, "gamma"),
        ("gamma", float("nan"), "gamma"),
        ("learning_rate", -1e-3, "learning_rate"),
        ("net_arch", (64, 0), "net_arch"),
        ("net_arch", "64", "net_arch"),
        ("activation", "sigmoid", "activation"),
        ("ent_coef", True, "ent_coef"),
        ("n_minibatches", 10**4, "n_minibatches"),
        ("norm_obs", 1, "norm_obs"),
    ],
)
def test_bad_hyperparameters_are_refused_by_name(field, value, msg):
    with pytest.raises((ValueError, TypeError), match=msg):
        NativePPOParams(**{**TINY, field: value})


def test_the_hyperparameter_file_is_plain_data_with_known_keys(tmp_path):
    f = tmp_path / "h.yml"
    f.write_text("iarc_gym/Mission7a-v0:\n  n_envs: 32\n  net_arch: [32, 32]\n")
    p = read_native_params("iarc_gym/Mission7a-v0", f, {"n_steps": 8})
    assert (p.n_envs, p.net_arch, p.n_steps) == (32, (32, 32), 8)
    f.write_text("iarc_gym/Mission7a-v0:\n  env_kwargs:\n    shaping: {progress: 2.0}\n")
    assert read_native_entry("iarc_gym/Mission7a-v0", f)[1] == {"shaping": {"progress": 2.0}}
    f.write_text("iarc_gym/Mission7a-v0:\n  env_kwargs: [1, 2]\n")
    with pytest.raises(ValueError, match="env_kwargs must be a mapping"):
        read_native_entry("iarc_gym/Mission7a-v0", f)
    f.write_text("iarc_gym/Mission7a-v0:\n  n_env: 32\n")
    with pytest.raises(ValueError, match="unknown key 'n_env'"):
        read_native_params("iarc_gym/Mission7a-v0", f)
    marker = tmp_path / "ran"
    f.write_text(f"iarc_gym/Mission7a-v0: !!python/object/apply:os.system ['touch {marker}']\n")
    with pytest.raises(ValueError, match="not plain YAML"):
        read_native_params("iarc_gym/Mission7a-v0", f)
    assert not marker.exists()
    # every shipped entry builds its parameters
    import yaml

    from iarc_gym.training.native import NATIVE_HYPERPARAMS

    for env_id in yaml.safe_load(NATIVE_HYPERPARAMS.read_text()):
        read_native_params(env_id)


def test_the_network_is_an_sb3_mlp_policy_and_its_file_acts_as_it_does(tmp_path):
    from iarc_gym.agents.learned import LearnedPolicy, file_sha256

    out = tmp_path / "run"
    path = train_native(
        "iarc_gym/Mission7a-v0",
        seed=1,
        out=out,
        params=NativePPOParams(**TINY),
        eval_episodes=2,
        n_evals=2,
        progress=False,
    )
    card = json.loads((out / "card.json").read_text())
    assert card["backend"] == "native" and card["algorithm"] == "ppo"
    assert card["sha256"] == file_sha256(path) and card["steps"] == 256
    from iarc_gym.training.machine import cpu_name, parameters_sha256

    assert card["cpu"] == cpu_name() and card["parameters_sha256"] == parameters_sha256(path)
    assert {"torch", "numpy", "gymnasium", "numba", "stable_baselines3"} <= set(card)
    norm = card["obs_normalization"]
    assert len(norm["mean"]) == gym.make("iarc_gym/Mission7a-v0").observation_space.shape[0]
    # every checkpoint has its own card with the statistics of its moment
    ckpts = sorted((out / "checkpoints").glob("*.zip"))
    assert len(ckpts) == 2
    for c in ckpts:
        cc = json.loads(c.with_suffix(".json").read_text())
        assert cc["obs_normalization"] is not None and cc["sha256"] == file_sha256(c)
    d = np.load(out / "eval" / "evaluations.npz")
    assert list(d["timesteps"]) == [128, 256] and d["results"].shape == (2, 2)
    assert np.all(np.diff(d["wall_s"]) > 0) and (out / "curve.png").stat().st_size > 0
    # the file acts as the clipped mean on the normalised observation
    from stable_baselines3 import PPO

    model = PPO.load(path, device="cpu")
    net = ActorCritic(len(norm["mean"]), 3, NativePPOParams(**TINY))
    net.load_state_dict(model.policy.state_dict())
    env = gym.make("iarc_gym/Mission7a-v0")
    obs, _ = env.reset(seed=5)
    mean, var = np.array(norm["mean"]), np.array(norm["var"])
    x = np.clip((obs - mean) / np.sqrt(var + norm["epsilon"]), -norm["clip"], norm["clip"])
    want = net.mean(torch.tensor(x, dtype=torch.float32)).clamp(-1, 1).detach().numpy()
    pol = LearnedPolicy(env, path, trust=True)
    np.testing.assert_allclose(np.asarray(pol(obs)), want, atol=1e-5)


def test_the_same_seed_trains_the_same_parameters_bit_for_bit(tmp_path):
    def params(seed, name):
        train_native(
            "iarc_gym/Mission7a-v0",
            seed=seed,
            out=tmp_path / name,
            params=NativePPOParams(**TINY),
            eval_episodes=1,
            n_evals=1,
            progress=False,
            torch_threads=1,
        )
        from stable_baselines3 import PPO

        sd = PPO.load(tmp_path / name / "model.zip", device="cpu").policy.state_dict()
        return {k: v.numpy().copy() for k, v in sd.items()}

    a, b, c = params(0, "a"), params(0, "b"), params(1, "c")
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not all(np.array_equal(a[k], c[k]) for k in a)


def test_the_command_line_trains_natively(tmp_path, capsys):
    f = tmp_path / "h.yml"
    f.write_text("iarc_gym/Mission7a-v0:\n" + "".join(f"  {k}: {v}\n" for k, v in TINY.items()))
    out = tmp_path / "cli"
    rc = main(
        [
            "train",
            "--backend",
            "native",
            "--env",
            "iarc_gym/Mission7a-v0",
            "--hyperparams",
            str(f),
            "--steps",
            "128",
            "--eval-episodes",
            "1",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0 and "env-steps/s" in capsys.readouterr().out
    assert json.loads((out / "card.json").read_text())["steps"] == 128


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--algo", "sac"], "trains ppo, not sac"),
        (["--bc", "pfpn"], "--bc is for --backend sb3"),
        (["--env-kwargs", "bogus=1"], "bogus"),
        (["--env", "iarc_gym/Mission7aMacro-v0"], "Box actions"),
        (["--env", "mission7b_v0"], "not mission7b_v0"),
    ],
)
def test_bad_native_arguments_end_with_one_line_and_exit_2(tmp_path, capsys, argv, msg):
    base = ["train", "--backend", "native", "--env", "iarc_gym/Mission7a-v0"]
    if "--env" in argv:
        base = base[:3]
    assert main([*base, *argv, "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("iarc-gym train: error:") and msg in err and "\n" not in err


def test_the_benchmark_flies_a_policy_in_the_frame_of_its_card(tmp_path):
    from iarc_gym.evaluation.run import mission7a_episodes, policy_obs_kwargs

    path = train_native(
        "iarc_gym/Mission7a-Herd1-v0",
        out=tmp_path / "rel",
        params=NativePPOParams(**TINY),
        env_kwargs={"obs_frame": "relative", "shaping": {"progress": 1.0}},
        eval_episodes=1,
        n_evals=1,
        progress=False,
    )
    # only the observation's keyword goes with the policy, never its reward terms
    assert policy_obs_kwargs(str(path), trust=True) == {"obs_frame": "relative"}
    assert policy_obs_kwargs(str(path), trust=False) == {} and policy_obs_kwargs("planner") == {}
    rows = mission7a_episodes(
        str(path), [7, 8], trust=True, env_id="iarc_gym/Mission7a-Herd1-v0", batch=2
    )
    assert [r.seed for r in rows] == [7, 8] and all(r.steps > 0 for r in rows)
