"""The Intercept-v0 observation: the task's parameters (:class:`InterceptTaskParams`),
its named layout (:func:`intercept_layout`), the compiled kernel that fills it, and the
camera scene (:class:`InterceptScene`) that fills its target fields from tracks for
``obs_mode="perception"``. :mod:`iarc_gym.envs.intercept` holds the task and its faces
(and re-exports these names).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import prange

from .._jit import serial_and_parallel
from ..checks import check_int, check_number
from ..layout import ObsField, ObsLayout
from ..rules import MissionRules
from ..sim.intercept import InterceptParams

__all__ = [
    "InterceptScene",
    "InterceptTaskParams",
    "OBS_FIELDS",
    "intercept_layout",
    "intercept_scales",
    "FLOOR_MARGIN",
    "OBSTACLE_TOP_MARGIN",
]


@dataclass(frozen=True)
class InterceptTaskParams:
    """The task's observation and reward settings (the world's physics are
    :class:`~iarc_gym.sim.intercept.InterceptParams`).

    Attributes:
        n_observed: number K of nearest obstacles in the observation (1-64).
        pos_scale: positions in the observation are divided by this, m.
        vel_scale: velocities in the observation are divided by this, m/s.
        obs_bound: every observation value is clipped to [-obs_bound, obs_bound].
        success_reward: reward on a rendezvous.
        failure_reward: reward on a crash or an obstacle contact.
        time_penalty: reward per second while running (negative: time costs), 1/s.
        approach_weight: weight of the potential-based approach term (gamma = 1):
            phi = -approach_weight x the UAV's distance to the target's plate over that
            distance at the start, 0 once the run has ended; over every run the term
            sums to exactly ``approach_weight``: it moves reward earlier, toward the
            target, and leaves how runs compare unchanged.
    """

    n_observed: int = 8
    pos_scale: float = 100.0
    vel_scale: float = 10.0
    obs_bound: float = 4.0
    success_reward: float = 10.0
    failure_reward: float = -10.0
    time_penalty: float = -0.01
    approach_weight: float = 1.0

    def __post_init__(self) -> None:
        check_int("InterceptTaskParams.n_observed", self.n_observed, 1, 64)
        for name in ("pos_scale", "vel_scale", "obs_bound"):
            check_number(
                f"InterceptTaskParams.{name}", getattr(self, name), 0.0, 1e6, low_open=True
            )
        for name in ("success_reward", "failure_reward", "time_penalty"):
            check_number(f"InterceptTaskParams.{name}", getattr(self, name), -1e6, 1e6)
        check_number("InterceptTaskParams.approach_weight", self.approach_weight, 0.0, 1e6)


OBS_FIELDS = (
    "uav_pos",
    "uav_vel",
    "target_pos",
    "target_vel",
    "obstacle_rel",
    "obstacle_radius",
    "obstacle_valid",
    "time",
)
"""The fields of the Intercept observation, in the order of the kernel's offsets."""


def intercept_layout(
    tp: InterceptTaskParams | None = None, params: InterceptParams | None = None
) -> ObsLayout:
    """The Intercept-v0 observation layout with K = ``tp.n_observed`` nearest obstacles."""
    tp = tp or InterceptTaskParams()
    k, b, ps, vs = tp.n_observed, tp.obs_bound, tp.pos_scale, tp.vel_scale
    tl = (params or InterceptParams()).time_limit
    return ObsLayout(
        [
            ObsField("uav_pos", (3,), -b, b, "UAV x, y, z over pos_scale (100 m)", ps),
            ObsField("uav_vel", (3,), -b, b, "UAV velocity over vel_scale (10 m/s)", vs),
            ObsField("target_pos", (3,), -b, b, "target top-plate centre over pos_scale", ps),
            ObsField("target_vel", (3,), -b, b, "target velocity over vel_scale", vs),
            ObsField("obstacle_rel", (k, 2), -b, b,
                     "nearest obstacles' centres minus the UAV's x, y, over pos_scale", ps),
            ObsField("obstacle_radius", (k,), 0.0, b, "their radii over pos_scale", ps),
            ObsField("obstacle_valid", (k,), 0.0, 1.0, "1 for an obstacle, 0 for padding"),
            ObsField("time", (1,), 0.0, 1.0, "time over time_limit", tl),
        ]
    )  # fmt: skip


def intercept_scales(layout: ObsLayout) -> tuple[float, float, float, float]:
    """What the observation kernel divides by, from the fields of ``layout``
    (:func:`intercept_layout`): the position scale (m), the velocity scale (m/s), the time
    limit (s), then the bound of its values."""
    f = layout.field
    return f("uav_pos").scale, f("uav_vel").scale, f("time").scale, f("uav_pos").high


def _observe_batch(
    off, out, upos, uvel, tpos, tvel, opos, orad, nobs, time, k_obs, ps, vs, tl, bnd, active
):
    """Fill the rows of ``out`` (B, size) where ``active`` (B,) holds: UAV pos/vel, target
    pos/vel, the K nearest obstacles' (by surface distance) relative x, y, radius and
    validity, time; ``off`` holds the offsets of :data:`OBS_FIELDS` in the layout."""
    p_upos, p_uvel, p_tpos, p_tvel, p_rel, p_rad, p_val, p_time = (
        off[0],
        off[1],
        off[2],
        off[3],
        off[4],
        off[5],
        off[6],
        off[7],
    )
    for b in prange(out.shape[0]):
        if not active[b]:
            continue
        for q in range(3):
            out[b, p_upos + q] = max(-bnd, min(bnd, upos[b, 0, q] / ps))
            out[b, p_uvel + q] = max(-bnd, min(bnd, uvel[b, 0, q] / vs))
            out[b, p_tpos + q] = max(-bnd, min(bnd, tpos[b, q] / ps))
            out[b, p_tvel + q] = max(-bnd, min(bnd, tvel[b, q] / vs))
        n = nobs[b]
        x = upos[b, 0, 0]
        y = upos[b, 0, 1]
        dist = np.empty(n)
        for j in range(n):
            dx = opos[b, j, 0] - x
            dy = opos[b, j, 1] - y
            dist[j] = math.sqrt(dx * dx + dy * dy) - orad[b, j]
        for i in range(k_obs):
            best = -1
            bd = np.inf
            for j in range(n):
                if dist[j] < bd:
                    bd = dist[j]
                    best = j
            if best >= 0:
                dist[best] = np.inf
                out[b, p_rel + 2 * i] = max(-bnd, min(bnd, (opos[b, best, 0] - x) / ps))
                out[b, p_rel + 2 * i + 1] = max(-bnd, min(bnd, (opos[b, best, 1] - y) / ps))
                out[b, p_rad + i] = min(bnd, orad[b, best] / ps)
                out[b, p_val + i] = 1.0
            else:
                out[b, p_rel + 2 * i] = 0.0
                out[b, p_rel + 2 * i + 1] = 0.0
                out[b, p_rad + i] = 0.0
                out[b, p_val + i] = 0.0
        out[b, p_time] = max(0.0, min(1.0, time[b] / tl))


_observe_serial, _observe_parallel = serial_and_parallel(_observe_batch)


OBSTACLE_TOP_MARGIN = 2.0
"""Intercept's obstacles are drawn up to this far above the camera, m (they are taller
than any flight altitude; a camera looking down sees nothing higher)."""

FLOOR_MARGIN = 20.0
"""The drawn floor reaches at least this far beyond the field on every side, m."""


class InterceptScene:
    """The camera scene of Intercept (:class:`~iarc_gym.envs.task.SceneAdapter`).

    One target of ``params.target_radius`` with its plate at ``params.target_height``, on
    a square floor the size of the field's longer side. The renderer's frame is the
    world's shifted by the field centre (its arena centre); tracks are shifted back.
    Obstacles are drawn as cylinders of their own radii up to :data:`OBSTACLE_TOP_MARGIN`
    above the camera.
    """

    n_slots = 1

    def __init__(self, batch) -> None:
        self.batch = batch
        x0, y0, x1, y1 = (float(v) for v in batch.scenario.field)
        self.centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
        self.size = max(x1 - x0, y1 - y0)
        bp = batch.params
        self.rules = MissionRules().replace(
            n_targets=1,
            success_herded=1,
            target_radius=bp.target_radius,
            target_height=bp.target_height,
            arena_size=self.size,
        )

    def perception_params(self, pp):
        extent = max(pp.scene.floor_extent, 0.5 * self.size + FLOOR_MARGIN)
        return dataclasses.replace(pp, scene=dataclasses.replace(pp.scene, floor_extent=extent))

    def rng_key(self, index: int) -> int:
        return int(self.batch.state.target_key[index])

    def camera_inputs(self, i: int, agent: int) -> dict[str, Any]:
        from ..perception import uav_euler

        s, c = self.batch.state, self.centre
        n = int(s.n_obstacles[i])
        uav = s.uav_pos[i, 0].copy()
        uav[:2] -= c
        v = s.target_vel[i, :2]
        speed = math.hypot(v[0], v[1])
        radius = s.obstacle_radius[i, :n]
        return dict(
            uav_pos=uav,
            euler=uav_euler(self.batch.uav, s.uav_extra[i, 0]),
            uav_vel=s.uav_vel[i, 0],
            target_pos=(s.target_pos[i, :2] - c)[None],
            target_dir=(v / speed if speed > 0 else np.zeros(2))[None],
            target_in_play=np.ones(1, np.bool_),
            obstacle_pos=s.obstacle_pos[i, :n] - c,
            pole_height=np.full(n, max(float(uav[2]), 0.0) + OBSTACLE_TOP_MARGIN),
            obstacle_radius=radius,
            pole_radius=radius,
        )

    def fill_tracks(self, out, layout, tracks, *, params, agent: int) -> None:
        """Overwrite the one-target fields of ``out`` (layout.size,) with tracker slot 0.

        With a confirmed track: ``target_pos`` (x, y, plate height) over ``pos_scale`` m,
        x, y the estimate shifted back to the world frame; ``target_vel`` (vx, vy, 0) over
        ``vel_scale`` m/s, the estimated velocity; both clipped to [-obs_bound, obs_bound];
        ``target_seen``, ``target_age``, ``target_sigma`` as in
        :func:`~iarc_gym.envs.perception.perception_layout`. Without one: position and
        velocity 0, seen 0, age and sigma 1.
        """
        put = layout.put
        if not bool(tracks.confirmed[0]):
            put(out, "target_pos", 0.0)
            put(out, "target_vel", 0.0)
            put(out, "target_seen", 0.0)
            put(out, "target_age", 1.0)
            put(out, "target_sigma", 1.0)
            return
        # in the observation's float32, as the observation holds them
        pos = np.empty(3, out.dtype)
        pos[:2] = tracks.pos[0] + self.centre
        pos[2] = self.batch.params.target_height
        vel = np.zeros(3, out.dtype)
        vel[:2] = tracks.vel[0]
        put(out, "target_pos", pos, clip=True)
        put(out, "target_vel", vel, clip=True)
        put(out, "target_seen", float(tracks.seen[0]))
        put(out, "target_age", min(float(tracks.unseen_s[0]) / params.age_scale_s, 1.0))
        put(out, "target_sigma", min(float(tracks.pos_sigma[0]) / params.sigma_scale_m, 1.0))
