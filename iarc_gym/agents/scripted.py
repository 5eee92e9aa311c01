"""Simple scripted policies for Mission7a-v0, reading only the observation.

Each maps a flat observation (..., 115), single or batched, to an action (..., 3) in
[-1, 1]. They decode the observation with the env's :class:`~iarc_gym.envs.obs.ObsLayout`
and its scales, so they work unchanged on the single env, the vector env and the SB3
adapter. On Intercept-v0, ``hover`` holds its altitude and ``greedy_touch`` pursues the
target (the ``pf`` guidance law: pursuit at the velocity-aware attractive speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RandomPolicy", "HoverPolicy", "GreedyTouchPolicy", "GreedyTouchParams"]


class RandomPolicy:
    """Uniform random actions in [-1, 1] from a ``numpy`` generator seeded with ``seed``
    (0 by default, so runs repeat; ``None`` for fresh entropy)."""

    def __init__(self, env, seed: int | None = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        shape = np.shape(obs)[:-1] + (3,)
        return self.rng.uniform(-1.0, 1.0, shape).astype(np.float32)


def _intercept_batch(env):
    """The env's :class:`~iarc_gym.envs.intercept.InterceptBatch`, or None."""
    from ..envs.intercept import InterceptBatch

    u = getattr(env, "unwrapped", env)
    b = getattr(getattr(u, "venv", u), "batch", None)
    return b if isinstance(b, InterceptBatch) else None


class _Decoder:
    def __init__(self, env) -> None:
        u = env.unwrapped
        self.layout = u.layout
        self.rules = u.rules
        self.uav = u.batch.uav

    def decode(self, obs):
        lay, h = self.layout, self.rules.half_size
        return dict(
            uav=lay.slice(obs, "uav_pos") * np.array([h, h, self.rules.ceiling]),
            t_pos=lay.slice(obs, "target_pos") * h,
            t_head=lay.slice(obs, "target_heading"),
            t_play=lay.slice(obs, "target_in_play") > 0.5,
            t_mode=np.argmax(lay.slice(obs, "target_mode"), axis=-1),
            o_pos=lay.slice(obs, "obstacle_pos") * h,
        )

    def to_action(self, vel):
        """World-frame velocity (..., 3) m/s to an action in [-1, 1]."""
        a = np.empty(vel.shape, np.float32)
        a[..., :2] = vel[..., :2] / self.uav.max_speed_xy
        a[..., 2] = vel[..., 2] / self.uav.max_speed_z
        return np.clip(a, -1.0, 1.0)


class HoverPolicy(_Decoder):
    """Climb to ``altitude`` m and hold position."""

    def __init__(self, env, altitude: float = 1.5) -> None:
        self._intercept = _intercept_batch(env)
        if self._intercept is None:
            super().__init__(env)
        else:
            self.uav = self._intercept.uav
            self.layout = self._intercept.layout
        self.altitude = altitude

    def __call__(self, obs):
        obs = np.asarray(obs, np.float32)
        if self._intercept is not None:
            z = self.layout.slice(obs, "uav_pos")[..., 2] * self._intercept.params.pos_scale
            vel = np.zeros(obs.shape[:-1] + (3,))
            vel[..., 2] = 1.5 * (self.altitude - z)
            return self.to_action(vel)
        d = self.decode(obs)
        vel = np.zeros(d["uav"].shape)
        vel[..., 2] = 1.5 * (self.altitude - d["uav"][..., 2])
        return self.to_action(vel)


@dataclass(frozen=True)
class GreedyTouchParams:
    """Constants of :class:`GreedyTouchPolicy` (m, m/s, s, rad)."""

    cruise_altitude: float = 1.2
    cruise_speed: float = 3.0
    descend_radius: float = 0.25
    descend_speed: float = 1.5
    good_heading: float = np.pi / 4
    lead_time: float = 0.4
    obstacle_clearance: float = 1.6
    arena_inset: float = 0.6


class GreedyTouchPolicy(_Decoder):
    """The simple scripted herder of ``iarc-gym demo``.

    It picks the target in play nearest to the UAV among those not heading within
    ``good_heading`` of the green line (+y), flies above a point a little ahead of it at
    ``cruise_altitude``, and when within ``descend_radius`` horizontally descends onto its
    top plate; a target that spins after a touch sends the UAV back up. It pushes away
    from obstacles closer than ``obstacle_clearance`` and stays inside the arena.
    """

    def __init__(self, env, params: GreedyTouchParams | None = None) -> None:
        self._pursuit = None
        if _intercept_batch(env) is not None:
            from .guidance import GuidancePolicy

            self._pursuit = GuidancePolicy(env, "pf")
            return
        super().__init__(env)
        self.p = params or GreedyTouchParams()

    def __call__(self, obs):
        if self._pursuit is not None:
            return self._pursuit(obs)
        obs = np.asarray(obs, np.float32)
        single = obs.ndim == 1
        obs2 = obs.reshape(-1, obs.shape[-1])
        d = self.decode(obs2)
        p = self.p
        uav = d["uav"]
        n = obs2.shape[0]
        vel = np.zeros((n, 3))
        heading_y = d["t_head"][..., 1]
        bad = d["t_play"] & (heading_y < np.cos(p.good_heading))
        dist = np.linalg.norm(d["t_pos"] - uav[:, None, :2], axis=-1)
        cand = np.where(bad, dist, np.inf)
        j = np.argmin(cand, axis=1)
        have = np.isfinite(cand[np.arange(n), j])
        tp = d["t_pos"][np.arange(n), j]
        th = d["t_head"][np.arange(n), j]
        mode = d["t_mode"][np.arange(n), j]
        aim = tp + self.rules.target_speed * p.lead_time * th
        rel = aim - uav[:, :2]
        r = np.linalg.norm(rel, axis=1)
        speed = np.minimum(p.cruise_speed, 1.5 * r)
        vel[:, :2] = rel * (speed / np.maximum(r, 1e-9))[:, None]
        close = (r < p.descend_radius) & (mode <= 1)
        z_goal = np.where(close, 0.0, p.cruise_altitude)
        vel[:, 2] = np.where(close, -p.descend_speed, 1.5 * (z_goal - uav[:, 2]))
        # idle: hover over the centre
        idle = ~have
        vel[idle, :2] = -uav[idle, :2]
        vel[idle, 2] = 1.5 * (p.cruise_altitude - uav[idle, 2])
        # obstacles: push away horizontally
        off = uav[:, None, :2] - d["o_pos"]
        od = np.linalg.norm(off, axis=-1)
        push = np.clip(p.obstacle_clearance - od, 0.0, None) / np.maximum(od, 1e-9)
        vel[:, :2] += 4.0 * (off * push[..., None]).sum(axis=1)
        # arena: stay inside
        lim = self.rules.half_size - p.arena_inset
        vel[:, :2] += 2.0 * (
            np.clip(-lim - uav[:, :2], 0, None) - np.clip(uav[:, :2] - lim, 0, None)
        )
        act = self.to_action(vel)
        return act[0] if single else act
