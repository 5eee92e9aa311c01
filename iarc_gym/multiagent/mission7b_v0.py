"""``mission7b_v0``: IARC Mission 7b, two UAVs herding head to head (PettingZoo).

    from iarc_gym.multiagent import mission7b_v0
    env = mission7b_v0.parallel_env(render_mode="rgb_array")
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

Agents ``uav_0`` (green line y = +10) and ``uav_1`` (green line y = -10) share the arena of
Mission7a-v0 (same rules, targets and obstacles). Each observes and acts in its own
goal-oriented frame (the world turned by pi for ``uav_1``): the observation is
Mission7a-v0's 115 values followed by the opponent's position and velocity (121 values),
and the action is Mission7a-v0's velocity command, so one policy can play either side.
``state()`` is the global state for centralised critics: the same 121 values in the world
frame (it equals ``uav_0``'s observation).

Rewards: each side's own score change / 1000 (+2 for a target out through its green
line, -1 for one out through any other edge, the opponent's green line included), plus
optional shaping; ``zero_sum=True`` gives each agent its reward minus the opponent's.
A UAV-UAV collision is a fault of both that ends the match (``uav_collision="end"``) or
costs each ``collision_penalty`` (``"penalty"``). The match ends for both agents on any
fault (terminated), when no target is in play (terminated), at 600 s or after
``max_cycles`` steps (truncated).

Arguments: ``render_mode`` (None, "rgb_array" or "human"), ``rules``, ``dt``, ``uav_model``,
``obs_format`` ("flat" or "dict"), ``shaping``, ``zero_sum``, ``uav_collision``,
``collision_penalty``, ``max_cycles``, ``render_size``, ``obs_mode``, ``camera_size``,
``perception``, ``degradations``.

Observation modes (thesis chapter 5), as in Mission7a-v0: ``obs_mode="truth"`` (the
default) is the above; ``"perception"``: each UAV has its own downward camera, detector
and tracker, the target fields come from its confirmed tracks in its own frame, and
``target_seen``, ``target_age``, ``target_sigma`` (10 each) follow the 121 values (151 in
all); ``"camera"``: each agent's image, ``Box(0, 255, (H, W, 3), uint8)`` RGB at
``camera_size``. ``state()`` and ``world_state()`` stay the ground truth.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from ..envs.mission7a import OBS_FORMATS, PerceptionView, check_obs_mode, world_state_dict
from .core import AGENTS, Mission7bMatches

__all__ = ["env", "parallel_env", "raw_env", "Mission7bParallelEnv"]


class Mission7bParallelEnv(ParallelEnv):
    """The Mission 7b parallel env (module docstring)."""

    metadata = {"name": "mission7b_v0", "render_modes": ["rgb_array", "human"], "render_fps": 10,
                "is_parallelizable": True}  # fmt: skip

    def __init__(self, render_mode: str | None = None, *, obs_format: str = "flat",
                 render_size: int = 512, obs_mode: str = "truth",
                 camera_size: tuple[int, int] | None = None, perception=None,
                 degradations: dict[str, int] | None = None, **kwargs: Any) -> None:  # fmt: skip
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of "
                             f"{self.metadata['render_modes']}, got {render_mode!r}")  # fmt: skip
        if obs_format not in OBS_FORMATS:
            raise ValueError(f"obs_format must be one of {OBS_FORMATS}, got {obs_format!r}")
        check_obs_mode(obs_mode, obs_format, camera_size, perception, degradations)
        try:
            self.core = Mission7bMatches(1, **kwargs)
        except TypeError as e:
            raise TypeError(f"{e}; also: render_mode, obs_format, render_size, obs_mode, "
                            "camera_size, perception, degradations") from None  # fmt: skip
        self.render_mode = render_mode
        self.render_size = int(render_size)
        self.obs_format = obs_format
        self.obs_mode = obs_mode
        self.rules = self.core.rules
        self.layout = self.core.layout
        self.perception: list[PerceptionView] = []
        if obs_mode != "truth":
            self.perception = [
                PerceptionView(self.core.batch, obs_mode, camera_size, perception, degradations,
                               uav_index=k, side=k, base_layout=self.core.layout)
                for k in range(len(AGENTS))
            ]  # fmt: skip
            if obs_mode == "perception":
                self.layout = self.perception[0].layout
                self._pobs = np.zeros((len(AGENTS), self.layout.size), np.float32)
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.core.batch.dt))
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        if obs_mode == "camera":
            obs_space = self.perception[0].space()
        else:
            obs_space = self.layout.box() if obs_format == "flat" else self.layout.dict_space()
        self._obs_spaces = {a: obs_space for a in AGENTS}
        self._act_spaces = {a: spaces.Box(-1.0, 1.0, (3,), np.float32) for a in AGENTS}
        self.state_space = self.core.layout.box()
        self._np_random = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[self._check_agent(agent)]

    @staticmethod
    def _check_agent(agent: str) -> str:
        if agent not in AGENTS:
            raise KeyError(f"unknown agent {agent!r}; agents: {list(AGENTS)}")
        return agent

    # ------------------------------------------------------------------ API
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
            self.core.batch.rngs[0] = self._np_random
        self.core.reset()
        self.agents = list(AGENTS)
        for view in self.perception:
            view.reset(np.ones(1, np.bool_))
        obs = self._observations(0.0)
        return obs, self._infos()

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("the match has ended (no agents left); call reset()")
        self.core.set_actions(_batched(actions))
        self.core.step()
        obs = self._observations(self.core.batch.dt)
        te = bool(self.core.terminated[0])
        tr = bool(self.core.truncated[0]) and not te
        rewards = {a: float(self.core.rewards[0, k]) for k, a in enumerate(AGENTS)}
        terminations = {a: te for a in AGENTS}
        truncations = {a: tr for a in AGENTS}
        infos = self._infos()
        if te or tr:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        return self.core.observe()[0, 0].copy()

    def render(self):
        """``rgb_array``: the top-down image; ``human``: shows it in an OpenCV window
        (needs an OpenCV build with a GUI; with the headless build it warns once) and
        returns None."""
        if self.render_mode is None:
            return None
        from ..render.topdown import render_topdown, show

        ws = world_state_dict(self.core.batch, 0)
        img = render_topdown(ws, self.rules, self.core.batch.uav.body_radius,
                             size=self.render_size)  # fmt: skip
        if self.render_mode == "human":
            show(img, "mission7b_v0", 1000 // self.metadata["render_fps"])
            return None
        return img

    def close(self) -> None:
        pass

    def world_state(self) -> dict[str, Any]:
        """The world's full state as named numpy arrays (world frame, UAV axis kept)."""
        return world_state_dict(self.core.batch, 0)

    # ------------------------------------------------------------------ helpers
    def _observations(self, dt: float) -> dict[str, Any]:
        if self.obs_mode == "camera":
            return {a: self.perception[k].image(0) for k, a in enumerate(AGENTS)}
        o = self.core.observe()
        out = {}
        for k, a in enumerate(AGENTS):
            if self.obs_mode == "perception":
                v = self.perception[k].fill(0, o[k, 0], dt, self._pobs[k]).copy()
            else:
                v = o[k, 0].copy()
            out[a] = v if self.obs_format == "flat" else self.layout.unpack(v)
        return out

    def _infos(self) -> dict[str, dict[str, Any]]:
        return {a: {key: val[0].item() for key, val in d.items()}
                for a, d in zip(AGENTS, self.core.infos(), strict=True)}  # fmt: skip


def _batched(actions: dict[str, Any]) -> dict[str, Any]:
    """Single-match actions with a leading axis of one (validated by the core)."""
    if not isinstance(actions, dict):
        raise TypeError(f"actions must be a dict keyed by agent, got {type(actions).__name__}")
    return {a: np.asarray(v)[None] if np.ndim(v) == 1 else v for a, v in actions.items()}


def parallel_env(**kwargs: Any) -> Mission7bParallelEnv:
    """The parallel (simultaneous-move) form of Mission 7b."""
    return Mission7bParallelEnv(**kwargs)


def raw_env(**kwargs: Any):
    """The AEC form, converted from the parallel env by PettingZoo."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs: Any):
    """The AEC form (``parallel_to_aec``, with PettingZoo's order-enforcing wrapper)."""
    return raw_env(**kwargs)
