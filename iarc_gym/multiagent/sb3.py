"""Mission 7b self-play for Stable-Baselines3: one shared policy flies both UAVs.

:class:`SelfPlayVecEnv` holds N matches of :class:`~iarc_gym.multiagent.mission7b_v0.
Mission7bMatches` and shows SB3 2N environments: slot 2i is match i's ``uav_0`` and slot
2i + 1 its ``uav_1``, each in its own frame, so one policy (parameter sharing) plays
both seats and learns from both sides' experience. A match that ends ends both its slots
and restarts at once (SB3's convention: the returned observation is the new match's,
``info["terminal_observation"]`` the last one, ``info["episode"]`` the seat's return and
length). With ``zero_sum=True`` (the default here) each seat is paid its score change
minus the opponent's, so what one seat gains the other loses. A seat whose UAV faults
(``on_fault="leave"``, the default) is paid its final reward at that step and 0 after it
while the other plays on; its slot stays in the batch, its observation the world seen
from its held UAV, and it is done when its match ends.

With ``opponent=factory`` (``factory(env) -> policy``, e.g. ``lambda env:
iarc_gym.agents.make("pfpn", env)``) the env shows N environments instead: in match i
the learner flies ``uav_{i % 2}`` (sides alternate, as the benchmark's matches do) and
the factory's policy the other UAV; what evaluation during self-play training uses.

    from stable_baselines3 import PPO
    from iarc_gym.multiagent.sb3 import SelfPlayVecEnv
    PPO("MlpPolicy", SelfPlayVecEnv(32, seed=0)).learn(100_000)
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..checks import check_actions, check_int, check_kwargs, resolve_seeds
from ..envs.task import keyword_names
from .mission7b_v0 import AGENTS, Mission7bMatches

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "iarc_gym.multiagent.sb3 needs Stable-Baselines3: pip install 'iarc-gym[train]'"
    ) from e

__all__ = ["SelfPlayVecEnv"]


class SelfPlayVecEnv(VecEnv):
    """N Mission 7b matches as 2N SB3 environments (module docstring); ``kwargs`` are
    :class:`Mission7bMatches`' (``zero_sum`` defaults to True;
    :func:`~iarc_gym.envs.task.keyword_names` lists them).
    Match i is seeded with ``seed + i`` at the first reset, and its generator goes on
    from there."""

    def __init__(
        self,
        num_matches: int = 8,
        seed: int | None = None,
        *,
        opponent: Callable[[Any], Callable] | None = None,
        **kwargs: Any,
    ) -> None:
        n = check_int("num_matches", num_matches, 1, 1 << 16)
        check_kwargs("SelfPlayVecEnv", kwargs, keyword_names(Mission7bMatches))
        kwargs.setdefault("zero_sum", True)
        self.task = Mission7bMatches(n, **kwargs)
        t = self.task
        self.layout, self.rules, self.uav_model, self.dt = t.layout, t.rules, t.uav, t.dt
        self.render_mode = None
        m = np.arange(n)
        if opponent is None:  # slot 2i + k: match i, seat k
            self._match, self._seat = np.repeat(m, 2), np.tile([0, 1], n)
            self.opponent = None
        else:
            if not callable(opponent):
                raise TypeError(f"opponent must be a factory(env) -> policy, got {opponent!r}")
            self._match, self._seat = m, m % 2
            self.opponent = opponent(self)
        super().__init__(len(self._match), t.layout.box(), t.action_space)
        self._pending_seed = seed
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, np.int64)
        self._t0 = time.perf_counter()

    @property
    def num_matches(self) -> int:
        return self.task.num_matches

    def _flat_obs(self) -> np.ndarray:
        o = self.task.observe()  # (2, N, size)
        if self.opponent is not None:
            self._opp_obs = o[1 - self._seat, self._match]
        return o[self._seat, self._match]

    def seed(self, seed: int | None = None):
        self._pending_seed = seed
        return resolve_seeds(seed, self.num_envs)

    def reset(self):
        if self._pending_seed is not None:
            for i, s in enumerate(resolve_seeds(self._pending_seed, self.num_matches)):
                self.task.seed(i, s)
        self._pending_seed = None
        self.task.reset()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return self._flat_obs()

    def step_async(self, actions: np.ndarray) -> None:
        """Keep ``actions`` ((num_envs, 3), a float or int dtype, finite) for
        :meth:`step_wait`, checked now (:func:`~iarc_gym.checks.check_actions`: a
        ``TypeError`` for None, bool, complex, str or object, a ``ValueError`` for another
        shape, NaN or inf), and nothing is kept then."""
        self._actions = check_actions(actions, (self.num_envs, 3), "actions")

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_async must be called before step_wait")
        n, ms, ks = self.num_matches, self._match, self._seat
        a, self._actions = self._actions, None
        both = np.zeros((n, 2, 3), np.float32)
        both[ms, ks] = a  # checked by step_async
        if self.opponent is not None:
            both[ms, 1 - ks] = self.opponent(self._opp_obs)
            if not np.isfinite(both).all():
                raise ValueError("the opponent's actions contain NaN or inf; nothing was stepped")
        self.task.set_checked_actions(both)
        self.task.step()
        rewards = self.task.rewards()[ms, ks].astype(np.float32)
        te, tr = self.task.terminated(), self.task.truncated()
        ended = te | tr
        self._returns += rewards
        self._lengths += 1
        obs = self._flat_obs()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        dones = ended[ms]
        if ended.any():
            t = round(time.perf_counter() - self._t0, 6)
            per_agent = self.task.infos()
            for i in np.flatnonzero(dones):
                m, k = ms[i], ks[i]
                d = infos[i]
                d.update({key: np.asarray(v[m]).tolist() for key, v in per_agent[k].items()})
                d["agent"] = AGENTS[k]
                d["terminal_observation"] = obs[i].copy()
                d["TimeLimit.truncated"] = bool(tr[m] and not te[m])
                d["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]), "t": t}
            self._returns[dones] = 0.0
            self._lengths[dones] = 0
            self.task.reset(ended)
            obs = self._flat_obs()
        return obs, rewards, dones, infos

    def close(self) -> None:
        pass

    def get_images(self):
        return []

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = getattr(self, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        fn = getattr(self, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """True for SB3's ``Monitor`` only: the env writes Monitor's ``episode`` itself."""
        from stable_baselines3.common.monitor import Monitor

        return [wrapper_class is Monitor for _ in self._indices(indices)]

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """The full state of slot ``index``'s match."""
        return self.task.world_state(int(self._match[index]))
