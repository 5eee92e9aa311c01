"""The native PPO's training loop: rollouts of every world at once, advantages, the
clipped update, evaluations during training (:mod:`iarc_gym.training.native`)."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .model import ActorCritic, RunningStats, _logp, _norm, _torch
from .params import NativePPOParams
from .saving import _curves, _save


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
    from ..train import EVAL_DURING_TRAINING, TRAIN_SEED_BASE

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
    run = _start(env_id, env_kwargs, p, seed)
    buf = _Buffers(p.n_steps, p.n_envs, run.n_obs, run.n_act)
    iterations = max(1, -(-p.n_timesteps // p.batch_size))
    save = _saver(
        run,
        seed=seed,
        threads=threads,
        first=first,
        hyperparams_entry=hyperparams_entry,
        eval_seed=eval_seed,
        eval_episodes=eval_episodes,
    )
    log = _loop(
        run,
        buf,
        out,
        save,
        iterations=iterations,
        eval_every=max(1, iterations // max(1, n_evals)),
        progress=progress,
        first=first,
        evals=(eval_episodes, eval_seed),
    )
    wall = log["wall_s"][-1]
    path = save(out / "model.zip", iterations * p.batch_size, wall)
    run.env.close()
    _curves(out)
    return path


def _saver(run: _Run, **meta):
    """``save(path, steps, wall)``: the run's policy and card at ``path`` (:func:`_save`),
    after ``steps`` env steps and ``wall`` s; ``meta`` is the card's seeds, threads and
    hyperparameter entry."""

    def save(path: Path, steps: int, wall: float) -> Path:
        return _save(
            run.net,
            run.stats,
            run.p,
            run.env,
            run.env_id,
            run.env_kwargs,
            path,
            steps=steps,
            wall=wall,
            env_time=run.env_time,
            **meta,
        )

    return save


def _loop(run: _Run, buf, out: Path, save, *, iterations, eval_every, progress, first, evals):
    """The run's ``iterations`` from the worlds' reset (world i from seed ``first + i``),
    with an evaluation (``evals``: its episodes and first seed) and a checkpoint every
    ``eval_every`` of them and after the last; returns the evaluations' log (the wall
    time without the evaluations' own)."""
    p = run.p
    eval_episodes, eval_seed = evals
    log: dict[str, list] = {
        k: [] for k in ("timesteps", "wall_s", "results", "ep_lengths", "herded", "ep_rew_mean")
    }
    bar = _bar(iterations * p.batch_size, progress)
    t0 = time.perf_counter()
    run.obs, _ = run.env.reset(seed=[first + i for i in range(p.n_envs)])
    try:
        for it in range(iterations):
            _iterate(run, buf, it, iterations)
            steps = (it + 1) * p.batch_size
            if bar is not None:
                bar.update(p.batch_size)
                if run.recent:
                    bar.set_postfix(ep_rew=f"{np.mean(run.recent):.2f}", refresh=False)
            if (it + 1) % eval_every == 0 or it + 1 == iterations:
                t_eval = time.perf_counter()
                wall = t_eval - t0
                _evaluate(
                    run, log, out, steps=steps, wall=wall, episodes=eval_episodes, seed=eval_seed
                )
                save(out / "checkpoints" / f"model_{steps}_steps.zip", steps, wall)
                t0 += time.perf_counter() - t_eval  # evaluations are not training time
    finally:
        if bar is not None:
            bar.close()
    return log


@dataclass
class _Run:
    """What a native run carries from one iteration to the next: its worlds, network,
    optimiser, observation statistics, generator, the last observation, the returns of
    the episodes under way and of the last 100 ended, and the time spent in the worlds."""

    env_id: str
    env_kwargs: dict
    p: NativePPOParams
    env: Any
    net: Any
    opt: Any
    stats: RunningStats | None
    gen: Any
    n_obs: int
    n_act: int
    obs: Any = None
    ep_ret: np.ndarray | None = None
    recent: list = dataclasses.field(default_factory=list)
    env_time: float = 0.0


def _start(env_id: str, env_kwargs: dict, p: NativePPOParams, seed: int) -> _Run:
    """A run's worlds, network, optimiser, statistics and generator (seeded ``seed``)."""
    torch = _torch()
    env = _make_vec(env_id, p.n_envs, env_kwargs)
    n_obs, n_act = _check_spaces(env, env_id)
    net = ActorCritic(n_obs, n_act, p)
    opt = torch.optim.Adam(net.parameters(), lr=p.learning_rate, eps=1e-5)
    stats = RunningStats(n_obs, p.clip_obs) if p.norm_obs else None
    gen = torch.Generator().manual_seed(seed)
    return _Run(
        env_id, env_kwargs, p, env, net, opt, stats, gen, n_obs, n_act, ep_ret=np.zeros(p.n_envs)
    )


class _Buffers:
    """One rollout of ``t_len`` steps of ``n`` worlds: the normalised observations, the
    actions, their log-probabilities, the values (one more step: the bootstrap), the
    rewards and the ends."""

    def __init__(self, t_len: int, n: int, n_obs: int, n_act: int) -> None:
        torch = _torch()
        self.obs = torch.zeros((t_len, n, n_obs))
        self.act = torch.zeros((t_len, n, n_act))
        self.logp = torch.zeros((t_len, n))
        self.val = torch.zeros((t_len + 1, n))
        self.rew = torch.zeros((t_len, n))
        self.done = torch.zeros((t_len, n))


def _iterate(run: _Run, buf: _Buffers, it: int, iterations: int) -> None:
    """PPO iteration ``it`` of ``iterations``: the learning rate (annealed), a rollout
    (:func:`_rollout`), the advantages (:func:`_gae`) and the update (:func:`_update`)."""
    p = run.p
    if p.anneal_lr:
        for g in run.opt.param_groups:
            g["lr"] = p.learning_rate * (1.0 - it / iterations)
    run.net.eval()
    _rollout(run, buf)
    adv, ret = _gae(buf.rew, buf.val, buf.done, p.gamma, p.gae_lambda)
    run.net.train()
    _update(
        run.net,
        run.opt,
        p,
        run.gen,
        buf.obs.reshape(-1, run.n_obs),
        buf.act.reshape(-1, run.n_act),
        buf.logp.reshape(-1),
        adv.reshape(-1),
        ret.reshape(-1),
    )


def _rollout(run: _Run, buf: _Buffers) -> None:
    """Fill ``buf`` with ``n_steps`` steps of every world under the current policy; a
    world cut by the clock bootstraps from the value of its last observation."""
    torch = _torch()
    p, net, stats = run.p, run.net, run.stats
    with torch.no_grad():
        for t in range(p.n_steps):
            if stats is not None:
                stats.update(np.asarray(run.obs, np.float64))
            x = torch.from_numpy(_norm(run.obs, stats))
            mean = net.mean(x)
            std = net.log_std.exp()
            a = mean + std * torch.randn(mean.shape, generator=run.gen)
            logp = _logp(a, mean, net.log_std)
            buf.obs[t], buf.act[t], buf.logp[t] = x, a, logp
            buf.val[t] = net.value(x)
            te = time.perf_counter()
            run.obs, r, term, trunc, info = run.env.step(a.clamp(-1.0, 1.0).numpy())
            run.env_time += time.perf_counter() - te
            r = np.asarray(r, np.float64)
            run.ep_ret += r
            ended = term | trunc
            if trunc.any():  # the clock cut it: bootstrap from its last observation
                idx = np.flatnonzero(trunc)
                last = np.stack([info["final_obs"][i] for i in idx])
                v = net.value(torch.from_numpy(_norm(last, stats))).numpy()
                r = r.copy()
                r[idx] += p.gamma * v
            if ended.any():
                run.recent.extend(run.ep_ret[ended].tolist())
                run.recent = run.recent[-100:]
                run.ep_ret[ended] = 0.0
            buf.rew[t] = torch.from_numpy(r.astype(np.float32))
            buf.done[t] = torch.from_numpy(ended.astype(np.float32))
        buf.val[p.n_steps] = net.value(torch.from_numpy(_norm(run.obs, stats)))


def _evaluate(run: _Run, log: dict, out: Path, *, steps, wall, episodes, seed) -> None:
    """An evaluation during training (:func:`evaluate_native`) appended to ``log`` and
    written to ``out/eval/evaluations.npz``."""
    ev = evaluate_native(
        run.net, run.stats, run.env_id, run.env_kwargs, episodes=episodes, seed=seed
    )
    recent = run.recent
    for k, v in (
        ("timesteps", steps),
        ("wall_s", wall),
        ("results", ev["return"]),
        ("ep_lengths", ev["length"]),
        ("herded", ev["herded"]),
        ("ep_rew_mean", float(np.mean(recent)) if recent else math.nan),
    ):
        log[k].append(v)
    np.savez(out / "eval" / "evaluations.npz", **{k: np.asarray(v) for k, v in log.items()})


def _bar(total: int, progress: bool):
    if not progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, unit="step", unit_scale=True, dynamic_ncols=True)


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
