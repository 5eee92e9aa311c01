"""Hyperparameter files are pure data: RL Zoo's YAML read through a closed grammar, no
text evaluated, so an attack in a file is refused by name and runs nothing
(docs/training.md, "Hyperparameter files")."""

from __future__ import annotations

from pathlib import Path

import pytest

from iarc_gym.cli import main
from iarc_gym.training import hyperparams as H

pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")
ROOT = Path(__file__).resolve().parents[2]
# RL Zoo's format; ppo_native.yml holds the native backend's keys (tests/training/test_native.py)
FILES = sorted(f for f in (ROOT / "hyperparams").glob("*.yml") if f.stem != "ppo_native")


def _algo(path: Path) -> str:
    return "maskable_ppo" if path.stem.startswith("maskable_ppo") else path.stem


def _entries():
    import yaml

    for f in FILES:
        for env_id in yaml.safe_load(f.read_text()):
            yield pytest.param(f, env_id, id=f"{f.name}:{env_id}")


def _old_eval(text):
    """How ``iarc-gym train`` read RL Zoo's text before the grammar (a reference for the
    shipped files only, which the repository holds)."""
    if text is None:
        return {}
    return eval(str(text), {"__builtins__": {}}, {"dict": dict, "nn": torch.nn})  # noqa: S307


def test_there_are_shipped_files():
    assert {f.name for f in FILES} >= {"ppo.yml", "sac.yml", "maskable_ppo.yml"}


@pytest.mark.parametrize("path, env_id", list(_entries()))
def test_every_shipped_entry_loads_to_the_objects_it_gave_before(path, env_id):
    """Each entry of every file in hyperparams/ gives the policy keywords and the
    normalisation it gave when its text was evaluated, and the algorithm keywords as
    the file writes them."""
    from iarc_gym.training.train import load_hyperparams, read_hyperparams

    pytest.importorskip("sb3_contrib")
    raw = load_hyperparams(_algo(path), env_id, path)
    spec = read_hyperparams(_algo(path), env_id, path)
    assert spec.policy_kwargs == _old_eval(raw.get("policy_kwargs"))
    norm = raw.get("normalize")
    if norm:
        old = {"norm_obs": True, "norm_reward": False, "clip_obs": 10.0, **_old_eval(norm)}
        assert spec.normalize == {k: old[k] for k in ("norm_obs", "norm_reward", "clip_obs")}
    else:
        assert spec.normalize is None
    zoo = {
        "n_envs",
        "n_timesteps",
        "policy",
        "policy_kwargs",
        "normalize",
        "env_wrapper",
        "env_kwargs",
    }
    assert spec.algo_kwargs == {k: v for k, v in raw.items() if k not in zoo}
    assert spec.n_envs == raw["n_envs"] and spec.n_timesteps == int(raw["n_timesteps"])
    assert spec.env_kwargs == (raw.get("env_kwargs") or {}) and spec.raw == raw


def test_rl_zoo_text_and_plain_mappings_give_the_same_keywords():
    from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike

    text = (
        "dict(net_arch=dict(pi=[64, 64], vf=[32]), activation_fn=nn.ReLU, "
        "optimizer_class=th.optim.AdamW, optimizer_kwargs=dict(eps=1e-5, "
        "betas=(0.9, 0.99)), log_std_init=-2, ortho_init=False)"
    )
    want = {
        "net_arch": {"pi": [64, 64], "vf": [32]},
        "activation_fn": torch.nn.ReLU,
        "optimizer_class": torch.optim.AdamW,
        "optimizer_kwargs": {"eps": 1e-5, "betas": (0.9, 0.99)},
        "log_std_init": -2,
        "ortho_init": False,
    }
    assert H.policy_kwargs(text) == want
    mapping = {
        "net_arch": {"pi": [64, 64], "vf": [32]},
        "activation_fn": "ReLU",
        "optimizer_class": "torch.optim.AdamW",
        "optimizer_kwargs": {"eps": 1e-5, "betas": (0.9, 0.99)},
        "log_std_init": -2,
        "ortho_init": False,
    }
    assert H.policy_kwargs(mapping) == want
    for name in H.ACTIVATIONS:
        assert H.policy_kwargs(f"dict(activation_fn=nn.{name})")["activation_fn"] is getattr(
            torch.nn, name
        )
    assert H.policy_kwargs({"optimizer_class": "RMSpropTFLike"})["optimizer_class"] is (
        RMSpropTFLike
    )
    assert H.normalize_kwargs("{'norm_obs': True, 'norm_reward': False}") == {
        "norm_obs": True,
        "norm_reward": False,
        "clip_obs": 10.0,
    }
    assert H.normalize_kwargs({"clip_obs": 5.0, "epsilon": 1e-6}) == {
        "norm_obs": True,
        "norm_reward": False,
        "clip_obs": 5.0,
        "epsilon": 1e-6,
    }
    assert H.normalize_kwargs(True)["norm_obs"] and H.normalize_kwargs(False) is None


def test_a_tuner_s_numpy_samples_are_numbers_and_the_card_stays_json():
    import json

    import numpy as np

    spec = H.parse_hyperparams(
        {"n_epochs": np.int64(5), "gamma": np.float64(0.9), "n_envs": np.int64(4)},
        "ppo",
        "f.yml: E",
    )
    assert spec.algo_kwargs == {"n_epochs": 5, "gamma": 0.9} and spec.n_envs == 4
    assert type(spec.algo_kwargs["n_epochs"]) is int
    assert json.loads(json.dumps(spec.raw)) == {"n_epochs": 5, "gamma": 0.9, "n_envs": 4}


def test_linear_schedules_fall_from_their_start_to_zero():
    from stable_baselines3.common.utils import LinearSchedule

    s = H.schedule("lin_3e-4", "learning_rate")
    assert isinstance(s, LinearSchedule)
    assert s(1.0) == pytest.approx(3e-4) and s(0.5) == pytest.approx(1.5e-4) and s(0.0) == 0
    assert H.schedule(0.2, "clip_range") == 0.2
    spec = H.parse_hyperparams(
        {"learning_rate": "lin_1e-3", "clip_range": "lin_0.2", "n_steps": 64}, "ppo", "f.yml: E"
    )
    assert spec.algo_kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    assert spec.algo_kwargs["clip_range"](1.0) == pytest.approx(0.2)
    for bad in ("lin_", "lin_x", "lin_-1", "lin_nan", "cos_3e-4", "3e-4"):
        with pytest.raises(ValueError, match="learning_rate"):
            H.parse_hyperparams({"learning_rate": bad}, "ppo", "f.yml: E")
    sac = H.parse_hyperparams(
        {"ent_coef": "auto_0.1", "target_entropy": "auto", "train_freq": [1, "episode"]},
        "sac",
        "f.yml: E",
    )
    assert sac.algo_kwargs == {
        "ent_coef": "auto_0.1",
        "target_entropy": "auto",
        "train_freq": (1, "episode"),
    }


@pytest.mark.parametrize(
    "entry, key",
    [
        ({"policy_kwargs": "dict(activation_fn=os.system)"}, "activation_fn"),
        ({"policy_kwargs": "dict(activation_fn=nn.Module)"}, "activation_fn"),
        ({"policy_kwargs": "dict(optimizer_class=pickle.loads)"}, "optimizer_class"),
        ({"policy_kwargs": "dict(net_arch=[64, 'x'])"}, "net_arch"),
        ({"policy_kwargs": "dict(net_arch=[dict(pi=[64], vf=[64])])"}, "net_arch"),
        ({"policy_kwargs": "dict(net_arch=[-3])"}, "net_arch"),
        ({"policy_kwargs": "dict(features_extractor_class=nn.Linear)"}, "features_extractor"),
        ({"policy_kwargs": "dict(log_std_init=nn.Tanh)"}, "log_std_init"),
        ({"policy_kwargs": "dict(squash_output='yes')"}, "squash_output"),
        ({"policy_kwargs": "dict(x=lambda: 0)"}, "policy_kwargs: x"),
        ({"policy_kwargs": "dict(**{'a': 1})"}, "policy_kwargs"),
        ({"policy_kwargs": "dict(a=1e999)"}, "policy_kwargs: a"),
        ({"policy_kwargs": "[" * 1900 + "]" * 1900}, "policy_kwargs"),
        ({"policy_kwargs": "x" * 5000}, "policy_kwargs"),
        ({"policy_kwargs": "dict(net_arch=[64]"}, "policy_kwargs"),
        ({"normalize": "{'norm_obs': True, 'norm_reward': True}"}, "normalize"),
        ({"normalize": "{'clip_obs': -1}"}, "normalize: clip_obs"),
        ({"normalize": "{'bogus': 1}"}, "bogus"),
        ({"normalize": "open('x')"}, "normalize"),
        ({"policy": "os.system"}, "policy"),
        ({"n_envs": 0}, "n_envs"),
        ({"n_envs": -3}, "n_envs"),
        ({"n_envs": 2.5}, "n_envs"),
        ({"n_timesteps": 1e12}, "n_timesteps"),
        ({"n_timesteps": "2e6"}, "n_timesteps"),
        ({"gamma": "0.99"}, "gamma"),
        ({"replay_buffer_class": "HerReplayBuffer"}, "replay_buffer_class"),
        ({"device": "cuda"}, "device"),
        ({"callback": "my.module.Callback"}, "callback"),
        ({"vec_env_wrapper": "my.module.Wrapper"}, "vec_env_wrapper"),
        ({"frame_stack": 4}, "frame_stack"),
        ({"env_wrapper": "os.system"}, "env_wrapper"),
        ({"env_kwargs": [1, 2]}, "env_kwargs"),
        ({"train_freq": [4, "minutes"]}, "train_freq"),
        ({"ent_coef": "auto_x"}, "ent_coef"),
    ],
)
def test_anything_outside_the_grammar_is_refused_by_key(entry, key):
    algo = "sac" if {"train_freq", "ent_coef"} & set(entry) else "ppo"
    with pytest.raises(ValueError, match=key) as e:
        H.parse_hyperparams(entry, algo, "f.yml: iarc_gym/Intercept-v0")
    msg = str(e.value)
    assert msg.startswith("f.yml: iarc_gym/Intercept-v0") and "\n" not in msg


PAYLOADS = {
    # the builtins of a module reached through an allowed name
    "builtins": "nn.__builtins__['__import__']('os').system('touch {marker}')",
    # the object graph of a literal: subprocess.Popen from object's subclasses
    "subclasses": "[c for c in ().__class__.__base__.__subclasses__() "
    "if c.__name__ == 'Popen'][0](['touch', '{marker}'])",
    "getattr": "dict(net_arch=[64], activation_fn=getattr(nn, 'Tanh'), "
    "x=__import__('os').system('touch {marker}'))",
}


def _hp_file(tmp_path, key, value):
    import json

    f = tmp_path / "hp.yml"
    # JSON is YAML: the payload text stays as it is written
    f.write_text(f"iarc_gym/Intercept-v0:\n  n_envs: 2\n  {key}: {json.dumps(value)}\n")
    return f


@pytest.mark.parametrize("payload", sorted(PAYLOADS))
@pytest.mark.parametrize("key", ["policy_kwargs", "normalize"])
def test_a_code_payload_in_a_file_is_refused_and_never_runs(tmp_path, capsys, key, payload):
    marker = tmp_path / "ran"
    f = _hp_file(tmp_path, key, PAYLOADS[payload].format(marker=marker))
    for cmd in (["train", "--steps", "64"], ["tune", "--samples", "1", "--steps", "64"]):
        if cmd[0] == "tune":
            pytest.importorskip("ray")
        rc = main(
            [
                *cmd,
                "--env",
                "iarc_gym/Intercept-v0",
                "--hyperparams",
                str(f),
                "--out",
                str(tmp_path / "out"),
            ]
        )
        err = capsys.readouterr().err.strip()
        assert rc == 2 and not marker.exists()
        assert err.startswith(f"iarc-gym {cmd[0]}: error: {f}: iarc_gym/Intercept-v0: {key}")
        assert "\n" not in err
    assert not (tmp_path / "out").exists()


def test_a_python_tag_in_a_file_is_refused_and_never_runs(tmp_path, capsys):
    marker = tmp_path / "ran"
    f = tmp_path / "hp.yml"
    f.write_text(
        "iarc_gym/Intercept-v0:\n  n_envs: !!python/object/apply:os.system\n"
        f"    ['touch {marker}']\n"
    )
    assert (
        main(
            [
                "train",
                "--env",
                "iarc_gym/Intercept-v0",
                "--hyperparams",
                str(f),
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert not marker.exists() and "\n" not in err
    assert err.startswith(f"iarc-gym train: error: {f} is not plain YAML data")
    assert "python/object/apply:os.system" in err


@pytest.mark.parametrize(
    "tag",
    [
        "!!python/object/apply:os.system",
        "!!python/name:os.system",
        "!!python/object/new:subprocess.Popen",
    ],
)
def test_a_python_tag_in_env_kwargs_is_refused_and_never_runs(tmp_path, capsys, tag):
    marker = tmp_path / "ran"
    item = f"layout={tag} [['touch', '{marker}']]"
    assert (
        main(
            [
                "train",
                "--env",
                "iarc_gym/Intercept-v0",
                "--env-kwargs",
                item,
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert not marker.exists() and "\n" not in err
    assert err.startswith("iarc-gym train: error: --env-kwargs layout is not plain YAML data")


def test_a_yaml_text_error_is_one_line_naming_where():
    with pytest.raises(ValueError, match=r"^x\.yml is not plain YAML data: .*line 2"):
        H.load_yaml("a: 1\n b: [\n", "x.yml")
