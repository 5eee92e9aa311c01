"""The skills of the herder as velocity commands (m/s, the observing side's frame).

Each skill maps the UAV's and its target's state to a reference velocity, batched over
worlds: a top touch (fly over the target, match its velocity, descend onto the plate,
climb clear once it spins), a block (land ahead of its path, wait on the floor for its
bumper, lift off once it reverses), a wait (hold a point at cruise height). The approach
is the potential-field law's attractive term with the target's velocity fed forward
(thesis eq. 3.28). :func:`safe` then filters every command: obstacle robots and their
poles (every pole treated as tall: a horizontal clearance at any height), the arena's
edges and the ceiling.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..guidance.safety import barrier_batch

__all__ = [
    "SkillParams",
    "DIRECTION_EPS",
    "approach",
    "touch",
    "block",
    "hold",
    "safe",
    "obstacle_velocity",
]


DIRECTION_EPS = 1e-9
"""A distance below which a direction is the offset over this instead of its unit vector
(a guard against 0 / 0), m."""


@dataclass(frozen=True)
class SkillParams:
    """Gains and margins of the skills (m, m/s, s)."""

    cruise_altitude: float = 1.0
    """Height of the UAV's underside while it travels, above every target, m."""
    approach_gain: float = 2.0
    """Horizontal speed per metre of distance to the aim point, 1/s."""
    approach_speed: float = 4.0
    """Top horizontal speed of an approach, m/s."""
    descend_radius: float = 0.3
    """Horizontal distance to the plate's centre below which a touch descends, m."""
    descend_speed: float = 1.5
    climb_speed: float = 1.5
    altitude_gain: float = 2.5
    """Vertical speed per metre of altitude error, 1/s."""
    clear_altitude: float = 0.45
    """Height the UAV climbs to after a touch, so that the next touch is a new one, m."""
    near_radius: float = 1.0
    """Within this horizontal distance of its target a touch flies at ``clear_altitude``
    above the plate instead of at cruise height, m."""
    lead_time: float = 0.6
    """The aim point leads a moving target by its velocity times this (up to the time to
    get there), s."""
    block_ahead: float = 0.75
    """A block lands this far ahead of the target's centre along its heading, m."""
    block_hold: float = 1.2
    """A UAV on the floor ahead of its target within this of the block's spot waits, m."""
    land_altitude: float = 0.3
    """Below this the UAV counts as landed for a block, m."""
    min_gap: float = 0.35
    """Horizontal gap always kept between the UAV's and an obstacle's surfaces (its pole
    taken as tall), m."""
    watch_distance: float = 5.0
    """Obstacles whose gap is below this are watched by the filter, m."""
    brake_accel: float = 1.5
    """Deceleration the filter plans with, m/s^2 (below the vehicle's bound: it lags)."""
    gap_gain: float = 1.2
    """Closing speed allowed per metre of gap, 1/s (near the obstacle)."""
    repulsion_gain: float = 3.0
    """Speed away per metre inside ``min_gap``, 1/s."""
    lag: float = 0.4
    """Time over which the vehicle keeps its present velocity (the kinematic model's lag),
    s: the filter judges the gap it will have by then."""
    filter_passes: int = 3
    """Passes of the obstacle caps (module docstring of :func:`safe`)."""
    arena_inset: float = 0.7
    """The UAV's centre stays this far inside the arena's edges, m."""
    max_altitude: float = 2.0
    """Highest altitude the UAV commands, m (below the ceiling)."""
    ceiling_descent: float = 0.5
    """Above ``max_altitude`` the UAV descends at least this fast, m/s."""
    ceiling_brake: bool = False
    """Cap the climb speed too, as the speed toward an edge, so that the UAV stops below
    ``max_altitude`` after its lag (for a cruise close to the ceiling)."""


def obstacle_velocity(obst: np.ndarray, speed: float) -> np.ndarray:
    """(..., M, 2) m/s: obstacles at ``obst`` (..., M, 2) drive clockwise on their circle
    about the centre (docs/rules.md, "Obstacle circle"), tangentially at ``speed``."""
    r = np.linalg.norm(obst, axis=-1, keepdims=True)
    tangent = np.stack([obst[..., 1], -obst[..., 0]], axis=-1) / np.maximum(r, DIRECTION_EPS)
    return speed * tangent


def approach(uav: np.ndarray, aim: np.ndarray, aim_vel: np.ndarray, p: SkillParams) -> np.ndarray:
    """(n, 2) horizontal velocity toward ``aim`` (n, 2) moving at ``aim_vel`` (n, 2)."""
    rel = aim - uav[:, :2]
    d = np.linalg.norm(rel, axis=1, keepdims=True)
    speed = np.minimum(p.approach_gain * d, p.approach_speed)
    return rel / np.maximum(d, DIRECTION_EPS) * speed + aim_vel


def _altitude(uav: np.ndarray, z: np.ndarray, p: SkillParams) -> np.ndarray:
    return np.clip(p.altitude_gain * (z - uav[:, 2]), -p.descend_speed, p.climb_speed)


def touch(uav, t_pos, t_vel, spinning, *, plate_height, p: SkillParams) -> np.ndarray:
    """(n, 3) the top-touch command: aim ahead of the target, descend onto its plate when
    over it and it drives, climb to ``clear_altitude`` above the plate while it spins."""
    d = np.linalg.norm(t_pos - uav[:, :2], axis=1)
    lead = np.minimum(p.lead_time, d / p.approach_speed)[:, None]
    v = np.zeros((len(uav), 3))
    v[:, :2] = approach(uav, t_pos + t_vel * lead, t_vel, p)
    over = (d < p.descend_radius) & ~spinning
    near = d < p.near_radius
    z = np.where(spinning | near, plate_height + p.clear_altitude, p.cruise_altitude)
    v[:, 2] = np.where(over, -p.descend_speed, _altitude(uav, z, p))
    return v


def block(uav, t_pos, t_head, spot, *, reversing, p: SkillParams) -> np.ndarray:
    """(n, 3) the block command: over ``spot`` (n, 2) on the target's path (heading
    ``t_head``), down to the floor, and still there (the target comes to it: its bumper
    starts a reversal); up again once the target reverses."""
    d = np.linalg.norm(spot - uav[:, :2], axis=1)
    ahead = ((uav[:, :2] - t_pos) * t_head).sum(axis=1) > 0.0
    landed = uav[:, 2] < p.land_altitude
    v = np.zeros((len(uav), 3))
    v[:, :2] = approach(uav, spot, np.zeros_like(spot), p)
    v[:, 2] = _altitude(uav, np.full(len(uav), p.cruise_altitude), p)
    wait = ~reversing & ((d < p.descend_radius) | (landed & ahead & (d < p.block_hold)))
    v[wait, :2] = 0.0
    v[wait, 2] = -p.descend_speed
    return v


def hold(uav, point, p: SkillParams) -> np.ndarray:
    """(n, 3) hold ``point`` (n, 2) at cruise height."""
    v = np.zeros((len(uav), 3))
    v[:, :2] = approach(uav, point, np.zeros_like(point), p)
    v[:, 2] = _altitude(uav, np.full(len(uav), p.cruise_altitude), p)
    return v


def safe(
    v, uav, obstacles, obstacle_vel, *, reach, half, p: SkillParams, uav_vel=None
) -> np.ndarray:
    """``v`` (n, 3) filtered. Obstacles (n, M, 2), moving at ``obstacle_vel`` (n, M, 2):
    the speed closing on each is capped at what can still be braked, at ``brake_accel``,
    before the gap between the surfaces (``reach``, a number or (M,): the sum of the
    radii) shrinks to ``min_gap``; inside that gap the UAV is pushed out. The gap is the
    one expected after ``lag`` s at the UAV's present velocity ``uav_vel`` (n, 3), which
    the vehicle keeps for a while whatever it is told. The caps are applied
    ``filter_passes`` times over all obstacles, so that a push away from one does not
    drive the UAV into another (the braking barrier of
    :func:`iarc_gym.guidance.safety.barrier_one`, with the obstacles moving and each
    watched by its gap after the lag). The arena: the same cap on the speed toward each edge,
    with the gap to ``half - arena_inset``. The ceiling: no climb above ``max_altitude``
    (and, with ``ceiling_brake``, the climb speed capped like the speed toward an edge;
    above it, a descent of at least ``ceiling_descent``)."""
    v = v.copy()
    n, m = obstacles.shape[:2]
    vh = np.ascontiguousarray(v[:, :2])
    lag, rdot = (0.0, np.zeros((n, 2))) if uav_vel is None else (p.lag, uav_vel[:, :2])
    barrier_batch(
        vh,
        np.ascontiguousarray(uav[:, :2], np.float64),
        np.ascontiguousarray(rdot, np.float64),
        np.ascontiguousarray(obstacles, np.float64),
        np.ascontiguousarray(np.broadcast_to(obstacle_vel, (n, m, 2)), np.float64),
        np.ascontiguousarray(np.broadcast_to(np.asarray(reach, np.float64), (n, m))),
        np.ones((n, m), np.bool_),
        p.min_gap,
        lag,
        p.brake_accel,
        p.gap_gain,
        p.repulsion_gain,
        p.watch_distance,
        int(p.filter_passes),
        DIRECTION_EPS,
        True,
    )
    v[:, :2] = vh
    lim = half - p.arena_inset
    for c in range(2):
        for sgn in (1.0, -1.0):  # the edge at sgn * half: outward speed capped like a gap
            g = lim - sgn * uav[:, c]
            allowed = np.where(
                g > 0,
                np.minimum(np.sqrt(2.0 * p.brake_accel * np.maximum(g, 0)), p.gap_gain * g),
                p.repulsion_gain * g,
            )
            v[:, c] = sgn * np.minimum(sgn * v[:, c], allowed)
    if p.ceiling_brake and uav_vel is not None:
        g = p.max_altitude - uav[:, 2] - p.lag * np.maximum(uav_vel[:, 2], 0.0)
        up = np.where(
            g > 0,
            np.minimum(np.sqrt(2.0 * p.brake_accel * np.maximum(g, 0.0)), p.gap_gain * g),
            p.repulsion_gain * g,
        )
        v[:, 2] = np.minimum(v[:, 2], up)
    v[:, 2] = np.where(uav[:, 2] > p.max_altitude, np.minimum(v[:, 2], -p.ceiling_descent), v[:, 2])
    return v
