"""The compiled kernels that fill the Mission 7 observations: the goal frame
(:func:`fill_goal_obs`, :func:`~iarc_gym.envs.obs.mission7a_layout`) and the relative
frame (:func:`fill_relative_one`, :func:`~iarc_gym.envs.obs.relative_layout`), each for
one world and, serial and parallel, for every world of a batch. They take the field
offsets and the scales from the layout (:func:`~iarc_gym.envs.obs.mission_scales`,
:func:`~iarc_gym.envs.obs.relative_args`); :mod:`iarc_gym.envs.obs` holds the layouts
and the functions that call these (and re-exports :func:`fill_goal_obs` and
:func:`fill_relative_one`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from ..sim import TargetMode

__all__ = ["fill_goal_obs", "fill_relative_one"]


@njit(cache=True, inline="always")
def _clip(v, b):
    return max(-b, min(b, v))


@njit(cache=True, inline="always")
def fill_goal_obs(
    i,
    k,
    side,
    off,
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
    bound,
):
    """Write UAV k's observation of world i into ``out[i]``, in side's goal-oriented
    frame (:func:`~iarc_gym.envs.obs.mission7a_layout`; its module docstring gives the
    scales); ``off`` holds the offsets of :data:`~iarc_gym.envs.obs.KERNEL_FIELDS` in the
    layout, ``half`` to ``time_limit`` its scales (:func:`~iarc_gym.envs.obs.mission_scales`)."""
    b = bound
    sg = -1.0 if side == 1 else 1.0
    n = tpos.shape[1]
    m = opos.shape[1]
    p_upos, p_uvel, p_pos, p_head, p_play, p_mode, p_rev, p_obs, p_time = (
        off[0],
        off[1],
        off[2],
        off[3],
        off[4],
        off[5],
        off[6],
        off[7],
        off[8],
    )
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


def _fill_batch(
    k,
    side,
    off,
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
    bound,
):
    """Write UAV k's observation of every world into ``out`` (B, size), in side's frame
    (:func:`fill_goal_obs`)."""
    for i in prange(out.shape[0]):
        fill_goal_obs(
            i,
            k,
            side,
            off,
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
            bound,
        )


_fill_serial, _fill_parallel = serial_and_parallel(_fill_batch)


@njit(cache=True, inline="always")
def fill_relative_one(
    i,
    k,
    side,
    off,
    sc,
    out,
    order,
    time,
    tpos,
    tdir,
    tmode,
    trev,
    tnoise,
    tleft,
    in_play,
    opos,
    oheading,
    ostopped,
    pole,
    upos,
    uvel,
):
    """Write UAV k's :func:`~iarc_gym.envs.obs.relative_layout` observation of world i
    into ``out[i]``, in side's goal frame (turned by pi for side 1). ``off``: the offsets
    of :data:`~iarc_gym.envs.obs.RELATIVE_FIELDS`; ``sc``: the scales
    (:func:`~iarc_gym.envs.obs.relative_args`); ``order[i]`` is scratch for the slots'
    target indices (:func:`~iarc_gym.envs.obs.relative_order`: in play nearest first,
    ties by index, then out of play)."""
    (half, arena, ceiling, vxy, vz, time_limit, rev_period, noise_period, rev_duration, b) = (
        sc[0],
        sc[1],
        sc[2],
        sc[3],
        sc[4],
        sc[5],
        sc[6],
        sc[7],
        sc[8],
        sc[9],
    )
    (p_upos, p_uvel, p_time, p_valid, p_rel, p_dist, p_vel, p_head, p_mode, p_rev, p_noise,
     p_turn, p_green, p_orel, p_ovel, p_pole) = (off[0], off[1], off[2], off[3], off[4],
                                                 off[5], off[6], off[7], off[8], off[9],
                                                 off[10], off[11], off[12], off[13],
                                                 off[14], off[15])  # fmt: skip
    sg = -1.0 if side == 1 else 1.0
    n, m = tpos.shape[1], opos.shape[1]
    ux, uy = upos[i, k, 0], upos[i, k, 1]
    # the slots' order: a stable insertion sort on the distance (inf out of play)
    for j in range(n):
        dj = math.hypot(tpos[i, j, 0] - ux, tpos[i, j, 1] - uy) if in_play[i, j] else np.inf
        q = j
        while q > 0:
            o = order[i, q - 1]
            do = math.hypot(tpos[i, o, 0] - ux, tpos[i, o, 1] - uy) if in_play[i, o] else np.inf
            if do <= dj:
                break
            order[i, q] = o
            q -= 1
        order[i, q] = j
    out[i, p_upos] = min(max(sg * ux / half, -b), b)
    out[i, p_upos + 1] = min(max(sg * uy / half, -b), b)
    out[i, p_upos + 2] = min(max(upos[i, k, 2] / ceiling, -b), b)
    out[i, p_uvel] = min(max(sg * uvel[i, k, 0] / vxy, -b), b)
    out[i, p_uvel + 1] = min(max(sg * uvel[i, k, 1] / vxy, -b), b)
    out[i, p_uvel + 2] = min(max(uvel[i, k, 2] / vz, -b), b)
    out[i, p_time] = min(max(1.0 - time[i] / time_limit, 0.0), 1.0)
    for s in range(n):
        j = order[i, s]
        for q in range(4):
            out[i, p_mode + 4 * s + q] = 0.0
        if not in_play[i, j]:
            out[i, p_valid + s] = 0.0
            for q in range(2):
                out[i, p_rel + 2 * s + q] = 0.0
                out[i, p_vel + 2 * s + q] = 0.0
                out[i, p_head + 2 * s + q] = 0.0
            out[i, p_dist + s] = 0.0
            out[i, p_rev + s] = 0.0
            out[i, p_noise + s] = 0.0
            out[i, p_turn + s] = 0.0
            out[i, p_green + s] = 0.0
            continue
        rx, ry = sg * (tpos[i, j, 0] - ux), sg * (tpos[i, j, 1] - uy)
        moving = tmode[i, j] == TargetMode.FORWARD or tmode[i, j] == TargetMode.NOISE
        out[i, p_valid + s] = 1.0
        out[i, p_rel + 2 * s] = min(max(rx / half, -b), b)
        out[i, p_rel + 2 * s + 1] = min(max(ry / half, -b), b)
        out[i, p_dist + s] = min(max(math.hypot(rx, ry) / arena, 0.0), b)
        hx, hy = sg * tdir[i, j, 0], sg * tdir[i, j, 1]
        out[i, p_vel + 2 * s] = hx if moving else 0.0
        out[i, p_vel + 2 * s + 1] = hy if moving else 0.0
        out[i, p_head + 2 * s] = hx
        out[i, p_head + 2 * s + 1] = hy
        out[i, p_mode + 4 * s + tmode[i, j]] = 1.0
        out[i, p_rev + s] = min(max(1.0 - trev[i, j] / rev_period, 0.0), 1.0)
        out[i, p_noise + s] = min(max(1.0 - tnoise[i, j] / noise_period, 0.0), 1.0)
        out[i, p_turn + s] = 0.0 if moving else min(max(tleft[i, j] / rev_duration, 0.0), 1.0)
        out[i, p_green + s] = min(max((half - sg * tpos[i, j, 1]) / arena, 0.0), b)
    for o in range(m):
        out[i, p_orel + 2 * o] = min(max(sg * (opos[i, o, 0] - ux) / half, -b), b)
        out[i, p_orel + 2 * o + 1] = min(max(sg * (opos[i, o, 1] - uy) / half, -b), b)
        stopped = ostopped[i, o]
        out[i, p_ovel + 2 * o] = 0.0 if stopped else sg * math.cos(oheading[i, o])
        out[i, p_ovel + 2 * o + 1] = 0.0 if stopped else sg * math.sin(oheading[i, o])
        out[i, p_pole + o] = min(max(pole[i, o] / ceiling, 0.0), 1.0)


def _relative_batch(
    k,
    side,
    off,
    sc,
    out,
    order,
    time,
    tpos,
    tdir,
    tmode,
    trev,
    tnoise,
    tleft,
    in_play,
    opos,
    oheading,
    ostopped,
    pole,
    upos,
    uvel,
):
    """:func:`fill_relative_one` for every world of ``out`` (B, size)."""
    for i in prange(out.shape[0]):
        fill_relative_one(
            i,
            k,
            side,
            off,
            sc,
            out,
            order,
            time,
            tpos,
            tdir,
            tmode,
            trev,
            tnoise,
            tleft,
            in_play,
            opos,
            oheading,
            ostopped,
            pole,
            upos,
            uvel,
        )


_relative_serial, _relative_parallel = serial_and_parallel(_relative_batch)
