"""The Mission 7 observation: its named layout, the compiled kernel that fills it, and
the perception form of its target fields.

Positions are divided by the arena's half size (so the edge lines are at +/-1), the
UAV's altitude by the ceiling, velocities by the vehicle's top speeds, times by their
periods; each field's ``scale`` turns it back into SI units (``layout.value``). Each UAV
sees the world in its own goal-oriented frame: for side 1 (7b) the frame is turned by
pi, so every side's green line is at y = +1. The kernel takes its field offsets from the
layout.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from ..layout import ObsField, ObsLayout
from ..sim import TargetMode

__all__ = ["OBS_FRAMES", "relative_layout", "relative_order", "fill_relative_obs", "POS_BOUND",
           "mission7a_layout", "opponent_fields", "fill_mission_obs", "fill_perception_targets",
           "KERNEL_FIELDS", "fill_goal_obs"]  # fmt: skip

POS_BOUND = 2.0
"""Bound of normalised positions and velocities (values are clipped to it)."""

KERNEL_FIELDS = ("uav_pos", "uav_vel", "target_pos", "target_heading", "target_in_play",
                 "target_mode", "target_reverse_in", "obstacle_pos", "time_left")  # fmt: skip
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


@njit(cache=True, inline="always")
def _clip(v, b):
    return max(-b, min(b, v))


@njit(cache=True, inline="always")
def fill_goal_obs(i, k, side, off, out, time, tpos, tdir, tmode, trev, in_play, opos, upos,
                  uvel, half, ceiling, vmax_xy, vmax_z, rev_period, time_limit, bound):  # fmt: skip
    """Write UAV k's observation of world i into ``out[i]``, in side's goal-oriented frame
    (:func:`mission7a_layout`; the module docstring gives the scales); ``off`` holds the
    offsets of :data:`KERNEL_FIELDS` in the layout."""
    b = bound
    sg = -1.0 if side == 1 else 1.0
    n = tpos.shape[1]
    m = opos.shape[1]
    p_upos, p_uvel, p_pos, p_head, p_play, p_mode, p_rev, p_obs, p_time = (
        off[0], off[1], off[2], off[3], off[4], off[5], off[6], off[7], off[8])  # fmt: skip
    out[i, p_upos] = _clip(sg * upos[i, k, 0] / half, b)
    out[i, p_upos + 1] = _clip(sg * upos[i, k, 1] / half, b)
    out[i, p_upos + 2] = _clip(upos[i, k, 2] / ceiling, b)
    out[i, p_uvel] = _clip(sg * uvel[i, k, 0] / vmax_xy, b)
    out[i, p_uvel + 1] = _clip(sg * uvel[i, k, 1] / vmax_xy, b)
    out[i, p_uvel + 2] = _clip(uvel[i, k, 2] / vmax_z, b)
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


def _fill_batch(k, side, off, out, time, tpos, tdir, tmode, trev, in_play, opos, upos, uvel,
                half, ceiling, vmax_xy, vmax_z, rev_period, time_limit, bound):  # fmt: skip
    """Write UAV k's observation of every world into ``out`` (B, size), in side's frame
    (:func:`fill_goal_obs`)."""
    for i in prange(out.shape[0]):
        fill_goal_obs(i, k, side, off, out, time, tpos, tdir, tmode, trev, in_play, opos,
                      upos, uvel, half, ceiling, vmax_xy, vmax_z, rev_period, time_limit,
                      bound)  # fmt: skip


_fill_serial, _fill_parallel = serial_and_parallel(_fill_batch)


def fill_mission_obs(out: np.ndarray, offsets: np.ndarray, state, k: int, side: int, rules,
                     uav_model) -> None:  # fmt: skip
    """Fill ``out`` (B, size) float32 with UAV k's observations, seen from ``side``'s
    goal-oriented frame; ``offsets`` = ``layout.offsets(KERNEL_FIELDS)``."""
    kernel = _fill_parallel if out.shape[0] >= 256 else _fill_serial
    kernel(k, side, offsets, out, state.time, state.target_pos, state.target_dir,
           state.target_mode, state.target_reverse_elapsed, state.target_in_play,
           state.obstacle_pos, state.uav_pos, state.uav_vel, rules.half_size, rules.ceiling,
           uav_model.max_speed_xy, uav_model.max_speed_z, rules.reverse_period,
           rules.time_limit, POS_BOUND)  # fmt: skip


def fill_perception_targets(obs: np.ndarray, layout: ObsLayout, tracks, rules, params,
                            side: int = 0) -> None:  # fmt: skip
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
    pos = np.where(ok[:, None], sg * tracks.pos[:n] / rules.half_size, 0.0)
    # slices of a contiguous 1-D array are views: writing them fills obs
    view = {name: layout.slice(obs, name) for name in layout.names}
    b = layout.field("target_pos").high
    view["target_pos"][:] = np.clip(pos, -b, b)
    speed = np.hypot(tracks.vel[:n, 0], tracks.vel[:n, 1])
    moving = ok & (speed >= params.heading_min_speed)
    head = sg * tracks.vel[:n] / np.where(speed > 0, speed, 1.0)[:, None]
    view["target_heading"][:] = np.where(moving[:, None], head, 0.0)
    view["target_in_play"][:] = ok
    view["target_mode"][:] = 0.0
    view["target_reverse_in"][:] = 0.0
    view["target_seen"][:] = ok & tracks.seen[:n]
    view["target_age"][:] = np.where(ok, np.minimum(tracks.unseen_s[:n] / params.age_scale_s, 1), 1)
    sig = np.minimum(tracks.pos_sigma[:n] / params.sigma_scale_m, 1.0)
    view["target_sigma"][:] = np.where(ok, sig, 1.0)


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


def fill_relative_obs(out: np.ndarray, layout: ObsLayout, state, k: int, side: int, rules,
                      uav_model) -> np.ndarray:  # fmt: skip
    """UAV k's :func:`relative_layout` observation of every world into ``out`` (B, size),
    in side's goal frame (turned by pi for side 1)."""
    s, b = state, POS_BOUND
    sg = -1.0 if side == 1 else 1.0
    h, a = rules.half_size, rules.arena_size
    upos = s.uav_pos[:, k]
    play = s.target_in_play
    rel = sg * (s.target_pos - upos[:, None, :2])
    dist = np.hypot(rel[..., 0], rel[..., 1])
    order = relative_order(s, k)

    def tk(x):  # targets in the order, out-of-play slots zeroed
        x = np.take_along_axis(x, order.reshape(order.shape + (1,) * (x.ndim - 2)), axis=1)
        v = np.take_along_axis(play, order, axis=1)
        return np.where(v.reshape(v.shape + (1,) * (x.ndim - 2)), x, 0.0)

    moving = (s.target_mode == TargetMode.FORWARD) | (s.target_mode == TargetMode.NOISE)
    tvel = np.where(moving[..., None], sg * s.target_dir, 0.0)  # in units of target speed
    mode = np.zeros(play.shape + (4,))
    np.put_along_axis(mode, s.target_mode.astype(np.int64)[..., None], 1.0, axis=-1)
    fields = {
        "uav_pos": np.clip(np.concatenate([sg * upos[:, :2] / h, upos[:, 2:] / rules.ceiling],
                                          axis=1), -b, b),
        "uav_vel": np.clip(np.concatenate([sg * s.uav_vel[:, k, :2] / uav_model.max_speed_xy,
                                           s.uav_vel[:, k, 2:] / uav_model.max_speed_z], axis=1),
                           -b, b),
        "time_left": np.clip(1.0 - s.time[:, None] / rules.time_limit, 0.0, 1.0),
        "target_valid": np.take_along_axis(play, order, axis=1).astype(np.float64),
        "target_rel": np.clip(tk(rel / h), -b, b),
        "target_dist": np.clip(tk(dist / a), 0.0, b),
        "target_vel": tk(tvel),
        "target_heading": tk(sg * s.target_dir),
        "target_mode": tk(mode),
        "target_reverse_in": tk(np.clip(1.0 - s.target_reverse_elapsed / rules.reverse_period,
                                        0.0, 1.0)),
        "target_noise_in": tk(np.clip(1.0 - s.target_noise_elapsed / rules.noise_period,
                                      0.0, 1.0)),
        "target_turn_left": tk(np.where(moving, 0.0, np.clip(s.target_maneuver_left
                                        / rules.reverse_duration, 0.0, 1.0))),
        "target_to_green": tk(np.clip((h - sg * s.target_pos[..., 1]) / a, 0.0, b)),
        "obstacle_rel": np.clip(sg * (s.obstacle_pos - upos[:, None, :2]) / h, -b, b),
        "obstacle_vel": np.where(s.obstacle_stopped[..., None], 0.0, sg * np.stack(
            [np.cos(s.obstacle_heading), np.sin(s.obstacle_heading)], axis=-1)),
        "pole_height": np.clip(s.pole_height / rules.ceiling, 0.0, 1.0),
    }  # fmt: skip
    for name, v in fields.items():
        o = layout.offset(name)
        out[:, o : o + layout.field(name).size] = v.reshape(len(out), -1)
    return out
