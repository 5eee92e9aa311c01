"""Named observation layouts and the compiled kernel that fills them.

An :class:`ObsLayout` is an ordered list of named fields, each with a shape, finite
bounds and a scale; a flat observation is their concatenation. ``layout.slice(obs, name)``
reads one field from flat observations of any leading shape, ``layout.unpack(obs)`` all
of them as a dict (the ``obs_format="dict"`` form).

Positions are divided by the arena's half size (so the edge lines are at +/-1), the
UAV's altitude by the ceiling, velocities by the vehicle's top speeds, times by their
periods. Each UAV sees the world in its own goal-oriented frame: for side 1 (7b) the
frame is turned by pi, so every side's green line is at y = +1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from numba import njit, prange

from .._jit import serial_and_parallel

__all__ = ["ObsField", "ObsLayout", "mission7a_layout", "fill_mission_obs"]


@dataclass(frozen=True)
class ObsField:
    """One named field of an observation."""

    name: str
    shape: tuple[int, ...]
    low: float
    high: float
    doc: str

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1


class ObsLayout:
    """An ordered set of :class:`ObsField`; see the module docstring."""

    def __init__(self, fields: list[ObsField]) -> None:
        self.fields = list(fields)
        self._slices: dict[str, tuple[slice, tuple[int, ...]]] = {}
        start = 0
        for f in self.fields:
            self._slices[f.name] = (slice(start, start + f.size), f.shape)
            start += f.size
        self.size = start

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.fields]

    def slice(self, obs: np.ndarray, name: str) -> np.ndarray:
        """Field ``name`` of flat observations ``obs`` (..., size), shaped (..., *shape)."""
        try:
            sl, shape = self._slices[name]
        except KeyError:
            raise KeyError(
                f"no observation field {name!r}; fields: {', '.join(self.names)}"
            ) from None
        obs = np.asarray(obs)
        return obs[..., sl].reshape(obs.shape[:-1] + shape)

    def unpack(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """All fields of ``obs`` by name."""
        return {name: self.slice(obs, name) for name in self.names}

    def low(self) -> np.ndarray:
        return np.concatenate([np.full(f.size, f.low, np.float32) for f in self.fields])

    def high(self) -> np.ndarray:
        return np.concatenate([np.full(f.size, f.high, np.float32) for f in self.fields])

    def box(self) -> spaces.Box:
        """The flat observation space."""
        return spaces.Box(self.low(), self.high(), (self.size,), np.float32)

    def dict_space(self) -> spaces.Dict:
        """The ``obs_format="dict"`` observation space."""
        return spaces.Dict(
            {f.name: spaces.Box(f.low, f.high, f.shape, np.float32) for f in self.fields}
        )

    def table(self) -> str:
        """A markdown table of the layout (for docs)."""
        rows = ["| field | shape | bounds | meaning |", "| --- | --- | --- | --- |"]
        for f in self.fields:
            rows.append(f"| `{f.name}` | {f.shape} | [{f.low}, {f.high}] | {f.doc} |")
        return "\n".join(rows)


POS_BOUND = 2.0
"""Bound of normalised positions and velocities (values are clipped to it)."""


def mission7a_layout(n_targets: int = 10, n_obstacles: int = 4) -> ObsLayout:
    """The Mission7a-v0 observation layout (one UAV)."""
    b = POS_BOUND
    return ObsLayout(
        [
            ObsField(
                "uav_pos", (3,), -b, b, "UAV x, y over the half size, altitude over the ceiling"
            ),
            ObsField(
                "uav_vel",
                (3,),
                -b,
                b,
                "UAV vx, vy over the top horizontal speed, vz over the top climb rate",
            ),
            ObsField("target_pos", (n_targets, 2), -b, b, "target x, y over the half size"),
            ObsField("target_heading", (n_targets, 2), -1.0, 1.0, "cos and sin of the heading"),
            ObsField("target_in_play", (n_targets,), 0.0, 1.0, "1 while in the arena"),
            ObsField(
                "target_mode",
                (n_targets, 4),
                0.0,
                1.0,
                "one-hot TargetMode: FORWARD, NOISE, REVERSE, TOUCH",
            ),
            ObsField(
                "target_reverse_in",
                (n_targets,),
                0.0,
                1.0,
                "time to the next timed reversal over reverse_period",
            ),
            ObsField("obstacle_pos", (n_obstacles, 2), -b, b, "obstacle x, y over the half size"),
            ObsField("time_left", (1,), 0.0, 1.0, "time left over time_limit"),
        ]
    )


@njit(cache=True, inline="always")
def _clip(v, b):
    return max(-b, min(b, v))


def _fill_batch(
    k,
    side,
    out,
    time,
    tpos,
    tdir,
    tmode,
    trev,
    in_play,
    opos,
    upos,
    uvel,
    half,
    ceiling,
    vmax_xy,
    vmax_z,
    rev_period,
    time_limit,
):
    """Write UAV k's observation of every world into ``out`` (B, size), in side's frame."""
    b = POS_BOUND
    sg = -1.0 if side == 1 else 1.0
    n = tpos.shape[1]
    m = opos.shape[1]
    p_pos = 6
    p_head = p_pos + 2 * n
    p_play = p_head + 2 * n
    p_mode = p_play + n
    p_rev = p_mode + 4 * n
    p_obs = p_rev + n
    p_time = p_obs + 2 * m
    for i in prange(out.shape[0]):
        out[i, 0] = _clip(sg * upos[i, k, 0] / half, b)
        out[i, 1] = _clip(sg * upos[i, k, 1] / half, b)
        out[i, 2] = _clip(upos[i, k, 2] / ceiling, b)
        out[i, 3] = _clip(sg * uvel[i, k, 0] / vmax_xy, b)
        out[i, 4] = _clip(sg * uvel[i, k, 1] / vmax_xy, b)
        out[i, 5] = _clip(uvel[i, k, 2] / vmax_z, b)
        for j in range(n):
            for q in range(4):
                out[i, p_mode + 4 * j + q] = 0.0
            if in_play[i, j]:
                out[i, p_pos + 2 * j] = _clip(sg * tpos[i, j, 0] / half, b)
                out[i, p_pos + 2 * j + 1] = _clip(sg * tpos[i, j, 1] / half, b)
                out[i, p_head + 2 * j] = sg * tdir[i, j, 0]
                out[i, p_head + 2 * j + 1] = sg * tdir[i, j, 1]
                out[i, p_play + j] = 1.0
                out[i, p_mode + 4 * j + tmode[i, j]] = 1.0
                left = (rev_period - trev[i, j]) / rev_period
                out[i, p_rev + j] = max(0.0, min(1.0, left))
            else:
                out[i, p_pos + 2 * j] = 0.0
                out[i, p_pos + 2 * j + 1] = 0.0
                out[i, p_head + 2 * j] = 0.0
                out[i, p_head + 2 * j + 1] = 0.0
                out[i, p_play + j] = 0.0
                out[i, p_rev + j] = 0.0
        for o in range(m):
            out[i, p_obs + 2 * o] = _clip(sg * opos[i, o, 0] / half, b)
            out[i, p_obs + 2 * o + 1] = _clip(sg * opos[i, o, 1] / half, b)
        out[i, p_time] = max(0.0, min(1.0, (time_limit - time[i]) / time_limit))


_fill_serial, _fill_parallel = serial_and_parallel(_fill_batch)


def fill_mission_obs(out: np.ndarray, state, k: int, side: int, rules, uav_model) -> None:
    """Fill ``out`` (B, layout.size) float32 with UAV k's observations (layout of
    :func:`mission7a_layout`), seen from ``side``'s goal-oriented frame."""
    kernel = _fill_parallel if out.shape[0] >= 256 else _fill_serial
    kernel(
        k,
        side,
        out,
        state.time,
        state.target_pos,
        state.target_dir,
        state.target_mode,
        state.target_reverse_elapsed,
        state.target_in_play,
        state.obstacle_pos,
        state.uav_pos,
        state.uav_vel,
        rules.half_size,
        rules.ceiling,
        uav_model.max_speed_xy,
        uav_model.max_speed_z,
        rules.reverse_period,
        rules.time_limit,
    )
