"""RLlib (new API stack): the suite's envs registered by name, and PPO configurations.

- :data:`MISSION7A` (``"iarc_gym_rllib/Mission7a-v0"``): Mission7a-v0 through its native
  vector env. With ``gym_env_vectorize_mode="vector_entry_point"`` and
  ``num_envs_per_env_runner=N`` each env runner steps one batched env of N worlds
  (``gym.make_vec(..., vectorization_mode="vector_entry_point")``), whose
  ``AutoresetMode.NEXT_STEP`` is the auto-reset RLlib's env runner expects; with
  ``"sync"`` it steps N single envs.
- :data:`MISSION7B` (``"iarc_gym_rllib/mission7b_v0"``): the PettingZoo parallel env
  ``mission7b_v0`` through RLlib's ``ParallelPettingZooEnv``: two agents, ``uav_0`` and
  ``uav_1``, zero-sum by score.

The env config (``.environment(env, env_config={...})``) holds the env's keyword
arguments. :func:`register_envs` registers both (call it in the driver; RLlib carries
the registrations to its workers). :func:`mission7a_ppo` and :func:`mission7b_self_play`
build PPO configurations: the second maps both agents to one shared module, so the
policy plays itself from either side. :func:`save_policy` writes a trained module with
its card, the layout of a shipped policy (``policies/<name>/``), so that it
loads by name like the Stable-Baselines3 ones (:mod:`iarc_gym.agents.learned`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "MISSION7A",
    "MISSION7B",
    "SHARED",
    "RLLIB_HINT",
    "make_mission7a",
    "make_mission7b",
    "register_envs",
    "mission7a_ppo",
    "mission7b_self_play",
    "save_policy",
    "start_at_base",
]

MISSION7A = "iarc_gym_rllib/Mission7a-v0"
MISSION7B = "iarc_gym_rllib/mission7b_v0"
SHARED = "shared"
"""The module both Mission 7b agents act with in self-play."""

RLLIB_HINT = "RLlib needs ray[rllib] (which pins gymnasium 1.2.2): pip install 'iarc-gym[rllib]'"


def make_mission7a(config: dict[str, Any] | None = None):
    """Mission7a-v0 for RLlib: the native vector env of ``config["num_envs"]`` worlds when
    the key is there (RLlib's ``vector_entry_point`` mode), else one single env; the other
    keys are the env's keyword arguments."""
    import gymnasium as gym

    import iarc_gym  # noqa: F401  (registers the ids in this worker)

    kw = dict(config or {})
    n = kw.pop("num_envs", None)
    if n is None:
        return gym.make("iarc_gym/Mission7a-v0", **kw)
    return gym.make_vec(
        "iarc_gym/Mission7a-v0", num_envs=int(n), vectorization_mode="vector_entry_point", **kw
    )


def make_mission7b(config: dict[str, Any] | None = None):
    """``mission7b_v0.parallel_env(**config)`` as an RLlib ``MultiAgentEnv``
    (``ParallelPettingZooEnv``). A ``residual`` entry ``{"base": NAME, "scale": S}``
    makes each agent's action a residual on the policy ``NAME`` in its seat,
    ``clip(base(obs) + S * clip(action, -1, 1))`` (:mod:`iarc_gym.agents.residual`)."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from ..multiagent import mission7b_v0

    kw = dict(config or {})
    residual = kw.pop("residual", None)
    env = mission7b_v0.parallel_env(**kw)
    if residual is not None:
        env = ResidualParallel(env, residual.get("base"), residual.get("scale"))
    return ParallelPettingZooEnv(env)


class ResidualParallel:
    """A PettingZoo parallel env whose actions are residuals on ``base``: one ``base``
    policy object per agent (a policy may keep memory of its world), fed the agent's
    last observation."""

    def __init__(self, env, base: str, scale: float) -> None:
        from .. import agents
        from ..agents.residual import check_residual

        base, self.scale = check_residual(base, scale)
        self.env = env
        self.base = {a: agents.make(base, env) for a in env.possible_agents}
        self._obs: dict = {}

    def __getattr__(self, name):
        return getattr(self.env, name)

    def reset(self, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = obs
        return obs, info

    def step(self, actions):
        from ..agents.residual import combine

        acts = {}
        for a, r in actions.items():
            space = self.env.action_space(a)
            base = np.asarray(self.base[a](self._obs[a][None]), np.float64).reshape(-1)
            acts[a] = combine(base, np.asarray(r), scale=self.scale, low=space.low, high=space.high)
        out = self.env.step(acts)
        self._obs = out[0]
        return out


def register_envs() -> None:
    """Register :data:`MISSION7A` and :data:`MISSION7B` with RLlib (``ImportError`` naming
    the extra without RLlib)."""
    try:
        from ray.tune.registry import register_env
    except ImportError:
        raise ImportError(RLLIB_HINT) from None
    register_env(MISSION7A, make_mission7a)
    register_env(MISSION7B, make_mission7b)


def _ppo():
    try:
        from ray.rllib.algorithms.ppo import PPOConfig
    except ImportError:
        raise ImportError(RLLIB_HINT) from None
    return PPOConfig()


def mission7a_ppo(
    *,
    num_env_runners: int = 0,
    num_envs_per_env_runner: int = 64,
    env_config: dict[str, Any] | None = None,
    seed: int = 0,
    rollout_fragment_length: int = 32,
):
    """A PPO configuration on :data:`MISSION7A`: ``num_env_runners`` runners (0: the
    driver's own) of one native vector env of ``num_envs_per_env_runner`` worlds each;
    a train batch is one fragment of every world of every runner, learned in 5 epochs of
    4 minibatches (the passes of ``hyperparams/ppo.yml``'s Mission7a-v0 entry; RLlib's
    defaults, 30 epochs of 128-step minibatches, would take 1,920 gradient steps a
    batch of 8,192 and make the learner a hundred times slower than the sampling)."""
    register_envs()
    batch = rollout_fragment_length * num_envs_per_env_runner * max(1, num_env_runners)
    return (
        _ppo()
        # the env clips actions to its action space, [-1, 1], itself: RLlib's per-world
        # unsquash (an identity on that box) would cost a third of the sampling time
        .environment(
            MISSION7A,
            env_config=dict(env_config or {}),
            normalize_actions=False,
            clip_actions=False,
        )
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs_per_env_runner,
            gym_env_vectorize_mode="vector_entry_point",
            rollout_fragment_length=rollout_fragment_length,
        )
        .training(
            train_batch_size_per_learner=batch, minibatch_size=max(1, batch // 4), num_epochs=5
        )
        .debugging(seed=seed)
    )


def mission7b_self_play(
    *, num_env_runners: int = 0, env_config: dict[str, Any] | None = None, seed: int = 0
):
    """A PPO configuration on :data:`MISSION7B` where both agents act with the one module
    :data:`SHARED` (self-play: the policy learns from both seats of every match)."""
    register_envs()
    return (
        _ppo()
        .environment(MISSION7B, env_config=dict(env_config or {}))
        .env_runners(num_env_runners=num_env_runners)
        .multi_agent(policies={SHARED}, policy_mapping_fn=_to_shared)
        .debugging(seed=seed)
    )


def _to_shared(agent_id, episode, **kwargs) -> str:
    return SHARED


def start_at_base(algo, *, log_std: float = -1.5, module_id: str | None = None) -> None:
    """Zero the mean outputs of ``algo``'s policy head and set its log standard deviations
    to ``log_std`` (on the learner, then synced to the env runners): with a ``residual``
    env config the policy then starts as its scripted base plus Gaussian noise of
    ``exp(log_std)`` times the scale, rather than a random offset from RLlib's default
    initialisation. Needs the default PPO module with no head hidden layers (its
    ``pi.net.mlp.0`` layer gives the means, then the log standard deviations)."""
    from ray.rllib.core import DEFAULT_MODULE_ID

    from ..checks import check_number

    check_number("log_std", log_std, -20.0, 2.0)
    if module_id is None:
        module_id = SHARED if algo.config.env == MISSION7B else DEFAULT_MODULE_ID
    weights = algo.learner_group.get_weights()
    if module_id not in weights or "pi.net.mlp.0.weight" not in weights[module_id]:
        raise ValueError(f"start_at_base needs module {module_id!r} with a one-layer policy head")
    w = weights[module_id]
    out = w["pi.net.mlp.0.weight"].shape[0]
    if out % 2:
        raise ValueError("start_at_base needs a head with means and log standard deviations")
    w["pi.net.mlp.0.weight"] = np.zeros_like(w["pi.net.mlp.0.weight"])
    bias = np.zeros_like(w["pi.net.mlp.0.bias"])
    bias[out // 2 :] = log_std
    w["pi.net.mlp.0.bias"] = bias
    algo.learner_group.set_weights({module_id: w})
    algo.env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group)


ENV_IDS = {MISSION7A: "iarc_gym/Mission7a-v0", MISSION7B: "mission7b_v0"}


def save_policy(
    algo,
    out,
    *,
    module_id: str | None = None,
    steps: int | None = None,
    extra: dict[str, Any] | None = None,
):
    """Write ``algo``'s module ``module_id`` (default: the single-agent module, or
    :data:`SHARED` for self-play) to ``out/module/`` and its card to ``out/card.json``
    (algorithm ``rllib_ppo``, the env id and keyword arguments, the steps, the folder's
    :func:`~iarc_gym.agents.learned.tree_sha256`, versions; ``extra`` entries added).
    When ``out``'s folder is a policies folder (the shipped one, or any with a
    ``MANIFEST.json``) the card's SHA-256 goes into its manifest
    (:func:`~iarc_gym.agents.learned.update_manifest`). Returns ``out``."""
    import json
    import platform
    import shutil
    from pathlib import Path

    import ray
    from ray.rllib.core import DEFAULT_MODULE_ID

    from ..agents.learned import MANIFEST, shipped_dir, tree_sha256, update_manifest

    cfg = algo.config
    if cfg.env not in ENV_IDS:
        raise ValueError(f"save_policy saves policies of {', '.join(ENV_IDS)}, not {cfg.env!r}")
    if module_id is None:
        module_id = SHARED if cfg.env == MISSION7B else DEFAULT_MODULE_ID
    out = Path(out)
    shutil.rmtree(out / "module", ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)
    algo.get_module(module_id).save_to_path(str(out / "module"))
    env_kwargs = dict(cfg.env_config)
    residual = env_kwargs.pop("residual", None)
    card = {
        "algorithm": "rllib_ppo",
        "env_id": ENV_IDS[cfg.env],
        "env_kwargs": env_kwargs,
        "residual": residual,
        "module_id": module_id,
        "steps": steps,
        "seed": cfg.seed,
        "ray": ray.__version__,
        "python": platform.python_version(),
        "sha256": tree_sha256(out / "module"),
        **dict(extra or {}),
    }
    (out / "card.json").write_text(json.dumps(card, indent=2, default=str) + "\n")
    if (out.parent / MANIFEST).is_file() or out.parent.resolve() == shipped_dir().resolve():
        update_manifest(out.parent, out.name)
    return out
