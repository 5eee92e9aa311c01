"""Behaviour cloning with DAgger: start a policy network from a scripted expert.

``iarc-gym train --bc EXPERT`` runs this before reinforcement learning: the actor of the
new SB3 model (its action mean) is fitted by mean squared error to the actions of
``EXPERT`` (a name of :func:`iarc_gym.agents.make`, e.g. ``x8_pd``) on states from:

1. the expert's own flights, with Gaussian noise of ``noise`` on ``noise_fraction`` of the
   steps so that the data covers the states just off its path;
2. ``rounds`` of DAgger (dataset aggregation): the current network flies, the expert
   labels what it visits, the data grows and the network is refitted.

Observations are normalised with the first dataset's mean and standard deviation; the
returned SB3 ``VecNormalize`` holds them frozen, so reinforcement learning afterwards
sees the same inputs and the card stores them (``obs_normalization``).

On a discrete action space with ``action_masks()`` (Mission7aMacro-v0, sb3-contrib's
MaskablePPO) the fit maximises the log-likelihood of the expert's actions under the
masked action distribution (cross-entropy), and the noise replaces the flown action by a
uniformly random allowed one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..checks import check_int, check_number

__all__ = ["ImitationParams", "behaviour_clone"]


@dataclass(frozen=True)
class ImitationParams:
    """Settings of :func:`behaviour_clone` (steps are vector-env steps of all worlds).

    Attributes:
        steps: steps of the expert's flights.
        rounds: DAgger rounds after the first fit.
        round_steps: steps the network flies per round.
        epochs: passes over the data per fit.
        batch_size: samples per gradient step.
        learning_rate: Adam's step size at the start of each fit (cosine-annealed to 0).
        noise: standard deviation of the noise on the expert's actions.
        noise_fraction: share of the steps that get noise.
    """

    steps: int = 4000
    rounds: int = 6
    round_steps: int = 3000
    epochs: int = 30
    batch_size: int = 512
    learning_rate: float = 1e-3
    noise: float = 0.05
    noise_fraction: float = 0.3

    def __post_init__(self) -> None:
        for name in ("steps", "round_steps", "epochs", "batch_size"):
            check_int(f"ImitationParams.{name}", getattr(self, name), 1, 10**7)
        check_int("ImitationParams.rounds", self.rounds, 0, 100)
        check_number("ImitationParams.learning_rate", self.learning_rate, 0.0, 1.0, low_open=True)
        check_number("ImitationParams.noise", self.noise, 0.0, 2.0)
        check_number("ImitationParams.noise_fraction", self.noise_fraction, 0.0, 1.0)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _masks(venv):
    return np.stack(venv.env_method("action_masks")).astype(np.bool_)


def _collect(venv, expert, actor, steps, p, rng, discrete=False):
    """(observations, expert actions, action masks or None) of ``steps`` steps flown by
    ``actor(obs, masks)`` (the expert when None) with noise on a share of the steps."""
    obs_list, act_list, mask_list = [], [], []
    o = venv.reset()
    for _ in range(steps):
        m = _masks(venv) if discrete else None
        a = np.asarray(expert(o), np.int64 if discrete else np.float32)
        obs_list.append(o.copy())
        act_list.append(a.copy())
        if discrete:
            mask_list.append(m)
        fly = a if actor is None else actor(o, m)
        if discrete:
            noisy = rng.random(len(a)) < p.noise_fraction
            pick = np.argmax(rng.random(m.shape) * m, axis=1)  # a random allowed action
            o, _, _, _ = venv.step(np.where(noisy, pick, fly))
            continue
        noisy = rng.random((len(a), 1)) < p.noise_fraction
        fly = fly + noisy * rng.normal(0.0, p.noise, a.shape) if p.noise > 0 else fly
        o, _, _, _ = venv.step(np.clip(fly, -1.0, 1.0).astype(np.float32))
    masks = np.concatenate(mask_list) if discrete else None
    return np.concatenate(obs_list), np.concatenate(act_list), masks


def _fit(policy, obs, act, p, rng, torch, masks=None):
    """Fit ``policy``'s action mean to ``act`` by mean squared error (with ``masks``, a
    discrete policy's masked log-likelihood of ``act``); the last epoch's mean loss."""
    opt = torch.optim.Adam(policy.parameters(), lr=p.learning_rate)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, p.epochs)
    x, y = torch.as_tensor(obs), torch.as_tensor(act)
    gen = torch.Generator().manual_seed(int(rng.integers(1 << 31)))
    loss_sum = 0.0
    for _ in range(p.epochs):
        perm = torch.randperm(len(x), generator=gen)
        loss_sum = 0.0
        for i in range(0, len(x), p.batch_size):
            idx = perm[i : i + p.batch_size]
            if masks is not None:
                dist = policy.get_distribution(x[idx], action_masks=masks[idx.numpy()])
                loss = -dist.log_prob(y[idx]).mean()
            else:
                mean = policy.get_distribution(x[idx]).distribution.mean
                loss = ((mean - y[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            loss_sum += float(loss.detach()) * len(idx)
        sched.step()
    return loss_sum / len(x)


def behaviour_clone(
    model, venv, expert_name: str, params: ImitationParams | None = None, *, seed: int = 0
):
    """Fit ``model``'s actor to the expert ``expert_name`` on ``venv`` (an SB3 ``VecEnv``
    of the suite: Box actions, or Discrete ones with ``action_masks()`` for a MaskablePPO
    ``model``; module docstring). Returns ``(VecNormalize, report)``: ``venv`` with the
    frozen observation statistics the network was fitted with, and ``{"mse": [...]`` (Box)
    or ``"cross_entropy": [...]`` (Discrete, nats), ``"samples": n, "params": {...}}``; a
    discrete report also holds ``"agreement"``, the share of the last round's states where
    the clone (before its last fit) chose the expert's action."""
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecNormalize

    from .. import agents

    p = params or ImitationParams()
    rng = np.random.default_rng(seed)
    discrete = isinstance(venv.action_space, spaces.Discrete)
    expert = agents.make(expert_name, venv)
    obs, act, masks = _collect(venv, expert, None, p.steps, p, rng, discrete)
    norm = VecNormalize(venv, training=False, norm_obs=True, norm_reward=False, clip_obs=10.0)
    norm.obs_rms.mean = obs.mean(axis=0).astype(np.float64)
    norm.obs_rms.var = obs.var(axis=0).astype(np.float64) + 1e-6

    def scaled(o):
        return norm.normalize_obs(o).astype(np.float32)

    def actor(o, m=None):
        if m is None:
            return model.predict(scaled(o), deterministic=True)[0]
        return model.predict(scaled(o), deterministic=True, action_masks=m)[0]

    loss = [_fit(model.policy, scaled(obs), act, p, rng, torch, masks)]
    agreement = None
    for _ in range(p.rounds):
        o2, a2, m2 = _collect(venv, expert, actor, p.round_steps, p, rng, discrete)
        if discrete:
            agreement = float(np.mean(actor(o2, m2) == a2))
            masks = np.concatenate([masks, m2])
        obs, act = np.concatenate([obs, o2]), np.concatenate([act, a2])
        loss.append(_fit(model.policy, scaled(obs), act, p, rng, torch, masks))
    report = {
        "expert": expert_name,
        "cross_entropy" if discrete else "mse": loss,
        "samples": int(len(obs)),
        "params": p.as_dict(),
    }
    if discrete:
        report["agreement"] = agreement
    return norm, report
