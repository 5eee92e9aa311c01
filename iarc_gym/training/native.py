"""PPO on the suite's native vector env, in plain PyTorch: training at the world's speed.

    iarc-gym train --backend native --env iarc_gym/Mission7a-Herd1-v0 --out runs/herd1

Stable-Baselines3 steps a ``VecEnv`` of a few worlds and runs its policy on each step's
small batch, so at 16 worlds the policy's forward pass, not the world, sets the rate
(docs/training.md, "Training at the world's speed"). This trainer instead:

- steps thousands of worlds of one native ``VectorEnv`` (``gym.make_vec(...,
  vectorization_mode="vector_entry_point")``, ``AutoresetMode.SAME_STEP``), so each call
  of the compiled world advances every world at once;
- acts with a small MLP (:class:`ActorCritic`: separate actor and critic, ``[64, 64]``
  tanh by default) on the whole batch at once, without per-step Python objects;
- keeps running observation statistics (mean and variance over every observation seen,
  as SB3's ``VecNormalize`` does) and writes them into every checkpoint's card, so any
  checkpoint of a stopped run evaluates as it was trained;
- writes its policy as a Stable-Baselines3 ``PPO`` file (``model.zip``, the same network
  under the same parameter names as SB3's ``MlpPolicy`` with ``net_arch=dict(pi=...,
  vf=...)``), so ``iarc-gym benchmark --policies FILE --trust-model``, ``LearnedPolicy``
  and RL Zoo's tooling load it unchanged.

The update is PPO's (Schulman et al., 2017): generalised advantage estimation (gamma,
lambda), a clipped surrogate, a value loss, an entropy bonus, Adam with a gradient-norm
clip, minibatches of the rollout reshuffled every epoch. A world cut by the clock or
``max_episode_steps`` bootstraps from the value of its last observation; a terminated
one does not. Hyperparameters: :class:`NativePPOParams` (``hyperparams/ppo_native.yml``
holds one entry per env id, read as plain data). Same seed, same machine, same thread
count: the same parameters, bit for bit.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .machine import machine_fields, parameters_sha256

__all__ = [
    "read_native_entry",
    "NativePPOParams",
    "ActorCritic",
    "RunningStats",
    "read_native_params",
    "train_native",
    "evaluate_native",
    "NATIVE_HYPERPARAMS",
]

NATIVE_HYPERPARAMS = Path(__file__).resolve().parents[2] / "hyperparams" / "ppo_native.yml"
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
    from .hyperparams import load_yaml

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


def _torch():
    try:
        import torch
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError("the native backend needs PyTorch: pip install 'iarc-gym[train]'") from e
    return torch


class RunningStats:
    """The running mean and variance of every observation seen (Chan et al.'s parallel
    update, as SB3's ``RunningMeanStd``; float64), for observation normalisation:
    ``clip((obs - mean) / sqrt(var + epsilon), -clip, clip)``."""

    epsilon = 1e-8

    def __init__(self, size: int, clip: float) -> None:
        self.mean = np.zeros(size)
        self.var = np.ones(size)
        self.count = 1e-4
        self.clip = float(clip)

    def update(self, x: np.ndarray) -> None:
        m, v, n = x.mean(axis=0, dtype=np.float64), x.var(axis=0, dtype=np.float64), len(x)
        d = m - self.mean
        tot = self.count + n
        self.mean = self.mean + d * n / tot
        self.var = (self.var * self.count + v * n + d * d * self.count * n / tot) / tot
        self.count = tot

    def card(self) -> dict[str, Any]:
        """The card's ``obs_normalization`` (the fields :class:`~iarc_gym.agents.learned.
        LearnedPolicy` applies)."""
        return {
            "mean": [float(v) for v in self.mean],
            "var": [float(v) for v in self.var],
            "clip": self.clip,
            "epsilon": self.epsilon,
        }


def ActorCritic(n_obs: int, n_act: int, params: NativePPOParams):  # noqa: N802
    """The policy network: an actor MLP to the Gaussian's mean, a state-independent log
    std, and a critic MLP to the value; laid out and initialised as SB3's
    ``ActorCriticPolicy`` (orthogonal, gain sqrt 2 in the hidden layers, 0.01 for the
    mean and 1 for the value), so that its ``state_dict`` is an ``MlpPolicy``'s."""
    torch = _torch()
    nn = torch.nn
    act = nn.Tanh if params.activation == "tanh" else nn.ReLU

    def mlp():
        layers, w = [], n_obs
        for h in params.net_arch:
            lin = nn.Linear(w, h)
            nn.init.orthogonal_(lin.weight, math.sqrt(2))
            nn.init.zeros_(lin.bias)
            layers += [lin, act()]
            w = h
        return nn.Sequential(*layers)

    class _Extractor(nn.Module):
        def __init__(self):
            super().__init__()
            self.policy_net = mlp()
            self.value_net = mlp()

    class _AC(nn.Module):
        def __init__(self):
            super().__init__()
            self.mlp_extractor = _Extractor()
            w = params.net_arch[-1]
            self.action_net = nn.Linear(w, n_act)
            self.value_net = nn.Linear(w, 1)
            nn.init.orthogonal_(self.action_net.weight, 0.01)
            nn.init.zeros_(self.action_net.bias)
            nn.init.orthogonal_(self.value_net.weight, 1.0)
            nn.init.zeros_(self.value_net.bias)
            self.log_std = nn.Parameter(torch.full((n_act,), float(params.log_std_init)))

        def mean(self, x):
            return self.action_net(self.mlp_extractor.policy_net(x))

        def value(self, x):
            return self.value_net(self.mlp_extractor.value_net(x)).squeeze(-1)

    return _AC()


def _make_vec(env_id: str, n: int, env_kwargs: dict[str, Any]):
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    import iarc_gym  # noqa: F401  (registers the ids)

    return gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **env_kwargs,
    )


def _check_spaces(env, env_id: str) -> tuple[int, int]:
    from gymnasium import spaces

    obs, act = env.single_observation_space, env.single_action_space
    if not isinstance(obs, spaces.Box) or len(obs.shape) != 1:
        raise ValueError(
            f"the native backend trains on flat Box observations; {env_id} gives {obs}"
        )
    if not isinstance(act, spaces.Box) or len(act.shape) != 1:
        raise ValueError(f"the native backend trains Box actions; {env_id} acts in {act}")
    if not (np.all(act.low == -1.0) and np.all(act.high == 1.0)):
        raise ValueError(f"the native backend trains actions in [-1, 1]; {env_id} acts in {act}")
    return obs.shape[0], act.shape[0]


def evaluate_native(
    net,
    stats: RunningStats | None,
    env_id: str,
    env_kwargs: dict[str, Any],
    *,
    episodes: int,
    seed: int,
) -> dict[str, np.ndarray]:
    """``episodes`` episodes of the deterministic policy (the Gaussian's mean, clipped),
    one world each, from seeds ``seed, seed + 1, ...``: their return, length and final
    ``herded`` (when the env reports it), as arrays."""
    torch = _torch()
    env = _make_vec(env_id, episodes, env_kwargs)
    try:
        obs, _ = env.reset(seed=[seed + i for i in range(episodes)])
        ret = np.zeros(episodes)
        length = np.zeros(episodes, np.int64)
        herded = np.full(episodes, np.nan)
        live = np.ones(episodes, bool)
        with torch.no_grad():
            while live.any():
                x = _norm(obs, stats)
                a = net.mean(torch.from_numpy(x)).clamp(-1.0, 1.0).numpy()
                obs, r, term, trunc, info = env.step(a)
                ret[live] += r[live]
                length[live] += 1
                done = (term | trunc) & live
                if done.any():
                    fin = info.get("final_info", {})
                    if "herded" in fin:
                        herded[done] = np.asarray(fin["herded"])[done]
                    live &= ~done
    finally:
        env.close()
    return {"return": ret, "length": length, "herded": herded}


def _norm(obs: np.ndarray, stats: RunningStats | None) -> np.ndarray:
    x = np.asarray(obs, np.float64)
    if stats is not None:
        x = np.clip((x - stats.mean) / np.sqrt(stats.var + stats.epsilon), -stats.clip, stats.clip)
    return x.astype(np.float32)


def train_native(
    env_id: str,
    *,
    seed: int = 0,
    out: str | Path = "runs/run",
    params: NativePPOParams | None = None,
    env_kwargs: dict[str, Any] | None = None,
    eval_episodes: int = 16,
    n_evals: int = 10,
    progress: bool = True,
    torch_threads: int | None = None,
    first_seed: int | None = None,
    eval_seed: int | None = None,
    hyperparams_entry: dict | None = None,
) -> Path:
    """Train PPO on ``env_id`` with :class:`NativePPOParams` ``params`` (module
    docstring); returns ``OUT/model.zip``. World ``i`` starts from seed ``first_seed +
    i`` (default ``TRAIN_SEED_BASE + 100,000 x seed``); ``n_evals`` evaluations of
    ``eval_episodes`` episodes on development seeds during the run, each with a
    checkpoint and its card; ``OUT/eval/evaluations.npz`` holds their steps, wall times,
    returns and herded."""
    from .train import EVAL_DURING_TRAINING, TRAIN_SEED_BASE

    torch = _torch()
    p = params or NativePPOParams()
    env_kwargs = dict(env_kwargs or {})
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 100:
        raise ValueError(f"seed must be an int in [0, 100), got {seed!r}")
    first = TRAIN_SEED_BASE + 100_000 * seed if first_seed is None else int(first_seed)
    eval_seed = EVAL_DURING_TRAINING if eval_seed is None else int(eval_seed)
    out = Path(out)
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    (out / "eval").mkdir(exist_ok=True)
    threads = torch_threads or min(2, os.cpu_count() or 1)
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    env = _make_vec(env_id, p.n_envs, env_kwargs)
    n_obs, n_act = _check_spaces(env, env_id)
    net = ActorCritic(n_obs, n_act, p)
    opt = torch.optim.Adam(net.parameters(), lr=p.learning_rate, eps=1e-5)
    stats = RunningStats(n_obs, p.clip_obs) if p.norm_obs else None
    gen = torch.Generator().manual_seed(seed)
    n, t_len = p.n_envs, p.n_steps
    obs_buf = torch.zeros((t_len, n, n_obs))
    act_buf = torch.zeros((t_len, n, n_act))
    logp_buf = torch.zeros((t_len, n))
    val_buf = torch.zeros((t_len + 1, n))
    rew_buf = torch.zeros((t_len, n))
    done_buf = torch.zeros((t_len, n))
    iterations = max(1, -(-p.n_timesteps // p.batch_size))
    eval_every = max(1, iterations // max(1, n_evals))
    log: dict[str, list] = {
        k: [] for k in ("timesteps", "wall_s", "results", "ep_lengths", "herded", "ep_rew_mean")
    }
    bar = _bar(iterations * p.batch_size, progress)
    ep_ret = np.zeros(n)
    recent: list[float] = []
    env_time = 0.0
    t0 = time.perf_counter()

    def save(path: Path, steps: int, wall: float) -> Path:
        return _save(
            net,
            stats,
            p,
            env,
            env_id,
            env_kwargs,
            path,
            seed=seed,
            steps=steps,
            wall=wall,
            threads=threads,
            first=first,
            env_time=env_time,
            hyperparams_entry=hyperparams_entry,
            eval_seed=eval_seed,
            eval_episodes=eval_episodes,
        )

    obs, _ = env.reset(seed=[first + i for i in range(n)])
    try:
        for it in range(iterations):
            if p.anneal_lr:
                for g in opt.param_groups:
                    g["lr"] = p.learning_rate * (1.0 - it / iterations)
            net.eval()
            with torch.no_grad():
                for t in range(t_len):
                    if stats is not None:
                        stats.update(np.asarray(obs, np.float64))
                    x = torch.from_numpy(_norm(obs, stats))
                    mean = net.mean(x)
                    std = net.log_std.exp()
                    a = mean + std * torch.randn(mean.shape, generator=gen)
                    logp = _logp(a, mean, net.log_std)
                    obs_buf[t], act_buf[t], logp_buf[t] = x, a, logp
                    val_buf[t] = net.value(x)
                    te = time.perf_counter()
                    obs, r, term, trunc, info = env.step(a.clamp(-1.0, 1.0).numpy())
                    env_time += time.perf_counter() - te
                    r = np.asarray(r, np.float64)
                    ep_ret += r
                    ended = term | trunc
                    if trunc.any():  # the clock cut it: bootstrap from its last observation
                        idx = np.flatnonzero(trunc)
                        last = np.stack([info["final_obs"][i] for i in idx])
                        v = net.value(torch.from_numpy(_norm(last, stats))).numpy()
                        r = r.copy()
                        r[idx] += p.gamma * v
                    if ended.any():
                        recent.extend(ep_ret[ended].tolist())
                        recent = recent[-100:]
                        ep_ret[ended] = 0.0
                    rew_buf[t] = torch.from_numpy(r.astype(np.float32))
                    done_buf[t] = torch.from_numpy(ended.astype(np.float32))
                val_buf[t_len] = net.value(torch.from_numpy(_norm(obs, stats)))
            adv, ret = _gae(rew_buf, val_buf, done_buf, p.gamma, p.gae_lambda)
            net.train()
            _update(
                net,
                opt,
                p,
                gen,
                obs_buf.reshape(-1, n_obs),
                act_buf.reshape(-1, n_act),
                logp_buf.reshape(-1),
                adv.reshape(-1),
                ret.reshape(-1),
            )
            steps = (it + 1) * p.batch_size
            if bar is not None:
                bar.update(p.batch_size)
                if recent:
                    bar.set_postfix(ep_rew=f"{np.mean(recent):.2f}", refresh=False)
            if (it + 1) % eval_every == 0 or it + 1 == iterations:
                t_eval = time.perf_counter()
                wall = t_eval - t0
                ev = evaluate_native(
                    net, stats, env_id, env_kwargs, episodes=eval_episodes, seed=eval_seed
                )
                for k, v in (
                    ("timesteps", steps),
                    ("wall_s", wall),
                    ("results", ev["return"]),
                    ("ep_lengths", ev["length"]),
                    ("herded", ev["herded"]),
                    ("ep_rew_mean", float(np.mean(recent)) if recent else math.nan),
                ):
                    log[k].append(v)
                np.savez(
                    out / "eval" / "evaluations.npz", **{k: np.asarray(v) for k, v in log.items()}
                )
                save(out / "checkpoints" / f"model_{steps}_steps.zip", steps, wall)
                t0 += time.perf_counter() - t_eval  # evaluations are not training time
    finally:
        if bar is not None:
            bar.close()
    wall = log["wall_s"][-1]
    path = save(out / "model.zip", iterations * p.batch_size, wall)
    env.close()
    _curves(out)
    return path


def _bar(total: int, progress: bool):
    if not progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, unit="step", unit_scale=True, dynamic_ncols=True)


def _logp(a, mean, log_std):
    z = (a - mean) / log_std.exp()
    return (-0.5 * z * z - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)


def _gae(rew, val, done, gamma: float, lam: float):
    """Generalised advantage estimates and returns over a rollout (T, N): ``done[t]``
    means the episode ended at step t (the next value belongs to a new episode)."""
    torch = _torch()
    t_len = rew.shape[0]
    adv = torch.zeros_like(rew)
    last = torch.zeros_like(rew[0])
    for t in range(t_len - 1, -1, -1):
        keep = 1.0 - done[t]
        delta = rew[t] + gamma * val[t + 1] * keep - val[t]
        last = delta + gamma * lam * keep * last
        adv[t] = last
    return adv, adv + val[:-1]


def _update(net, opt, p: NativePPOParams, gen, obs, act, logp_old, adv, ret) -> None:
    torch = _torch()
    total = obs.shape[0]
    mb = total // p.n_minibatches
    for _ in range(p.n_epochs):
        perm = torch.randperm(total, generator=gen)
        for k in range(p.n_minibatches):
            idx = perm[k * mb : (k + 1) * mb]
            x = obs[idx]
            mean = net.mean(x)
            logp = _logp(act[idx], mean, net.log_std)
            ratio = (logp - logp_old[idx]).exp()
            a = adv[idx]
            a = (a - a.mean()) / (a.std() + 1e-8)
            pg = -torch.min(ratio * a, ratio.clamp(1 - p.clip_range, 1 + p.clip_range) * a).mean()
            v_loss = 0.5 * ((net.value(x) - ret[idx]) ** 2).mean()
            entropy = (net.log_std + 0.5 * math.log(2 * math.pi * math.e)).sum()
            loss = pg + p.vf_coef * v_loss - p.ent_coef * entropy
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), p.max_grad_norm)
            opt.step()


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

    from ..agents.learned import file_sha256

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
