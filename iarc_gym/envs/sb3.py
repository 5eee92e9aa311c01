"""A Stable-Baselines3 ``VecEnv`` over one batched Mission7a world.

SB3 does not take a Gymnasium ``VectorEnv``; :func:`make_sb3_vec_env` builds this adapter,
which follows SB3's own auto-reset semantics: a world whose episode ends is reset in the
same ``step_wait``; the returned observation is the new episode's first, and
``info["terminal_observation"]`` holds the last one, with ``info["TimeLimit.truncated"]``
true when the episode was cut by the time limit rather than terminated. To stay fast at
thousands of worlds, only the info of a world whose episode ended is filled (with the
keys of ``Mission7aEnv``'s info, ``is_success`` among them); the others are empty.

    from stable_baselines3 import PPO
    from iarc_gym.envs.sb3 import make_sb3_vec_env
    venv = make_sb3_vec_env(num_envs=64, seed=0, shaping=True)
    PPO("MlpPolicy", venv).learn(100_000)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .vector import Mission7aVectorEnv, resolve_seeds

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "iarc_gym.envs.sb3 needs Stable-Baselines3: pip install 'iarc-gym[train]'"
    ) from e

__all__ = ["Mission7aSB3VecEnv", "make_sb3_vec_env"]


class Mission7aSB3VecEnv(VecEnv):
    """N Mission7a-v0 worlds as an SB3 ``VecEnv`` (module docstring); ``env_kwargs`` are
    those of ``Mission7aEnv``."""

    def __init__(self, num_envs: int = 8, seed: int | None = None, **env_kwargs: Any) -> None:
        self.venv = Mission7aVectorEnv(num_envs, **env_kwargs)
        self.render_mode = self.venv.render_mode
        super().__init__(
            self.venv.num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._pending_seed = seed
        self._actions: np.ndarray | None = None

    @property
    def batch(self):
        return self.venv.batch

    def seed(self, seed: int | None = None):
        self._pending_seed = seed
        return resolve_seeds(seed, self.num_envs)

    def reset(self):
        seed = self._pending_seed
        if seed is None:
            seeds = getattr(self, "_seeds", None)
            if seeds and any(s is not None for s in seeds):
                seed = list(seeds)
        obs, _ = self.venv.reset(seed=seed)
        self._pending_seed = None
        if hasattr(self, "_reset_seeds"):
            self._reset_seeds()
        if hasattr(self, "_reset_options"):
            self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_async must be called before step_wait")
        batch = self.batch
        batch.set_actions(self._actions, (self.num_envs, 1, 3))
        self._actions = None
        batch.step()
        s = batch.state
        rewards = (batch.reward_score[:, 0] + batch.reward_shaping[:, 0]).astype(np.float32)
        terminated = s.terminated.copy()
        truncated = s.truncated.copy()
        dones = terminated | truncated
        obs = self.venv._observation()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            info = batch.info_arrays(0)
            idx = np.flatnonzero(dones)
            for i in idx:
                infos[i].update({k: v[i].item() for k, v in info.items()})
                if isinstance(obs, dict):
                    infos[i]["terminal_observation"] = {k: v[i].copy() for k, v in obs.items()}
                else:
                    infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i]["episode_end"] = "truncated" if truncated[i] else "terminated"
            batch.reset(dones)
            obs = self.venv._observation()
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.venv.close()

    def render(self, mode: str | None = None):
        frames = self.venv.render()
        return None if frames is None else frames[0]

    def get_images(self):
        frames = self.venv.render()
        return [] if frames is None else list(frames)

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        fn = getattr(self.venv, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]


def make_sb3_vec_env(
    num_envs: int = 8, seed: int | None = None, **env_kwargs: Any
) -> Mission7aSB3VecEnv:
    """An SB3 ``VecEnv`` of ``num_envs`` Mission7a-v0 worlds over one batched world."""
    return Mission7aSB3VecEnv(num_envs, seed=seed, **env_kwargs)
