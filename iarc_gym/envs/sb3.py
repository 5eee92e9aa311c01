"""A Stable-Baselines3 ``VecEnv`` over the native vector env of any env of the suite.

SB3 does not take a Gymnasium ``VectorEnv``; :func:`make_sb3_vec_env` builds this adapter
by env id. It follows SB3's own conventions: a world whose episode ends is reset in the
same ``step_wait`` (the vector env runs in ``AutoresetMode.SAME_STEP``); the returned
observation is the new episode's first, ``info["terminal_observation"]`` holds the last
one, ``info["TimeLimit.truncated"]`` is true when the episode was cut by the time limit
rather than terminated, and ``info["episode"]`` = ``{"r": return, "l": length, "t":
seconds since the adapter was made}`` as SB3's ``Monitor`` writes it (so
``model.ep_info_buffer`` and the logged ``rollout/ep_rew_mean`` work without a wrapper).
To stay fast at thousands of worlds, only the info of a world whose episode ended is
filled (with the env's info keys, ``is_success`` among them); the others are empty.

    from stable_baselines3 import PPO
    from iarc_gym.envs.sb3 import make_sb3_vec_env
    venv = make_sb3_vec_env("iarc_gym/Intercept-v0", num_envs=64, seed=0)
    PPO("MlpPolicy", venv).learn(100_000)
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from ..checks import check_space_actions, resolve_seeds

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "iarc_gym.envs.sb3 needs Stable-Baselines3: pip install 'iarc-gym[train]'"
    ) from e

__all__ = ["SB3VecEnv", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    """A native vector env of the suite (a :class:`~iarc_gym.envs.faces.TaskVectorEnv` in
    ``SAME_STEP`` mode) as an SB3 ``VecEnv`` (module docstring)."""

    def __init__(self, venv, seed: int | None = None) -> None:
        if getattr(venv, "autoreset_mode", None) != AutoresetMode.SAME_STEP:
            raise ValueError("SB3VecEnv needs a vector env with autoreset_mode=SAME_STEP")
        self.venv = venv
        # the actions are checked in step_async: a face of the suite does not check again
        self._step = getattr(venv, "step_checked", venv.step)
        self.render_mode = venv.render_mode
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.layout, self.rules, self.uav_model = venv.layout, venv.rules, venv.uav_model
        self.params, self.dt = venv.params, venv.dt
        self._pending_seed = seed
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, np.int64)
        self._t0 = time.perf_counter()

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
        self._returns[:] = 0.0
        self._lengths[:] = 0
        if hasattr(self, "_reset_seeds"):
            self._reset_seeds()
        if hasattr(self, "_reset_options"):
            self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Keep ``actions`` ((num_envs, *action shape), a real numeric dtype) for
        :meth:`step_wait`, checked now: a ``TypeError`` or ``ValueError`` as the vector
        env's (:func:`~iarc_gym.checks.check_space_actions`), and nothing is kept."""
        n = self.num_envs
        space = self.action_space
        self._actions = check_space_actions(actions, space, (n,), "actions", finite=True)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_async must be called before step_wait")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self._step(actions)
        dones = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            final, t = info["final_info"], round(time.perf_counter() - self._t0, 6)
            keys = [k for k in final if not k.startswith("_")]
            for i in np.flatnonzero(dones):
                d = infos[i]
                d.update({k: np.asarray(final[k][i]).tolist() for k in keys})
                d["terminal_observation"] = info["final_obs"][i]
                d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                d["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]), "t": t}
            self._returns[dones] = 0.0
            self._lengths[dones] = 0
        return obs, rewards.astype(np.float32), dones, infos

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
        """``method_name`` of the vector env; ``action_masks`` (one row per world, what
        sb3-contrib's MaskablePPO asks each env for) is split into its rows."""
        fn = getattr(self.venv, method_name)
        if method_name == "action_masks":
            masks = fn(*method_args, **method_kwargs)
            return [masks[i] for i in self._indices(indices)]
        return [fn(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """True for SB3's ``Monitor`` only: the adapter writes Monitor's ``episode``
        statistics itself (so ``evaluate_policy`` reads whole episodes)."""
        from stable_baselines3.common.monitor import Monitor

        return [wrapper_class is Monitor for _ in self._indices(indices)]

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """World ``index``'s full state (see the env's ``world_state``)."""
        return self.venv.world_state(index)


def make_sb3_vec_env(
    env_id: str = "iarc_gym/Mission7a-v0",
    num_envs: int = 8,
    seed: int | None = None,
    **env_kwargs: Any,
) -> SB3VecEnv:
    """An SB3 ``VecEnv`` of ``num_envs`` worlds of the env ``env_id`` (any id of the suite
    with a native vector env), in one batch; ``env_kwargs`` are the env's arguments."""
    if not isinstance(env_id, str):
        raise TypeError(
            f"env_id must be an env id such as 'iarc_gym/Mission7a-v0', got {env_id!r} "
            "(pass num_envs by keyword)"
        )
    spec = gym.spec(env_id)
    if spec.vector_entry_point is None:
        raise ValueError(f"{env_id} has no native vector env")
    if "autoreset_mode" in env_kwargs:
        raise TypeError("make_sb3_vec_env sets autoreset_mode itself (SB3 resets at once)")
    entry = spec.vector_entry_point
    if isinstance(entry, str):
        from gymnasium.envs.registration import load_env_creator

        entry = load_env_creator(entry)
    kwargs = {**spec.kwargs, **env_kwargs}
    venv = entry(num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
    return SB3VecEnv(venv, seed=seed)
