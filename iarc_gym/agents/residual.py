"""Residual actions: a learned correction added to a scripted policy's action.

A residual policy (residual policy learning) acts as ``clip(base(obs) + scale * a)``:
the scripted ``base`` policy (any name of :func:`iarc_gym.agents.make`, e.g. ``pfpn`` on
Intercept-v0 or ``x8_pd`` on X8Velocity-v0) flies, and the learner's action ``a`` in
[-1, 1] moves its command by at most ``scale`` of the action range. A new network's mean
action is near 0, so training starts from the base policy's behaviour instead of from
random flight, and the learner spends its samples on what the base policy does badly.

- :class:`ResidualAction` wraps one Gymnasium env (so RL Zoo's ``env_wrapper`` entry
  trains the same: ``env_wrapper: [{iarc_gym.agents.residual.ResidualAction: {base: pfpn,
  scale: 0.5}}]``);
- :class:`ResidualVecEnv` wraps an SB3 ``VecEnv`` of the suite (one batched call of the
  base policy for all worlds), what ``iarc-gym train`` uses;
- a policy card's ``residual`` entry (``{"base": ..., "scale": ...}``) makes
  :class:`~iarc_gym.agents.learned.LearnedPolicy` add the same base at inference.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ..checks import check_number

# ResidualVecEnv is made on first use (__getattr__), so that this module imports without SB3
__all__ = ["ResidualAction", "ResidualVecEnv", "combine", "check_residual"]  # noqa: F822


def check_residual(base: Any, scale: Any) -> tuple[str, float]:
    """``(base, scale)`` checked: ``base`` a registered policy name, ``scale`` in (0, 2]."""
    from . import names

    if not isinstance(base, str):
        raise TypeError(f"residual base must be a policy name, got {type(base).__name__}")
    if base not in names():
        raise ValueError(f"unknown residual base {base!r}; valid policies: {', '.join(names())}")
    return base, check_number("residual scale", scale, 0.0, 2.0, low_open=True)


def combine(
    base_action: np.ndarray,
    residual: np.ndarray,
    *,
    scale: float,
    low: np.ndarray,
    high: np.ndarray,
) -> np.ndarray:
    """``clip(base_action + scale * clip(residual, -1, 1), low, high)`` as float32;
    ``ValueError`` if the residual holds NaN or inf (the world is not stepped)."""
    r = np.asarray(residual, np.float64)
    if not np.isfinite(r).all():
        raise ValueError("residual action contains NaN or inf; the world was not stepped")
    a = np.asarray(base_action, np.float64) + scale * np.clip(r, -1.0, 1.0)
    return np.clip(a, low, high).astype(np.float32)


class ResidualAction(gym.Wrapper):
    """One env whose action is a residual on ``base`` (module docstring); the action
    space is ``[-1, 1]`` of the env's action shape, which must be a ``[-1, 1]`` box."""

    def __init__(self, env: gym.Env, base: str = "pfpn", scale: float = 0.5) -> None:
        super().__init__(env)
        from . import make

        space = env.action_space
        if not isinstance(space, gym.spaces.Box):
            raise TypeError(f"ResidualAction needs a Box action space, got {space}")
        self.base_name, self.scale = check_residual(base, scale)
        self.base = make(self.base_name, env)
        self._low, self._high = space.low, space.high
        self.action_space = gym.spaces.Box(-1.0, 1.0, space.shape, np.float32)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("reset must be called before step")
        a = combine(self.base(self._obs), action, scale=self.scale, low=self._low, high=self._high)
        obs, reward, terminated, truncated, info = self.env.step(a)
        self._obs = obs
        return obs, reward, terminated, truncated, info


def _residual_vec_env() -> type:
    """The class :class:`ResidualVecEnv`, made on first use: it derives from
    Stable-Baselines3's ``VecEnvWrapper``, so this module imports without SB3."""
    try:
        from stable_baselines3.common.vec_env import VecEnvWrapper
    except ImportError as e:
        raise ImportError(
            f"ResidualVecEnv needs stable_baselines3: pip install 'iarc-gym[train]' ({e})"
        ) from None

    class ResidualVecEnv(VecEnvWrapper):
        """An SB3 ``VecEnv`` of the suite (:func:`~iarc_gym.envs.sb3.make_sb3_vec_env`)
        whose actions are residuals on ``base`` (module docstring). The base policy sees the
        observation the learner saw: after a world's episode ends, the new episode's first."""

        def __init__(self, venv, base: str = "pfpn", scale: float = 0.5) -> None:
            from . import make

            space = venv.action_space
            super().__init__(venv, action_space=gym.spaces.Box(-1.0, 1.0, space.shape, np.float32))
            self.base_name, self.scale = check_residual(base, scale)
            self.base = make(self.base_name, venv)
            self._low, self._high = space.low, space.high
            self._obs: np.ndarray | None = None

        def reset(self):
            self._obs = self.venv.reset()
            return self._obs

        def step_async(self, actions: np.ndarray) -> None:
            if self._obs is None:
                raise RuntimeError("reset must be called before step")
            a = combine(
                self.base(self._obs), actions, scale=self.scale, low=self._low, high=self._high
            )
            self.venv.step_async(a)

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            self._obs = obs
            return obs, rewards, dones, infos

        def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
            return self.venv.env_method(method_name, *method_args, indices=indices, **method_kwargs)

        def world_state(self, index: int = 0) -> dict[str, Any]:
            return self.venv.world_state(index)

    return ResidualVecEnv


def __getattr__(name: str):
    if name == "ResidualVecEnv":
        cls = globals()[name] = _residual_vec_env()
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
