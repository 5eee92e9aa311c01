"""``iarc-gym train`` and RL Zoo with the shipped hyperparameters."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym.cli import main

pytest.importorskip("stable_baselines3")
ROOT = Path(__file__).resolve().parents[2]


def test_train_writes_a_model_its_card_checkpoints_and_a_curve(tmp_path):
    from iarc_gym.agents.learned import LearnedPolicy, file_sha256
    from iarc_gym.cli import main
    from iarc_gym.seeds import is_evaluation_seed

    out = tmp_path / "run"
    rc = main(
        [
            "train",
            "--algo",
            "ppo",
            "--env",
            "iarc_gym/Intercept-v0",
            "--steps",
            "4096",
            "--n-envs",
            "8",
            "--eval-episodes",
            "4",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    card = json.loads((out / "card.json").read_text())
    assert card["algorithm"] == "ppo" and card["env_id"] == "iarc_gym/Intercept-v0"
    assert card["sha256"] == file_sha256(out / "model.zip") and card["steps"] == 4096
    assert not any(
        is_evaluation_seed(s) for s in range(card["train_seeds"][0], card["train_seeds"][1] + 1)
    )
    assert (out / "curve.png").stat().st_size > 0 and list((out / "checkpoints").glob("*.zip"))
    assert (out / "eval" / "evaluations.npz").is_file()
    env = gym.make("iarc_gym/Intercept-v0")
    pol = LearnedPolicy(env, out / "model.zip", trust=True)  # the card beside it
    obs, _ = env.reset(seed=0)
    assert env.action_space.contains(np.asarray(pol(obs), np.float32))


def test_maskable_ppo_trains_the_macro_env(tmp_path):
    pytest.importorskip("sb3_contrib")
    from iarc_gym.cli import main

    out = tmp_path / "macro"
    rc = main(
        [
            "train",
            "--algo",
            "maskable_ppo",
            "--env",
            "iarc_gym/Mission7aMacro-v0",
            "--steps",
            "256",
            "--n-envs",
            "4",
            "--eval-episodes",
            "2",
            "--env-kwargs",
            "n_targets=2",
            "time_limit=30",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    card = json.loads((out / "card.json").read_text())
    assert card["env_kwargs"] == {"n_targets": 2, "time_limit": 30}


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--env", "iarc_gym/Nope-v0"], "Nope"),
        (["--env", "iarc_gym/Intercept-v0", "--env-kwargs", "oops"], "KEY=VALUE"),
        (["--env", "iarc_gym/Intercept-v0", "--env-kwargs", "bogus=1"], "bogus"),
        (["--env", "iarc_gym/Intercept-v0", "--algo", "maskable_ppo"], "no entry"),
        (["--env", "iarc_gym/Intercept-v0", "--seed", "100"], "seed"),
        (["--env", "iarc_gym/Intercept-v0", "--seed", "-1"], "argument --seed"),
        (["--env", "iarc_gym/Intercept-v0", "--n-envs", "-3"], "argument --n-envs"),
        (["--env", "iarc_gym/Intercept-v0", "--n-envs", "0"], "argument --n-envs"),
        (["--env", "iarc_gym/Intercept-v0", "--n-envs", "100000"], "argument --n-envs"),
        (["--env", "iarc_gym/Intercept-v0", "--eval-episodes", "-1"], "argument --eval-episodes"),
        (["--env", "iarc_gym/Intercept-v0", "--eval-episodes", "0"], "argument --eval-episodes"),
        (["--env", "iarc_gym/Intercept-v0", "--steps", "-1"], "argument --steps"),
        (["--env", "iarc_gym/Intercept-v0", "--steps", "1e11"], "argument --steps"),
        (["--env", "iarc_gym/Intercept-v0", "--steps", "0"], "--steps must be >= 1"),
        (["--env", "iarc_gym/Intercept-v0", "--critic-warmup", "-5"], "argument --critic-warmup"),
        (
            ["--env", "iarc_gym/Intercept-v0", "--bc", "pfpn", "--bc-rounds", "101"],
            "argument --bc-rounds",
        ),
        (
            ["--env", "iarc_gym/Intercept-v0", "--bc", "pfpn", "--bc-steps", "0"],
            "argument --bc-steps",
        ),
        (["--env", "iarc_gym/Intercept-v0", "--env-kwargs", "=1"], "KEY=VALUE"),
        (
            ["--env", "iarc_gym/Intercept-v0", "--env-kwargs", "layout=!!python/name:os.system"],
            "--env-kwargs layout is not plain YAML data",
        ),
        # a clone is fitted to the expert's whole action, not to a residual on a base
        (["--env", "mission7b_v0", "--bc", "pfpn", "--steps", "0"], "residual on planner"),
    ],
)
def test_bad_arguments_end_with_one_line_and_exit_2(tmp_path, capsys, argv, msg):

    assert main(["train", *argv, "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("iarc-gym train: error:") and msg in err and "\n" not in err


def test_bad_output_folders_end_with_one_line_and_exit_2(tmp_path, capsys):

    f = tmp_path / "file"
    f.write_text("not a folder")
    for out, msg in [
        (str(f), "is a file, not a folder"),
        (str(f / "x"), "is a file, so"),
        ("", "must name a folder"),
        ("  ", "must name a folder"),
    ]:
        assert main(["train", "--env", "iarc_gym/Intercept-v0", "--out", out, "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("iarc-gym train: error: argument --out:") and msg in err, err
        assert "\n" not in err
    assert f.read_text() == "not a folder"


def _ppo_file(tmp_path, name, env_kwargs=None, net_arch=(256, 256)):
    """A PPO model file of Mission7a-v0 (with ``env_kwargs``) and its card, untrained."""
    from stable_baselines3 import PPO

    from iarc_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("iarc_gym/Mission7a-v0", num_envs=2, seed=0, **(env_kwargs or {}))
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=16,
        batch_size=32,
        device="cpu",
        policy_kwargs={"net_arch": list(net_arch)},
    )
    folder = tmp_path / name
    folder.mkdir()
    model.save(folder / "model.zip")
    (folder / "card.json").write_text(
        json.dumps({"algorithm": "ppo", "env_id": "iarc_gym/Mission7a-v0"})
    )
    return folder / "model.zip"


@pytest.mark.parametrize(
    "made_with, run_with, msg",
    [
        ({"net_arch": (64,)}, [], "has another network than the hyperparameters' policy_kwargs"),
        (
            {"env_kwargs": {}},
            ["--env-kwargs", "obs_frame=relative"],
            "reads observations of shape (115,); iarc_gym/Mission7a-v0 with these env keyword "
            "arguments gives (187,)",
        ),
    ],
)
def test_an_init_model_that_does_not_fit_is_refused_before_the_run(
    tmp_path, capsys, made_with, run_with, msg
):
    from iarc_gym.cli import main

    path = _ppo_file(tmp_path, "init", **made_with)
    out = tmp_path / "out"
    assert (
        main(
            [
                "train",
                "--env",
                "iarc_gym/Mission7a-v0",
                "--init",
                str(path),
                "--trust-model",
                "--steps",
                "0",
                *run_with,
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"iarc-gym train: error: --init {path}") and msg in err, err
    assert "\n" not in err and not out.exists()


def test_hyperparameters_that_do_not_build_a_model_are_refused_before_the_run(tmp_path, capsys):
    from iarc_gym.cli import main

    hp = tmp_path / "hp.yml"
    argv = [
        "train",
        "--env",
        "iarc_gym/Intercept-v0",
        "--hyperparams",
        str(hp),
        "--out",
        str(tmp_path / "out"),
    ]
    hp.write_text("iarc_gym/Intercept-v0:\n  n_envs: 2\n  policy_kwargs: {bogus_key: 1}\n")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "do not build a ppo model" in err and "bogus_key" in err and "\n" not in err
    hp.write_text("iarc_gym/Intercept-v0:\n  n_envs: 2\n  n_stepz: 64\n")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"iarc-gym train: error: {hp}: iarc_gym/Intercept-v0: n_stepz: ppo takes "
        "no keyword 'n_stepz'"
    )
    assert not (tmp_path / "out").exists()


def test_rl_zoo_trains_and_enjoys_with_the_shipped_hyperparameters(tmp_path):
    pytest.importorskip("rl_zoo3")
    common = [
        "--algo",
        "ppo",
        "--env",
        "iarc_gym/Intercept-v0",
        "--gym-packages",
        "iarc_gym",
        "-f",
        str(tmp_path),
    ]
    subprocess.run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.train",
            *common,
            "--conf-file",
            str(ROOT / "hyperparams" / "ppo.yml"),
            "-n",
            "4096",
            "--eval-freq",
            "-1",
        ],
        check=True,
        cwd=tmp_path,
        capture_output=True,
        timeout=300,
    )
    assert list(tmp_path.glob("ppo/iarc_gym-Intercept-v0_1/*.zip"))
    subprocess.run(
        [sys.executable, "-m", "rl_zoo3.enjoy", *common, "-n", "200", "--no-render"],
        check=True,
        cwd=tmp_path,
        capture_output=True,
        timeout=300,
    )


def test_init_starts_from_a_policy_and_the_critic_warmup_leaves_its_actor(tmp_path, capsys):
    """``--init`` copies a model's networks and observation statistics; ``--critic-warmup``
    trains the value network alone (the actor bit-identical), then ``--steps`` train
    both (docs/training.md, "Fine-tuning a policy")."""
    pytest.importorskip("sb3_contrib")
    import torch
    from sb3_contrib import MaskablePPO

    from iarc_gym.agents.learned import file_sha256
    from iarc_gym.cli import main

    env = [
        "--algo",
        "maskable_ppo",
        "--env",
        "iarc_gym/Mission7aMacro-v0",
        "--n-envs",
        "4",
        "--eval-episodes",
        "2",
        "--env-kwargs",
        "n_targets=2",
        "time_limit=30",
        "--quiet",
    ]
    base = tmp_path / "base"
    assert main(["train", *env, "--steps", "256", "--out", str(base)]) == 0
    init = ["--init", str(base / "model.zip"), "--trust-model"]
    warm, tuned = tmp_path / "warm", tmp_path / "tuned"
    assert (
        main(["train", *env, *init, "--critic-warmup", "256", "--steps", "0", "--out", str(warm)])
        == 0
    )
    assert main(["train", *env, *init, "--steps", "256", "--out", str(tuned)]) == 0

    def nets(folder):
        sd = MaskablePPO.load(folder / "model.zip", device="cpu").policy.state_dict()
        actor = {k: v for k, v in sd.items() if "policy_net" in k or "action_net" in k}
        critic = {k: v for k, v in sd.items() if "value_net" in k}
        return actor, critic

    (a0, c0), (a1, c1), (a2, _) = nets(base), nets(warm), nets(tuned)
    assert all(torch.equal(a0[k], a1[k]) for k in a0) and len(a0) == 6
    assert not all(torch.equal(c0[k], c1[k]) for k in c0)
    assert not all(torch.equal(a0[k], a2[k]) for k in a0)
    cards = [json.loads((f / "card.json").read_text()) for f in (base, warm)]
    assert cards[1]["init"] == {"policy": "model.zip", "sha256": file_sha256(base / "model.zip")}
    assert cards[1]["critic_warmup_steps"] == 256
    assert cards[1]["obs_normalization"] == cards[0]["obs_normalization"]

    for argv, msg in [
        (init[:2], "refusing to load"),
        ([*init, "--bc", "planner_macro"], "pass one"),
        (["--critic-warmup", "64"], "needs --init"),
    ]:
        assert main(["train", *env, *argv, "--steps", "0", "--out", str(tmp_path / "x")]) == 2
        assert msg in capsys.readouterr().err
    assert (
        main(
            [
                "train",
                "--env",
                "iarc_gym/Intercept-v0",
                *init,
                "--out",
                str(tmp_path / "y"),
                "--quiet",
            ]
        )
        == 2
    )
    assert "is maskable_ppo on iarc_gym/Mission7aMacro-v0" in capsys.readouterr().err


def test_every_shipped_entry_builds_its_model_before_a_run():
    """The check ``iarc-gym train`` makes before a run (its model built once on the
    entry's worlds) passes for every entry of every file in hyperparams/."""
    import yaml

    pytest.importorskip("sb3_contrib")
    from iarc_gym.training.train import _dry_run, read_hyperparams

    for f in sorted((ROOT / "hyperparams").glob("*.yml")):
        if f.stem == "ppo_native":  # the native backend's keys (tests/training/test_native.py)
            continue
        algo = "maskable_ppo" if f.stem.startswith("maskable_ppo") else f.stem
        for env_id in yaml.safe_load(f.read_text()):
            spec = read_hyperparams(algo, env_id, f)
            _dry_run(spec, algo, env_id, spec.env_kwargs, 2)
