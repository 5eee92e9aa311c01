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

from .loop import (  # noqa: F401  (the names of the former module)
    _bar,
    _check_spaces,
    _gae,
    _make_vec,
    _update,
    evaluate_native,
    train_native,
)
from .model import ActorCritic, RunningStats, _logp, _norm, _torch  # noqa: F401
from .params import (  # noqa: F401
    ACTIVATIONS,
    NATIVE_HYPERPARAMS,
    NativePPOParams,
    read_native_entry,
    read_native_params,
)
from .saving import _card, _curves, _jsonable, _save  # noqa: F401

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
