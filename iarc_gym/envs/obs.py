"""The Mission 7 observation: its named layout, the compiled kernel that fills it, and
the perception form of its target fields.

Positions are divided by the arena's half size (so the edge lines are at +/-1), the
UAV's altitude by the ceiling, velocities by the vehicle's top speeds, times by their
periods; each field's ``scale`` turns it back into SI units (``layout.value``). Each UAV
sees the world in its own goal-oriented frame: for side 1 (7b) the frame is turned by
pi, so every side's green line is at y = +1. The compiled kernels that fill them
(:mod:`iarc_gym.envs.obs_kernels`) take their field offsets and scales from the layout
(:func:`mission_scales`, :func:`relative_args`).
"""

from __future__ import annotations

import numpy as np

from ..layout import ObsField, ObsLayout
from .obs_kernels import (
    _fill_parallel,
    _fill_serial,
    _relative_parallel,
    _relative_serial,
    fill_goal_obs,
    fill_relative_one,
)

__all__ = [
    "OBS_FRAMES",
    "relative_layout",
    "relative_order",
    "fill_relative_obs",
    "POS_BOUND",
    "mission7a_layout",
    "opponent_fields",
    "fill_mission_obs",
    "fill_perception_targets",
    "KERNEL_FIELDS",
    "fill_goal_obs",
    "RELATIVE_FIELDS",
    "fill_relative_one",
    "relative_args",
    "mission_scales",
]

POS_BOUND = 2.0
"""Bound of normalised positions and velocities (values are clipped to it)."""

KERNEL_FIELDS = (
    "uav_pos",
    "uav_vel",
    "target_pos",
    "target_heading",
    "target_in_play",
    "target_mode",
    "target_reverse_in",
    "obstacle_pos",
    "time_left",
)
"""The fields :func:`fill_mission_obs` writes, in the order of its offsets array."""


def uav_fields(rules, uav_model) -> list[ObsField]:
    """The UAV's own ``uav_pos`` and ``uav_vel`` fields, first in every Mission 7 layout."""
    b, h, c = POS_BOUND, rules.half_size, rules.ceiling
    vxy, vz = uav_model.max_speed_xy, uav_model.max_speed_z
    return [
        ObsField("uav_pos", (3,), -b, b,
                 "UAV x, y over the half size, altitude over the ceiling", (h, h, c)),
        ObsField("uav_vel", (3,), -b, b,
                 "UAV vx, vy over the top horizontal speed, vz over the top climb rate",
                 (vxy, vxy, vz)),
    ]  # fmt: skip


def mission7a_layout(rules, uav_model) -> ObsLayout:
    """The Mission7a-v0 observation layout (one UAV) for ``rules`` and a vehicle model."""
    b, n, m = POS_BOUND, rules.n_targets, rules.n_obstacles
    h = rules.half_size
    return ObsLayout(
        [
            *uav_fields(rules, uav_model),
            ObsField("target_pos", (n, 2), -b, b, "target x, y over the half size", h),
            ObsField("target_heading", (n, 2), -1.0, 1.0, "cos and sin of the heading"),
            ObsField("target_in_play", (n,), 0.0, 1.0, "1 while in the arena"),
            ObsField("target_mode", (n, 4), 0.0, 1.0,
                     "one-hot TargetMode: FORWARD, NOISE, REVERSE, TOUCH"),
            ObsField("target_reverse_in", (n,), 0.0, 1.0,
                     "time to the next timed reversal over reverse_period", rules.reverse_period),
            ObsField("obstacle_pos", (m, 2), -b, b, "obstacle x, y over the half size", h),
            ObsField("time_left", (1,), 0.0, 1.0, "time left over time_limit", rules.time_limit),
        ]
    )  # fmt: skip


def opponent_fields(rules, uav_model) -> list[ObsField]:
    """The two fields Mission 7b appends: the opponent UAV's position and velocity."""
    b, h, c = POS_BOUND, rules.half_size, rules.ceiling
    vxy, vz = uav_model.max_speed_xy, uav_model.max_speed_z
    return [
        ObsField("opponent_pos", (3,), -b, b,
                 "opponent x, y over the half size, altitude over the ceiling", (h, h, c)),
        ObsField("opponent_vel", (3,), -b, b,
                 "opponent vx, vy over the top speed, vz over the top climb rate", (vxy, vxy, vz)),
    ]  # fmt: skip


def mission_scales(layout: ObsLayout) -> tuple[float, ...]:
    """The numbers :func:`fill_goal_obs` divides by, from the fields of ``layout``
    (:func:`mission7a_layout`): the half size and the ceiling (m), the top horizontal
    speed and climb rate (m/s), the reversal period and the time limit (s), then the bound
    of its normalised values."""
    f = layout.field
    pos, vel = np.ravel(f("uav_pos").scale), np.ravel(f("uav_vel").scale)
    return (
        float(pos[0]),
        float(pos[2]),
        float(vel[0]),
        float(vel[2]),
        float(f("target_reverse_in").scale),
        float(f("time_left").scale),
        float(f("uav_pos").high),
    )


def fill_mission_obs(
    out: np.ndarray, offsets: np.ndarray, state, *, k: int, side: int, scales: tuple
) -> None:
    """Fill ``out`` (B, size) float32 with UAV k's observations, seen from ``side``'s
    goal-oriented frame; ``offsets`` = ``layout.offsets(KERNEL_FIELDS)``, ``scales`` =
    :func:`mission_scales` of the layout."""
    kernel = _fill_parallel if out.shape[0] >= 256 else _fill_serial
    kernel(
        k,
        side,
        offsets,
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
        *scales,
    )


def fill_perception_targets(
    obs: np.ndarray, layout: ObsLayout, tracks, *, rules, params, side: int = 0
) -> None:
    """Overwrite the target fields of one flat observation ``obs`` (layout.size,) with the
    confirmed tracks, in side's goal-oriented frame (turned by pi for side 1), in place.

    Slot j is the tracker's slot j (a track keeps its slot while it lives). Per slot:
    ``target_pos`` the estimate over the half size, ``target_heading`` the unit direction
    of the estimated velocity (0 below ``params.heading_min_speed``), ``target_in_play``
    1, ``target_mode`` and ``target_reverse_in`` 0 (a camera does not see them), and
    ``target_seen``, ``target_age``, ``target_sigma`` (see
    :func:`~iarc_gym.envs.perception.perception_layout`). Empty slots are 0, with age and
    sigma 1.
    """
    if obs.ndim != 1 or obs.shape[0] != layout.size or not obs.flags.c_contiguous:
        raise ValueError(f"obs must be a contiguous ({layout.size},) array, got {obs.shape}")
    n = rules.n_targets
    sg = -1.0 if side == 1 else 1.0
    ok = tracks.confirmed[:n]
    put = layout.put
    put(obs, "target_pos", np.where(ok[:, None], sg * tracks.pos[:n], 0.0), clip=True)
    speed = np.hypot(tracks.vel[:n, 0], tracks.vel[:n, 1])
    moving = ok & (speed >= params.heading_min_speed)
    head = sg * tracks.vel[:n] / np.where(speed > 0, speed, 1.0)[:, None]
    put(obs, "target_heading", np.where(moving[:, None], head, 0.0))
    put(obs, "target_in_play", ok)
    put(obs, "target_mode", 0.0)
    put(obs, "target_reverse_in", 0.0)
    put(obs, "target_seen", ok & tracks.seen[:n])
    put(obs, "target_age", np.where(ok, np.minimum(tracks.unseen_s[:n] / params.age_scale_s, 1), 1))
    sig = np.minimum(tracks.pos_sigma[:n] / params.sigma_scale_m, 1.0)
    put(obs, "target_sigma", np.where(ok, sig, 1.0))


OBS_FRAMES = ("goal", "relative")
"""Mission 7 observation frames: ``goal`` (:func:`mission7a_layout`, the arena turned to
the side's green line) and ``relative`` (:func:`relative_layout`, for learners)."""


def relative_layout(rules, uav_model) -> ObsLayout:
    """The learning-friendly Mission 7 layout (``obs_frame="relative"``): everything
    relative to the UAV, in its side's goal frame, targets sorted nearest first (slots
    of targets out of play last, zero-filled with ``target_valid`` 0), with what the
    goal frame leaves out: target velocities, pole heights, the noise timer and the
    progress of a turn in progress."""
    b, n, m = POS_BOUND, rules.n_targets, rules.n_obstacles
    h, c, a = rules.half_size, rules.ceiling, rules.arena_size
    vt, vo = rules.target_speed, rules.obstacle_speed
    return ObsLayout(
        [
            *uav_fields(rules, uav_model),
            ObsField("time_left", (1,), 0.0, 1.0, "time left over time_limit", rules.time_limit),
            ObsField("target_valid", (n,), 0.0, 1.0, "1 for a target in play, 0 for padding"),
            ObsField("target_rel", (n, 2), -b, b, "target minus UAV x, y over the half size", h),
            ObsField("target_dist", (n,), 0.0, b, "horizontal distance over the arena size", a),
            ObsField("target_vel", (n, 2), -b, b, "target velocity over the target speed", vt),
            ObsField("target_heading", (n, 2), -1.0, 1.0, "cos and sin of the heading"),
            ObsField("target_mode", (n, 4), 0.0, 1.0,
                     "one-hot TargetMode: FORWARD, NOISE, REVERSE, TOUCH"),
            ObsField("target_reverse_in", (n,), 0.0, 1.0,
                     "time to the next timed reversal over reverse_period", rules.reverse_period),
            ObsField("target_noise_in", (n,), 0.0, 1.0,
                     "time to the next noise turn over noise_period", rules.noise_period),
            ObsField("target_turn_left", (n,), 0.0, 1.0,
                     "time left of the turn in progress over reverse_duration (0 driving)",
                     rules.reverse_duration),
            ObsField("target_to_green", (n,), 0.0, b,
                     "distance from the target to the green line over the arena size", a),
            ObsField("obstacle_rel", (m, 2), -b, b, "obstacle minus UAV x, y over the half size",
                     h),
            ObsField("obstacle_vel", (m, 2), -b, b, "obstacle velocity over obstacle_speed", vo),
            ObsField("pole_height", (m,), 0.0, 1.0, "pole height over the ceiling", c),
        ]
    )  # fmt: skip


def relative_order(state, k: int) -> np.ndarray:
    """(B, N) the target indices in the order of :func:`relative_layout`'s slots: those in
    play nearest to UAV k first (ties by index), then those out of play."""
    rel = state.target_pos - state.uav_pos[:, k, None, :2]
    dist = np.hypot(rel[..., 0], rel[..., 1])
    return np.argsort(np.where(state.target_in_play, dist, np.inf), axis=1, kind="stable")


RELATIVE_FIELDS = (
    "uav_pos",
    "uav_vel",
    "time_left",
    "target_valid",
    "target_rel",
    "target_dist",
    "target_vel",
    "target_heading",
    "target_mode",
    "target_reverse_in",
    "target_noise_in",
    "target_turn_left",
    "target_to_green",
    "obstacle_rel",
    "obstacle_vel",
    "pole_height",
)
"""The fields of :func:`relative_layout`, in the order of the relative kernel's offsets."""


def _relative_scales(layout: ObsLayout) -> np.ndarray:
    """The scales :func:`fill_relative_one` reads, in its order (m, m/s, s), and the
    bound of its positions, from the fields of ``layout`` (:func:`relative_layout`)."""
    f = layout.field
    vel = np.ravel(f("uav_vel").scale)
    return np.array(
        [
            f("target_rel").scale,  # the half size
            f("target_dist").scale,  # the arena size
            f("pole_height").scale,  # the ceiling
            vel[0],  # the top horizontal speed
            vel[2],  # the top climb rate
            f("time_left").scale,
            f("target_reverse_in").scale,
            f("target_noise_in").scale,
            f("target_turn_left").scale,  # the reversal's duration
            f("target_rel").high,
        ],
        np.float64,
    )


def relative_args(layout: ObsLayout) -> tuple[np.ndarray, np.ndarray]:
    """(offsets of :data:`RELATIVE_FIELDS` in ``layout``, the scales of
    :func:`fill_relative_one`): what :func:`fill_relative_obs` reads of the layout, to
    be computed once per env."""
    return layout.offsets(RELATIVE_FIELDS), _relative_scales(layout)


def fill_relative_obs(
    out: np.ndarray,
    layout: ObsLayout,
    state,
    *,
    k: int,
    side: int,
    args: tuple | None = None,
) -> np.ndarray:
    """UAV k's :func:`relative_layout` observation of every world into ``out`` (B, size)
    float32, in side's goal frame (turned by pi for side 1), compiled
    (:func:`fill_relative_one`); returns ``out``. ``args``: :func:`relative_args` of the
    layout (computed here when None)."""
    s = state
    off, scales = args if args is not None else relative_args(layout)
    order = np.empty(s.target_in_play.shape, np.int64)
    kernel = _relative_parallel if out.shape[0] >= 256 else _relative_serial
    kernel(
        k,
        side,
        off,
        scales,
        out,
        order,
        s.time,
        s.target_pos,
        s.target_dir,
        s.target_mode,
        s.target_reverse_elapsed,
        s.target_noise_elapsed,
        s.target_maneuver_left,
        s.target_in_play,
        s.obstacle_pos,
        s.obstacle_heading,
        s.obstacle_stopped,
        s.pole_height,
        s.uav_pos,
        s.uav_vel,
    )
    return out
