"""The native Gymnasium vector env of Mission7a-v0: N worlds in one batched world core.

``gym.make_vec("iarc_gym/Mission7a-v0", num_envs=N, vectorization_mode="vector_entry_point")``
returns :class:`Mission7aVectorEnv`. It auto-resets in Gymnasium's default
``AutoresetMode.NEXT_STEP``: the step after a world's episode ends resets that world
(its action is ignored, its reward is 0, and it is neither terminated nor truncated).
World i seeded with s_i runs bit for bit as ``gym.make("iarc_gym/Mission7a-v0")`` reset
with seed s_i.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..rules import MissionRules
from ..vehicle import UAVModel
from .core import Mission7Batch, check_unknown_kwargs
from .mission7a import OBS_FORMATS, PerceptionView, check_obs_mode, world_state_dict

__all__ = ["Mission7aVectorEnv", "resolve_seeds"]


def resolve_seeds(seed, n: int) -> list[int | None]:
    """Per-world seeds from ``None`` (fresh entropy), an int s (s, s + 1, ...), or a list."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"expected {n} seeds, got {len(seeds)}")
    for s in seeds:
        if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer))):
            raise TypeError(f"seeds must be ints or None, got {type(s).__name__}")
    return [None if s is None else int(s) for s in seeds]


class Mission7aVectorEnv(VectorEnv):
    """N Mission7a-v0 worlds stepped together (see :class:`~iarc_gym.envs.mission7a.Mission7aEnv`
    for the task, spaces and arguments).

    Extra arguments: ``num_envs`` (N) and ``max_episode_steps`` (an optional step limit on
    top of the 600 s truncation). With ``obs_mode="perception"`` or ``"camera"`` each world
    has its own camera, detector and tracker (one frame per world per step; a world's
    tracks are forgotten when it resets). ``info`` holds (N,) arrays with Gymnasium's ``_key``
    masks. ``reset(options={"reset_mask": mask})`` resets only the worlds in ``mask``.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    _KWARGS = [
        "num_envs",
        "render_mode",
        "rules",
        "dt",
        "uav_model",
        "obs_format",
        "shaping",
        "render_size",
        "max_episode_steps",
        "obs_mode",
        "camera_size",
        "perception",
        "degradations",
    ]

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        *,
        rules: str | MissionRules | None = None,
        dt: float = 0.1,
        uav_model: str | UAVModel | None = None,
        obs_format: str = "flat",
        shaping: dict[str, float] | bool | None = None,
        render_size: int = 512,
        max_episode_steps: int | None = None,
        obs_mode: str = "truth",
        camera_size: tuple[int, int] | None = None,
        perception=None,
        degradations: dict[str, int] | None = None,
        **unknown: Any,
    ) -> None:
        check_unknown_kwargs("Mission7aVectorEnv", unknown, self._KWARGS)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of "
                f"{self.metadata['render_modes']}, got {render_mode!r}"
            )
        if obs_format not in OBS_FORMATS:
            raise ValueError(f"obs_format must be one of {OBS_FORMATS}, got {obs_format!r}")
        check_obs_mode(obs_mode, obs_format, camera_size, perception, degradations)
        if max_episode_steps is not None and int(max_episode_steps) < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.render_size = int(render_size)
        self.obs_format = obs_format
        self.obs_mode = obs_mode
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.batch = Mission7Batch(
            self.num_envs, 1, rules=rules, dt=dt, uav_model=uav_model, shaping=shaping
        )
        self.rules = self.batch.rules
        self.layout = self.batch.layout
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.batch.dt))
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.perception: PerceptionView | None = None
        if obs_mode != "truth":
            self.perception = PerceptionView(self.batch, obs_mode, camera_size, perception,
                                             degradations)  # fmt: skip
            if obs_mode == "perception":
                self.layout = self.perception.layout
                self._pobs = np.zeros((self.num_envs, self.layout.size), np.float32)
        if obs_mode == "camera":
            self.single_observation_space = self.perception.space()
        else:
            self.single_observation_space = (
                self.layout.box() if obs_format == "flat" else self.layout.dict_space()
            )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._obs = np.zeros((self.num_envs, self.batch.layout.size), np.float32)
        self._autoreset = np.zeros(self.num_envs, np.bool_)
        self._steps = np.zeros(self.num_envs, np.int64)
        self._started = False

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ):
        super().reset(seed=seed if isinstance(seed, (int, type(None))) else None)
        mask = None
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], np.bool_)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        if mask is None:
            mask = np.ones(self.num_envs, np.bool_)
        if seed is not None or not self._started:
            for i, s in enumerate(resolve_seeds(seed, self.num_envs)):
                if mask[i]:
                    self.batch.seed(i, s)
        self.batch.reset(mask)
        self._autoreset[mask] = False
        self._steps[mask] = 0
        self._started = True
        if self.perception is not None:
            self.perception.reset(mask)
        # worlds outside the mask keep their last camera frame (no time has passed)
        return self._observation(np.where(mask, 0.0, np.nan)), self._infos()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        self.batch.set_actions(actions, (self.num_envs, 3))
        resetting = self._autoreset.copy()
        active = ~resetting & ~self.batch.world.done
        self.batch.step(active)
        self._steps[active] += 1
        rewards = self.batch.reward_score[:, 0] + self.batch.reward_shaping[:, 0]
        if resetting.any():
            self.batch.reset(resetting)
            self._steps[resetting] = 0
            rewards[resetting] = 0.0
            if self.perception is not None:
                self.perception.reset(resetting)
        s = self.batch.state
        terminated = s.terminated.copy()
        truncated = s.truncated.copy()
        if self.max_episode_steps is not None:
            truncated |= (self._steps >= self.max_episode_steps) & ~terminated
        self._autoreset = terminated | truncated
        dt = None if self.perception is None else np.where(resetting, 0.0, self.batch.dt)
        return self._observation(dt), rewards, terminated, truncated, self._infos()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from ..render.topdown import render_topdown

        return tuple(
            render_topdown(
                world_state_dict(self.batch, i),
                self.rules,
                self.batch.uav.body_radius,
                size=self.render_size,
            )
            for i in range(self.num_envs)
        )

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """World ``index``'s full state (see ``Mission7aEnv.world_state``)."""
        return world_state_dict(self.batch, index)

    def _observation(self, dt=None):
        """The observations; ``dt`` (N,) s since each world's last camera frame (perception;
        NaN: no new frame, the world's last perception observation is repeated)."""
        if self.obs_mode == "camera":
            return np.stack([self.perception.image(i) for i in range(self.num_envs)])
        self.batch.observe(0, out=self._obs)
        if self.obs_mode == "perception":
            for i in range(self.num_envs):
                if not np.isnan(dt[i]):
                    self.perception.fill(i, self._obs[i], float(dt[i]), self._pobs[i])
            obs = self._pobs.copy()
        else:
            obs = self._obs.copy()
        if self.obs_format == "dict":
            return {k: np.ascontiguousarray(v) for k, v in self.layout.unpack(obs).items()}
        return obs

    def _infos(self) -> dict[str, np.ndarray]:
        info = self.batch.info_arrays(0)
        mask = np.ones(self.num_envs, np.bool_)
        out: dict[str, np.ndarray] = {}
        for k, v in info.items():
            out[k] = v
            out["_" + k] = mask
        return out
