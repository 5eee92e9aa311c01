"""Mission 7b head to head over the batched world: N matches of two UAVs at once.

:class:`Mission7bMatches` is the engine of the PettingZoo env (a batch of one) and of
fast self-play and evaluation (a batch of many). Agent ``uav_0`` herds toward y = +10,
``uav_1`` toward y = -10. Each agent observes and acts in its own goal-oriented frame
(the world turned by pi for ``uav_1``), so one policy can play either side.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..envs.core import Mission7Batch, check_unknown_kwargs
from ..envs.obs import POS_BOUND, ObsField, ObsLayout, mission7a_layout
from ..rules import MissionRules, get_rules
from ..vehicle import UAVModel

__all__ = ["AGENTS", "Mission7bMatches", "mission7b_layout", "COLLISION_MODES"]

AGENTS = ("uav_0", "uav_1")
"""Agent names; index k is side k (green line y = +10 for 0, y = -10 for 1)."""

COLLISION_MODES = ("end", "penalty")
"""``uav_collision="end"``: a UAV-UAV collision is a fault of both and ends the match;
``"penalty"``: it costs each UAV ``collision_penalty`` reward and the match goes on."""


def mission7b_layout(n_targets: int = 10, n_obstacles: int = 4) -> ObsLayout:
    """Mission7a's layout (in the agent's own frame) followed by the opponent UAV.

    The first fields are exactly Mission7a-v0's, so a Mission7a policy reads
    ``obs[..., :115]``.
    """
    b = POS_BOUND
    fields = list(mission7a_layout(n_targets, n_obstacles).fields)
    fields += [
        ObsField("opponent_pos", (3,), -b, b,
                 "opponent x, y over the half size, altitude over the ceiling"),
        ObsField("opponent_vel", (3,), -b, b,
                 "opponent vx, vy over the top speed, vz over the top climb rate"),
    ]  # fmt: skip
    return ObsLayout(fields)


class Mission7bMatches:
    """N Mission 7b matches stepped together.

    Args:
        num_matches: N.
        rules, dt, uav_model, shaping: as Mission7a-v0 (shaping per side, in its frame).
        zero_sum: if true, each agent's reward is its own minus the opponent's.
        uav_collision: one of :data:`COLLISION_MODES`.
        collision_penalty: reward each UAV loses per collision in ``"penalty"`` mode.
        max_cycles: optional step limit per match (truncation), on top of 600 s.

    Rewards per side: the change of that side's score / 1000: +2 for a target out
    through its own green line, -1 for one out through any other edge (the opponent's
    green line and the two white edges), plus shaping.
    """

    _KWARGS = ["rules", "dt", "uav_model", "shaping", "zero_sum", "uav_collision",
               "collision_penalty", "max_cycles"]  # fmt: skip

    def __init__(self, num_matches: int = 1, *, rules: str | MissionRules | None = None,
                 dt: float = 0.1, uav_model: str | UAVModel | None = None, shaping=None,
                 zero_sum: bool = False, uav_collision: str = "end",
                 collision_penalty: float = 1.0, max_cycles: int | None = None,
                 **unknown: Any) -> None:  # fmt: skip
        check_unknown_kwargs("Mission7bMatches", unknown, self._KWARGS)
        if uav_collision not in COLLISION_MODES:
            raise ValueError(f"uav_collision must be one of {COLLISION_MODES}, "
                             f"got {uav_collision!r}")  # fmt: skip
        if not np.isfinite(collision_penalty) or collision_penalty < 0:
            raise ValueError(f"collision_penalty must be finite and >= 0, got "
                             f"{collision_penalty}")  # fmt: skip
        if max_cycles is not None and int(max_cycles) < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles}")
        r = get_rules(rules)
        if uav_collision == "penalty":
            r = r.replace(uav_collision_is_fault=False)
        self.zero_sum = bool(zero_sum)
        self.uav_collision = uav_collision
        self.collision_penalty = float(collision_penalty)
        self.max_cycles = None if max_cycles is None else int(max_cycles)
        self.batch = Mission7Batch(num_matches, 2, rules=r, dt=dt, uav_model=uav_model,
                                   shaping=shaping)  # fmt: skip
        self.rules = self.batch.rules
        self.layout = mission7b_layout(self.rules.n_targets, self.rules.n_obstacles)
        self.num_matches = num_matches
        self._obs = np.zeros((2, num_matches, self.layout.size), np.float32)
        self._obs7a = np.zeros((num_matches, self.layout.size - 6), np.float32)
        self._actions = np.zeros((num_matches, 2, 3))
        self._steps = np.zeros(num_matches, np.int64)
        self._prev_latch = np.zeros((num_matches, 2), np.bool_)
        self.rewards = np.zeros((num_matches, 2))

    # ------------------------------------------------------------------ reset, step
    def seed(self, index: int, seed: int | None) -> None:
        self.batch.seed(index, seed)

    def reset(self, mask: np.ndarray | None = None) -> None:
        mask = np.ones(self.num_matches, np.bool_) if mask is None else mask
        self.batch.reset(mask)
        self._steps[mask] = 0
        self._prev_latch[mask] = False
        self.rewards[mask] = 0.0

    def set_actions(self, actions: dict[str, Any]) -> None:
        """Check ``{agent: (N, 3) own-frame action}`` and turn it into world-frame commands.

        Raises ``ValueError`` for a missing agent, an unknown key, an unreadable shape, or
        NaN/inf; nothing is changed then.
        """
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict keyed by agent, got "
                            f"{type(actions).__name__}")  # fmt: skip
        unknown = [k for k in actions if k not in AGENTS]
        if unknown:
            raise ValueError(f"unknown agent(s) {unknown}; agents: {list(AGENTS)}")
        missing = [a for a in AGENTS if a not in actions]
        if missing:
            raise ValueError(f"missing action for agent(s) {missing}")
        a = np.empty((self.num_matches, 2, 3))
        shape = (self.num_matches, 3)
        for k, name in enumerate(AGENTS):
            try:
                v = np.asarray(actions[name], dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise ValueError(f"action of {name} cannot be read as numbers: {e}") from None
            if v.size != self.num_matches * 3:
                raise ValueError(f"action of {name} has shape {v.shape}; expected {shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"action of {name} contains NaN or inf; nothing was stepped")
            a[:, k] = v.reshape(shape)
        a[:, 1, :2] *= -1.0  # uav_1 acts in the frame turned by pi
        self.batch.set_actions(a)

    def step(self, active: np.ndarray | None = None) -> None:
        """Advance the matches in ``active`` (all running ones when ``None``)."""
        batch = self.batch
        if active is None:
            active = ~batch.world.done
        batch.step(active)
        self._steps[active] += 1
        r = batch.reward_score + batch.reward_shaping
        if self.uav_collision == "penalty":
            latch = batch.state.uav_uav_latch
            new = latch & ~self._prev_latch
            r = r - self.collision_penalty * new
            self._prev_latch[:] = latch
        if self.zero_sum:
            r = np.stack([r[:, 0] - r[:, 1], r[:, 1] - r[:, 0]], axis=1)
        r[~active] = 0.0
        self.rewards[:] = r

    @property
    def terminated(self) -> np.ndarray:
        return self.batch.state.terminated.copy()

    @property
    def truncated(self) -> np.ndarray:
        tr = self.batch.state.truncated.copy()
        if self.max_cycles is not None:
            tr |= (self._steps >= self.max_cycles) & ~self.batch.state.terminated
        return tr

    # ------------------------------------------------------------------ views
    def observe(self) -> np.ndarray:
        """(2, N, size) float32: each agent's observation in its own frame."""
        s = self.batch.state
        n7a = self.layout.size - 6
        h = self.rules.half_size
        uav = self.batch.uav
        for k in range(2):
            out = self._obs[k]
            out[:, :n7a] = self.batch.observe(k, side=k, out=self._obs7a)
            q = 1 - k
            sg = -1.0 if k == 1 else 1.0
            out[:, n7a + 0] = sg * s.uav_pos[:, q, 0] / h
            out[:, n7a + 1] = sg * s.uav_pos[:, q, 1] / h
            out[:, n7a + 2] = s.uav_pos[:, q, 2] / self.rules.ceiling
            out[:, n7a + 3] = sg * s.uav_vel[:, q, 0] / uav.max_speed_xy
            out[:, n7a + 4] = sg * s.uav_vel[:, q, 1] / uav.max_speed_xy
            out[:, n7a + 5] = s.uav_vel[:, q, 2] / uav.max_speed_z
            np.clip(out[:, n7a:], -POS_BOUND, POS_BOUND, out=out[:, n7a:])
        return self._obs

    def infos(self) -> list[dict[str, np.ndarray]]:
        """Per agent, (N,) arrays: score, herded, lost, faults, touches, time, reward
        terms, is_success, uav_collision (the collision flag)."""
        s = self.batch.state
        out = []
        for k in range(2):
            d = self.batch.info_arrays(k)
            d["reward"] = self.rewards[:, k].copy()
            d["uav_collision"] = (s.uav_fault_flags[:, k] & 8) != 0
            out.append(d)
        return out
