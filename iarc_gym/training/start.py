"""Where an ``iarc-gym train`` run's networks start (:func:`~iarc_gym.training.train.
train`; docs/training.md, "Fine-tuning a policy"): a clone of a scripted expert, a
policy's networks with its frozen observation statistics, and the critic trained alone
before reinforcement learning."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _clone(model, venv, eval_env, bc, bc_params, seed):
    """Clone ``model``'s actor from the expert ``bc`` (:func:`~iarc_gym.training.
    imitation.behaviour_clone`); returns (the training VecEnv with the clone's frozen
    observation statistics, the evaluation VecEnv with the same, the card's
    ``imitation`` entry)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from .imitation import behaviour_clone

    venv, imitation = behaviour_clone(model, venv, bc, bc_params, seed=seed)
    eval_env = VecNormalize(
        eval_env, training=False, norm_obs=True, norm_reward=False, clip_obs=venv.clip_obs
    )
    eval_env.obs_rms = venv.obs_rms.copy()
    model.set_env(venv)
    return venv, eval_env, imitation


def _warm_critic(model, steps: int, progress: bool) -> None:
    """Train ``model``'s value network alone for ``steps`` env steps, its actor frozen
    (docs/training.md, "Fine-tuning a policy")."""
    actor = _actor_parameters(model.policy)
    for prm in actor:
        prm.requires_grad_(False)
    model.learn(steps, progress_bar=progress)
    for prm in actor:
        prm.requires_grad_(True)


def _start_from(model, venv, eval_env, init, trust, algo, env_id):
    """Give ``model`` the networks of the policy ``init`` and the envs its frozen
    observation statistics; returns (venv, eval_env, the card's ``init`` entry)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from ..agents.learned import shipped_names

    start, card = _load_init(init, trust, algo, env_id)
    _check_fits(model, start, env_id, str(init))
    stats = card.get("obs_normalization")
    if stats:
        envs = []
        for env in (venv, eval_env):
            norm = VecNormalize(
                env,
                training=False,
                norm_obs=True,
                norm_reward=False,
                clip_obs=stats["clip"],
                epsilon=stats["epsilon"],
            )
            norm.obs_rms.mean = np.asarray(stats["mean"], np.float64)
            norm.obs_rms.var = np.asarray(stats["var"], np.float64)
            envs.append(norm)
        venv, eval_env = envs
    model.set_env(venv)
    name = str(init) if str(init) in shipped_names() else Path(init).name
    return venv, eval_env, {"policy": name, "sha256": card.get("sha256")}


def _load_init(init, trust, algo, env_id):
    """(model, card) of the policy ``init``; ``ValueError`` unless it is ``algo`` on
    ``env_id`` and no residual."""
    from ..agents.learned import load_model

    start, card = load_model(init, trust=trust)
    if card.get("algorithm") != algo or card.get("env_id", env_id) != env_id:
        raise ValueError(
            f"init {init!r} is {card.get('algorithm')} on {card.get('env_id')}; "
            f"this run trains {algo} on {env_id}"
        )
    if card.get("residual"):
        raise ValueError(f"init {init!r} is a residual policy; fine-tune it with its own wrapper")
    return start, card


def _actor_parameters(policy) -> list:
    """The parameters of an SB3 actor-critic policy's actor: its latent network, its
    action head and (a Gaussian policy) its log standard deviation."""
    import torch

    out = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    log_std = getattr(policy, "log_std", None)
    return out + ([log_std] if isinstance(log_std, torch.nn.Parameter) else [])


def _check_fits(model, start, env_id: str, name: str) -> None:
    """``ValueError`` unless the ``init`` model ``start`` (the policy ``name``) reads the
    observation and gives the action of ``model``, with the same networks."""
    have, want = start.observation_space.shape, model.observation_space.shape
    if have != want:
        raise ValueError(
            f"--init {name} reads observations of shape {have}; {env_id} with "
            f"these env keyword arguments gives {want}"
        )
    if start.action_space != model.action_space:
        raise ValueError(
            f"--init {name} acts in {start.action_space}; this run's action "
            f"space is {model.action_space}"
        )
    try:
        model.policy.load_state_dict(start.policy.state_dict())
    except RuntimeError as e:
        detail = " ".join(str(e).split())[:300]
        raise ValueError(
            f"--init {name} has another network than the hyperparameters' policy_kwargs ({detail})"
        ) from None
