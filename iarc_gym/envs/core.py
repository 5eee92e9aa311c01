"""The batched Mission 7 task: one world core, a UAV model, actions, observations, reward.

:class:`Mission7Batch` is what every face of the suite drives: the single Gymnasium env
is a batch of one, the native vector env and the Stable-Baselines3 adapter are batches
of N. Rewards, shaping and info are computed here once, for all of them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from gymnasium.utils import seeding

from ..rules import MissionRules, get_rules
from ..sim import World
from ..vehicle import UAVModel, make_uav_model
from .obs import fill_mission_obs, mission7a_layout

__all__ = ["Mission7Batch", "SHAPING_TERMS", "resolve_shaping", "check_unknown_kwargs"]

SHAPING_TERMS = {
    "progress": "weight x the sum over targets in play of their displacement toward the "
    "side's green line this step, over the half size (m / m)",
    "proximity": "-weight x dt x the horizontal distance from the UAV to the nearest "
    "target in play, over the arena size (per second)",
    "fault": "-weight x the number of new faults this step",
}
"""Optional reward-shaping terms (``shaping={"name": weight}``); all off by default."""

DEFAULT_SHAPING = {"progress": 1.0, "proximity": 0.0, "fault": 1.0}
"""The weights ``shaping=True`` selects."""


def check_unknown_kwargs(owner: str, unknown: Mapping, valid: list[str]) -> None:
    """Raise ``TypeError`` naming unknown keyword arguments and listing the valid ones."""
    if unknown:
        raise TypeError(
            f"{owner} got unknown keyword argument(s) {', '.join(map(repr, unknown))}; "
            f"valid keyword arguments: {', '.join(valid)}"
        )


def resolve_shaping(shaping) -> dict[str, float]:
    """``None``/``False`` (no shaping), ``True`` (:data:`DEFAULT_SHAPING`) or a mapping of
    term name to non-negative weight."""
    if shaping is None or shaping is False:
        return {}
    if shaping is True:
        return dict(DEFAULT_SHAPING)
    if not isinstance(shaping, Mapping):
        raise TypeError(
            f"shaping must be None, True or a mapping of term to weight, got "
            f"{type(shaping).__name__}"
        )
    out = {}
    for name, w in shaping.items():
        if name not in SHAPING_TERMS:
            raise ValueError(
                f"unknown shaping term {name!r}; valid terms: {', '.join(SHAPING_TERMS)}"
            )
        w = float(w)
        if not math.isfinite(w) or w < 0:
            raise ValueError(f"shaping weight for {name!r} must be finite and >= 0, got {w}")
        out[name] = w
    return out


def check_dt(dt) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
        raise TypeError(f"dt must be a number of seconds, got {type(dt).__name__}")
    dt = float(dt)
    if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
        raise ValueError(f"dt must be in (0, 1] s, got {dt}")
    return dt


class Mission7Batch:
    """B Mission 7 worlds with K UAVs and the task around them.

    Args:
        n_worlds: B.
        n_uavs: K (1 for 7a, 2 for 7b).
        rules: preset name or :class:`~iarc_gym.rules.MissionRules`.
        dt: env step, s.
        uav_model: name or :class:`~iarc_gym.vehicle.UAVModel`.
        shaping: see :func:`resolve_shaping`.
    """

    def __init__(
        self,
        n_worlds: int,
        n_uavs: int = 1,
        rules: str | MissionRules | None = None,
        dt: float = 0.1,
        uav_model: str | UAVModel | None = None,
        shaping=None,
    ) -> None:
        self.rules = get_rules(rules)
        self.dt = check_dt(dt)
        self.uav = make_uav_model(uav_model)
        self.shaping = resolve_shaping(shaping)
        self.world = World(
            n_worlds,
            n_uavs,
            self.rules,
            uav_radius=self.uav.body_radius,
            extra_size=self.uav.extra_size,
        )
        self.layout = mission7a_layout(self.rules.n_targets, self.rules.n_obstacles)
        b, k = n_worlds, n_uavs
        self.rngs: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(b)]
        self._cmd = np.zeros((b, k, 3))
        self._prev_score = np.zeros((b, max(k, 1)))
        self._prev_faults = np.zeros((b, k), np.int32)
        self._prev_ty = np.zeros((b, self.rules.n_targets))
        self.reward_score = np.zeros((b, k))
        self.reward_shaping = np.zeros((b, k))

    @property
    def n_worlds(self) -> int:
        return self.world.n_worlds

    @property
    def n_uavs(self) -> int:
        return self.world.n_uavs

    @property
    def state(self):
        return self.world.state

    # ----------------------------------------------------------------- seeding, reset
    def seed(self, index: int, seed: int | None) -> None:
        """Give world ``index`` a fresh generator seeded with ``seed``."""
        self.rngs[index] = seeding.np_random(seed)[0]

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Reset the worlds in ``mask`` (all when ``None``), drawing from their generators."""
        s = self.state
        if mask is None:
            mask = np.ones(self.n_worlds, np.bool_)
        self.world.reset(mask, rngs=self.rngs)
        self.uav.reset(mask, s.uav_pos, s.uav_vel, s.uav_extra)
        self._prev_score[mask] = s.score[mask]
        self._prev_faults[mask] = s.uav_faults[mask]
        self._prev_ty[mask] = s.target_pos[mask, :, 1]
        self.reward_score[mask] = 0.0
        self.reward_shaping[mask] = 0.0

    # ----------------------------------------------------------------- actions
    def set_actions(self, actions, shape: tuple[int, ...] | None = None) -> None:
        """Read ``actions`` as ``shape`` (default (B, K, 3)), check them and turn them into
        the velocity commands of the next :meth:`step`.

        Raises ``ValueError`` when they cannot be read as ``shape`` or hold NaN or inf;
        nothing is changed then. Finite values outside [-1, 1] are clipped.
        """
        shape = (self.n_worlds, self.n_uavs, 3) if shape is None else shape
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"action cannot be read as numbers of shape {shape}: {e}") from None
        if a.shape != shape:
            if a.size != int(np.prod(shape)):
                raise ValueError(f"action has shape {a.shape}; expected {shape}")
            a = a.reshape(shape)
        self.uav.command_from_action(a.reshape(self.n_worlds, self.n_uavs, 3), out=self._cmd)

    # ----------------------------------------------------------------- step
    def step(self, active: np.ndarray | None = None) -> None:
        """Advance the worlds in ``active`` (all whose run has not ended when ``None``) by
        ``dt`` with the commands of the last :meth:`set_actions`; updates the rewards."""
        s = self.state
        if active is None:
            active = ~self.world.done
        if self.shaping.get("progress"):
            np.copyto(self._prev_ty, s.target_pos[:, :, 1])
        self.uav.step(s.uav_pos, s.uav_vel, s.uav_extra, self._cmd, s.uav_floor, active, self.dt)
        self.world.step(self.dt)
        self._rewards(active)

    def _rewards(self, active: np.ndarray) -> None:
        s = self.state
        k = self.n_uavs
        np.multiply(s.score[:, :k] - self._prev_score[:, :k], 1e-3, out=self.reward_score)
        self._prev_score[:] = s.score
        shaping = self.reward_shaping
        if self.shaping:
            shaping[:] = 0.0
            w = self.shaping
            if w.get("progress"):
                dy = s.target_pos[:, :, 1] - self._prev_ty
                dy = np.where(s.target_in_play, dy, 0.0).sum(axis=1) / self.rules.half_size
                for side in range(k):
                    shaping[:, side] += w["progress"] * (dy if side == 0 else -dy)
            if w.get("proximity"):
                for side in range(k):
                    d = np.hypot(
                        s.target_pos[:, :, 0] - s.uav_pos[:, side, None, 0],
                        s.target_pos[:, :, 1] - s.uav_pos[:, side, None, 1],
                    )
                    d = np.where(s.target_in_play, d, np.inf).min(axis=1)
                    d = np.where(np.isfinite(d), d, 0.0)
                    shaping[:, side] -= w["proximity"] * self.dt * d / self.rules.arena_size
            if w.get("fault"):
                shaping -= w["fault"] * (s.uav_faults - self._prev_faults)
            shaping[~active] = 0.0
            self._prev_faults[:] = s.uav_faults

    # ----------------------------------------------------------------- observation, info
    def observe(
        self, k: int = 0, side: int | None = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Flat observations (B, layout.size) float32 of UAV k in its own side's frame."""
        if out is None:
            out = np.empty((self.n_worlds, self.layout.size), np.float32)
        fill_mission_obs(out, self.state, k, k if side is None else side, self.rules, self.uav)
        return out

    def reward(self, k: int = 0) -> np.ndarray:
        """(B,) float64: the last step's reward of UAV k (score change / 1000 + shaping)."""
        return self.reward_score[:, k] + self.reward_shaping[:, k]

    def info(self, b: int = 0, k: int = 0) -> dict[str, float | int | bool]:
        """World b's info for UAV k's side as Python scalars (the keys of
        :meth:`info_arrays`)."""
        s = self.state
        herded = int(s.herded[b, k])
        return {
            "score": float(s.score[b, k]),
            "herded": herded,
            "lost": int(s.lost[b, k]),
            "faults": int(s.uav_faults[b, k]),
            "touches": int(s.uav_touches[b, k]),
            "time": float(s.time[b]),
            "reward_score": float(self.reward_score[b, k]),
            "reward_shaping": float(self.reward_shaping[b, k]),
            "is_success": herded >= self.rules.success_herded,
        }

    def info_arrays(self, k: int = 0) -> dict[str, np.ndarray]:
        """Per-world info of UAV k's side as (B,) arrays."""
        s = self.state
        return {
            "score": s.score[:, k].copy(),
            "herded": s.herded[:, k].copy(),
            "lost": s.lost[:, k].copy(),
            "faults": s.uav_faults[:, k].copy(),
            "touches": s.uav_touches[:, k].copy(),
            "time": s.time.copy(),
            "reward_score": self.reward_score[:, k].copy(),
            "reward_shaping": self.reward_shaping[:, k].copy(),
            "is_success": s.herded[:, k] >= self.rules.success_herded,
        }
