"""What a native run writes: its policy as a Stable-Baselines3 PPO file with its card,
and ``curve.png`` (:mod:`iarc_gym.training.native`)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from ..machine import machine_fields, parameters_sha256
from .model import _torch
from .params import NativePPOParams


def _save(net, stats, p: NativePPOParams, env, env_id, env_kwargs, path: Path, **run) -> Path:
    """``path``: the policy as a Stable-Baselines3 PPO file, with its card beside it
    (``card.json`` for ``model.zip``, ``<stem>.json`` for a checkpoint)."""
    import warnings

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch = _torch()
    act = torch.nn.Tanh if p.activation == "tanh" else torch.nn.ReLU
    arch = list(p.net_arch)
    obs_space, act_space = env.single_observation_space, env.single_action_space

    class _Spaces:  # the smallest env SB3 builds a model on
        import gymnasium as _gym

        class E(_gym.Env):
            observation_space, action_space = obs_space, act_space

            def reset(self, *, seed=None, options=None):
                return self.observation_space.sample(), {}

            def step(self, a):
                return self.observation_space.sample(), 0.0, True, False, {}

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = PPO(
            "MlpPolicy",
            DummyVecEnv([_Spaces.E]),
            device="cpu",
            verbose=0,
            n_steps=p.n_steps,
            batch_size=max(2, p.batch_size // p.n_minibatches),
            n_epochs=p.n_epochs,
            gamma=p.gamma,
            gae_lambda=p.gae_lambda,
            learning_rate=p.learning_rate,
            clip_range=p.clip_range,
            ent_coef=p.ent_coef,
            vf_coef=p.vf_coef,
            max_grad_norm=p.max_grad_norm,
            policy_kwargs=dict(
                net_arch=dict(pi=arch, vf=arch), activation_fn=act, log_std_init=p.log_std_init
            ),
        )
    model.policy.load_state_dict(net.state_dict())
    model.save(path)
    card = _card(p, env_id, env_kwargs, path, stats, **run)
    card_path = path.parent / "card.json" if path.name == "model.zip" else path.with_suffix(".json")
    card_path.write_text(json.dumps(card, indent=2) + "\n")
    return path


def _card(
    p: NativePPOParams,
    env_id,
    env_kwargs,
    path: Path,
    stats,
    *,
    seed,
    steps,
    wall,
    threads,
    first,
    env_time,
    hyperparams_entry,
    eval_seed,
    eval_episodes,
) -> dict:

    from ...agents.learned import file_sha256

    return {
        "algorithm": "ppo",
        "backend": "native",
        "env_id": env_id,
        "env_kwargs": _jsonable(env_kwargs),
        "policy": "MlpPolicy",
        "hyperparams": hyperparams_entry or dataclasses.asdict(p),
        "native_params": {
            k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(p).items()
        },
        "residual": None,
        "obs_normalization": stats.card() if stats is not None else None,
        "n_envs": p.n_envs,
        "steps": int(steps),
        "seed": seed,
        "train_seeds": [first, first + p.n_envs - 1],
        "train_seeds_note": "each world's generator goes on from its seed at every reset",
        "eval_during_training_seeds": [eval_seed, eval_seed + eval_episodes - 1],
        "wall_time_s": round(float(wall), 1),
        "env_time_s": round(float(env_time), 1),
        "env_steps_per_s": round(steps / wall) if wall > 0 else None,
        **machine_fields(threads),
        "sha256": file_sha256(path),
        "parameters_sha256": parameters_sha256(path),
    }


def _jsonable(v):
    """``v`` as JSON data: a dataclass (a :class:`~iarc_gym.rules.MissionRules`) as the
    mapping of its fields."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return _jsonable(dataclasses.asdict(v))
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.integer, np.floating, np.bool_)):
        return v.item()
    return v


def _curves(out: Path) -> Path | None:
    """``curve.png``: the evaluation return and herded (mean and range over episodes)
    against env steps and against wall time."""
    f = out / "eval" / "evaluations.npz"
    if not f.is_file():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = np.load(f)
    have_herded = np.isfinite(d["herded"]).any()
    rows = 2 if have_herded else 1
    fig, axes = plt.subplots(rows, 2, figsize=(8, 2.8 * rows), dpi=110, squeeze=False)
    for row, (key, label) in enumerate(
        (("results", "evaluation return"), ("herded", "herded (green edge)"))[:rows]
    ):
        y = d[key]
        for col, (xk, xl) in enumerate(
            (("timesteps", "environment steps"), ("wall_s", "wall time, s"))
        ):
            ax = axes[row, col]
            ax.plot(d[xk], np.nanmean(y, axis=1), marker="o", ms=3)
            ax.fill_between(d[xk], np.nanmin(y, axis=1), np.nanmax(y, axis=1), alpha=0.2)
            ax.set_xlabel(xl)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "curve.png"
    fig.savefig(path)
    plt.close(fig)
    return path
