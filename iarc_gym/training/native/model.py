"""The native PPO's network (:func:`ActorCritic`), its running observation statistics
(:class:`RunningStats`) and the Gaussian log-probability of its actions
(:mod:`iarc_gym.training.native`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .params import NativePPOParams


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


def _norm(obs: np.ndarray, stats: RunningStats | None) -> np.ndarray:
    x = np.asarray(obs, np.float64)
    if stats is not None:
        x = np.clip((x - stats.mean) / np.sqrt(stats.var + stats.epsilon), -stats.clip, stats.clip)
    return x.astype(np.float32)


def _logp(a, mean, log_std):
    z = (a - mean) / log_std.exp()
    return (-0.5 * z * z - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
