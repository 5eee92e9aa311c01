"""The greedy planner's decisions as Mission7aMacro-v0 actions (``planner_macro``).

:class:`MacroPlanner` asks :class:`~iarc_gym.planning.strategies.GreedyPlanner` which
target it would work on now and with which skill, from the macro env's worlds seen in
Mission7a-v0's goal frame, and names that skill as a macro action: a touch or a block of
the target's slot (its rank by distance, the slots of the relative observation), or the
wait when the planner has no target. It shows what the planner's choices are worth as
macro actions, and is the expert that ``iarc-gym train --bc planner_macro``
clones into a macro-action policy (docs/training.md).

It is the suite's one privileged policy: it reads the worlds of the env it was made for
(a teacher's view), where every other policy reads the observation only, so it lives here
in ``agents/`` (above ``envs/``) and not in ``planning/`` (docs/architecture.md).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..envs.obs import (
    KERNEL_FIELDS,
    fill_mission_obs,
    mission7a_layout,
    mission_scales,
    relative_order,
)
from ..planning.strategies import GreedyPlanner, PlannerParams

__all__ = ["MacroPlanner", "macro_task"]


def macro_task(env):
    """The :class:`~iarc_gym.envs.mission7a_macro.MacroBatch` under ``env`` (single,
    vector or SB3 adapter), or None."""
    from ..envs.mission7a_macro import MacroBatch
    from .scripted import env_task

    task = env_task(env)
    return task if isinstance(task, MacroBatch) else None


class MacroPlanner:
    """``policy(obs) -> actions``: the greedy planner's current choice in every world of
    the macro env it was made for (module docstring). It reads those worlds' state, so it
    flies only that env; ``obs`` gives the batch shape ((n, size) or (size,))."""

    def __init__(self, env, params: PlannerParams | None = None) -> None:
        task = macro_task(env)
        if task is None:
            raise TypeError(
                "planner_macro chooses Mission7aMacro-v0's skills; "
                f"{type(getattr(env, 'unwrapped', env)).__name__} is another env"
            )
        self.task = task
        inner = task.inner
        self.layout = mission7a_layout(inner.rules, inner.uav)
        self._offsets = self.layout.offsets(KERNEL_FIELDS)
        self._scales = mission_scales(self.layout)
        face = SimpleNamespace(layout=self.layout, uav_model=inner.uav, rules=inner.rules)
        self.planner = GreedyPlanner(face, params)
        self._goal = np.empty((task.n_worlds, self.layout.size), np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        lead = obs.shape[:-1]
        b, n = self.task.n_worlds, self.task.rules.n_targets
        if int(np.prod(lead)) != b:
            raise ValueError(f"obs has {int(np.prod(lead))} rows; the env has {b} worlds")
        s = self.task.inner.state
        fill_mission_obs(self._goal, self._offsets, s, k=0, side=0, scales=self._scales)
        self.planner.command(self._goal)
        j, blk = self.planner.target, self.planner.blocking
        slot = np.argmax(relative_order(s, 0) == np.maximum(j, 0)[:, None], axis=1)
        act = np.where(j < 0, 2 * n, np.where(blk, n + slot, slot))
        return act.astype(np.int64).reshape(lead)
