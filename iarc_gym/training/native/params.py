"""The native PPO's hyperparameters (:class:`NativePPOParams`) and their file,
``hyperparams/ppo_native.yml``, read as plain data (:mod:`iarc_gym.training.native`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

NATIVE_HYPERPARAMS = Path(__file__).resolve().parents[3] / "hyperparams" / "ppo_native.yml"
"""The native backend's hyperparameter file: one entry per env id, keys of
:class:`NativePPOParams`."""


ACTIVATIONS = ("tanh", "relu")


@dataclass(frozen=True)
class NativePPOParams:
    """PPO's hyperparameters for :func:`train_native` (the defaults suit Mission7a's
    ladder on 2 cores).

    n_envs: worlds stepped at once, 1 to 65,536.
    n_steps: steps of every world per rollout (a rollout is ``n_envs x n_steps`` samples).
    n_timesteps: env steps of the run (all worlds together).
    n_epochs: passes over each rollout; n_minibatches: minibatches per pass.
    gamma, gae_lambda: discount and GAE's lambda, in (0, 1].
    learning_rate: Adam's step size (``anneal_lr``: falls linearly to 0 over the run).
    clip_range: PPO's ratio clip; ent_coef, vf_coef: loss weights; max_grad_norm: clip.
    net_arch: hidden widths of the actor and of the critic (each its own MLP).
    activation: ``tanh`` or ``relu``. log_std_init: the Gaussian's initial log std.
    norm_obs: normalise observations by running statistics, clipped at ``clip_obs``.
    """

    n_envs: int = 1024
    n_steps: int = 64
    n_timesteps: int = 10_000_000
    n_epochs: int = 4
    n_minibatches: int = 4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    learning_rate: float = 3e-4
    anneal_lr: bool = True
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    log_std_init: float = -0.5
    norm_obs: bool = True
    clip_obs: float = 10.0

    def __post_init__(self) -> None:
        for name, low, high in (
            ("n_envs", 1, 1 << 16),
            ("n_steps", 1, 1 << 16),
            ("n_timesteps", 1, 10**11),
            ("n_epochs", 1, 1000),
            ("n_minibatches", 1, 1 << 16),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not low <= v <= high:
                raise ValueError(f"{name} must be an int in [{low}, {high}], got {v!r}")
        if self.n_minibatches > self.n_envs * self.n_steps:
            raise ValueError(
                f"n_minibatches ({self.n_minibatches}) is more than the samples of "
                f"a rollout ({self.n_envs * self.n_steps})"
            )
        for name, low, high, low_open in (
            ("gamma", 0.0, 1.0, True),
            ("gae_lambda", 0.0, 1.0, False),
            ("learning_rate", 0.0, 1.0, True),
            ("clip_range", 0.0, 10.0, True),
            ("ent_coef", 0.0, 10.0, False),
            ("vf_coef", 0.0, 100.0, False),
            ("max_grad_norm", 0.0, 1e6, True),
            ("log_std_init", -20.0, 5.0, False),
            ("clip_obs", 0.0, 1e6, True),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"{name} must be a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v) or v > high or v < low or (low_open and v == low):
                side = "(" if low_open else "["
                raise ValueError(f"{name} must be in {side}{low}, {high}], got {v}")
        arch = self.net_arch
        if (
            not isinstance(arch, (list, tuple))
            or not 1 <= len(arch) <= 8
            or not all(
                isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= 4096 for w in arch
            )
        ):
            raise ValueError(f"net_arch must be 1 to 8 widths in [1, 4096], got {arch!r}")
        object.__setattr__(self, "net_arch", tuple(arch))
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, got {self.activation!r}")
        for name in ("anneal_lr", "norm_obs"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be true or false, got {getattr(self, name)!r}")

    @property
    def batch_size(self) -> int:
        """Samples per rollout."""
        return self.n_envs * self.n_steps


def read_native_params(
    env_id: str, path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> NativePPOParams:
    """The :class:`NativePPOParams` of :func:`read_native_entry`."""
    return read_native_entry(env_id, path, overrides)[0]


def read_native_entry(
    env_id: str, path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> tuple[NativePPOParams, dict[str, Any]]:
    """``env_id``'s entry of the native hyperparameter file (``path``, default
    :data:`NATIVE_HYPERPARAMS`; plain YAML data) with ``overrides`` on top, as its
    :class:`NativePPOParams` and its ``env_kwargs`` (a mapping of the env's keyword
    arguments, as in RL Zoo's files); an id without an entry takes the defaults and no
    keywords. ``ValueError`` naming the file and key otherwise."""
    from ..hyperparams import load_yaml

    where = str(path) if path is not None else "hyperparams/ppo_native.yml"
    p = Path(path) if path is not None else NATIVE_HYPERPARAMS
    entry: dict[str, Any] = {}
    if path is not None or p.is_file():
        if not p.is_file():
            raise ValueError(f"no hyperparameter file {where}")
        data = load_yaml(p.read_text(), where)
        if not isinstance(data, dict):
            raise ValueError(f"{where} must map env ids to entries")
        entry = data.get(env_id) or {}
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: {env_id} must be a mapping of hyperparameters")
    entry = {**entry, **dict(overrides or {})}
    env_kwargs = entry.pop("env_kwargs", None) or {}
    if not isinstance(env_kwargs, dict) or not all(isinstance(k, str) for k in env_kwargs):
        raise ValueError(f"{where}: {env_id}: env_kwargs must be a mapping of keyword names")
    known = {f.name for f in dataclasses.fields(NativePPOParams)}
    for k in entry:
        if k not in known:
            valid = ", ".join(sorted(known | {"env_kwargs"}))
            raise ValueError(f"{where}: {env_id}: unknown key {k!r}; valid: {valid}")
    if "n_timesteps" in entry and isinstance(entry["n_timesteps"], float):
        if not entry["n_timesteps"].is_integer():
            raise ValueError(f"{where}: {env_id}: n_timesteps must be a count")
        entry["n_timesteps"] = int(entry["n_timesteps"])
    if isinstance(entry.get("net_arch"), list):
        entry["net_arch"] = tuple(entry["net_arch"])
    try:
        return NativePPOParams(**entry), env_kwargs
    except (TypeError, ValueError) as e:
        raise type(e)(f"{where}: {env_id}: {e}") from None
