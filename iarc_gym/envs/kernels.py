"""The fused step of Mission 7 (Mission7a-v0, and each side of Mission 7b): one compiled
call per env step moves the UAVs, steps the world, and writes the rewards, the
observation and the info of every world.

Each part is a per-world function (world ``b`` of the batch) called under ``prange``
over worlds, so one source serves a batch of one and a batch of thousands
(:func:`~iarc_gym._jit.serial_and_parallel`), bit for bit:

1. the vehicle model (:mod:`iarc_gym.vehicle`: the kinematic lag or the X8 plant and
   controller) in the worlds of the ``active`` mask; a UAV that has left a match that
   goes on (7b, ``max_faults`` faults) is held where it is, at rest;
2. the world (:func:`iarc_gym.sim.world.step_world`), where the run has not ended;
3. the rewards of every side (docs/rewards.md): the score change over 1000 and the
   shaping terms ``fault``, ``forfeit``, ``progress`` and ``proximity`` (potential-based,
   :func:`potential`) and ``touch``;
4. UAV 0's goal-frame observation (:func:`~iarc_gym.envs.obs_kernels.fill_goal_obs`) into the
   buffer a face has bound (``obs_k`` = 0; -1: none);
5. the info of every UAV (:func:`fill_info`).

The numbers come from the rules' kernel record and the task's record
(:func:`~iarc_gym.envs.step_records.task_params`), never from literals here. A world
outside ``active`` is left as it is, its shaping is 0, and its observation and info are
written again unchanged.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.experimental import structref

from .._jit import serial_and_parallel
from ..sim.world import step_world
from ..vehicle.kinematic import _step_one as kinematic_step_one
from ..vehicle.x8 import _VELOCITY as X8_VELOCITY
from ..vehicle.x8 import _advance_one as x8_advance_one
from .obs_kernels import fill_goal_obs
from .step_records import (
    INFO_FLOAT,
    INFO_INT,
    VEHICLE_KINEMATIC,
    VEHICLE_OTHER,
    VEHICLE_X8,
    task_params,
    vehicle_params,
)

__all__ = [
    "VEHICLE_OTHER",
    "VEHICLE_KINEMATIC",
    "VEHICLE_X8",
    "INFO_FLOAT",
    "INFO_INT",
    "task_params",
    "vehicle_params",
    "potential",
    "fill_info",
    "fused_step",
    "after_reset",
    "potentials",
    "StepArgs",
    "new_step_args",
]


@njit(cache=True, inline="always")
def _numpy_sum_y(b, tpos):
    """sum_j tpos[b, j, 1] in numpy's order (pairwise: eight partial sums, then the rest;
    n <= 128), so that the potential equals ``target_pos[:, :, 1].mean(axis=1)``'s."""
    n = tpos.shape[1]
    if n < 8:
        s = 0.0
        for j in range(n):
            s += tpos[b, j, 1]
        return s
    r0, r1, r2, r3 = tpos[b, 0, 1], tpos[b, 1, 1], tpos[b, 2, 1], tpos[b, 3, 1]
    r4, r5, r6, r7 = tpos[b, 4, 1], tpos[b, 5, 1], tpos[b, 6, 1], tpos[b, 7, 1]
    j = 8
    while j < n - n % 8:
        r0 += tpos[b, j, 1]
        r1 += tpos[b, j + 1, 1]
        r2 += tpos[b, j + 2, 1]
        r3 += tpos[b, j + 3, 1]
        r4 += tpos[b, j + 4, 1]
        r5 += tpos[b, j + 5, 1]
        r6 += tpos[b, j + 6, 1]
        r7 += tpos[b, j + 7, 1]
        j += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while j < n:
        s += tpos[b, j, 1]
        j += 1
    return s


@njit(cache=True, inline="always")
def potential(b, side, tpos, upos, in_play, terminated, faults, tp):
    """phi of side ``side`` in world b (docs/rewards.md, potential-based terms):
    ``w_progress`` x the mean target y (toward the side's green line) over the half
    size, less ``w_proximity`` x UAV side's distance to the nearest target in play over
    the arena size (0 with none in play); 0 once the run has terminated or that side's
    UAV has ``max_faults`` faults (its run has ended: in 7b it leaves the match)."""
    if terminated[b] or (side < faults.shape[1] and faults[b, side] >= tp.max_faults):
        return 0.0
    y = _numpy_sum_y(b, tpos) / tpos.shape[1] / tp.half_size
    phi = tp.w_progress * (y if side == 0 else -y)
    if tp.w_proximity != 0.0 and side < upos.shape[1]:
        d = np.inf
        for j in range(tpos.shape[1]):
            if in_play[b, j]:
                dj = math.hypot(tpos[b, j, 0] - upos[b, side, 0], tpos[b, j, 1] - upos[b, side, 1])
                if dj < d:
                    d = dj
        phi -= tp.w_proximity * (d if np.isfinite(d) else 0.0) / tp.arena_size
    return phi


@njit(cache=True, inline="always")
def _rewards(
    b,
    active,
    tpos,
    upos,
    in_play,
    faults,
    touches,
    score,
    terminated,
    prev_score,
    prev_faults,
    prev_touches,
    phi_prev,
    reward_score,
    reward_shaping,
    reward,
    tp,
):
    """World b's rewards of every UAV (docs/rewards.md): ``reward_score`` (the score
    change x score_scale), ``reward_shaping`` (the terms in use, in their order; 0 where
    the world was not active) and their sum ``reward``; then the previous-step values."""
    k_uavs = upos.shape[1]
    for k in range(k_uavs):
        reward_score[b, k] = (score[b, k] - prev_score[b, k]) * tp.score_scale
    for s in range(score.shape[1]):
        prev_score[b, s] = score[b, s]
    if tp.shaping == 0.0:
        return
    left = 0.0
    if tp.w_forfeit != 0.0:
        count = 0
        for j in range(tpos.shape[1]):
            if in_play[b, j]:
                count += 1
        left = count * tp.forfeit_points
    for s in range(phi_prev.shape[1]):
        if tp.potential != 0.0:
            phi = potential(b, s, tpos, upos, in_play, terminated, faults, tp)
        else:
            phi = 0.0
        if s < k_uavs:
            new_faults = faults[b, s] - prev_faults[b, s]
            sh = 0.0
            if tp.w_fault != 0.0:
                sh -= tp.w_fault * new_faults
            if tp.w_forfeit != 0.0:  # the fault that ended this UAV's run
                ended = new_faults > 0 and (terminated[b] or faults[b, s] >= tp.max_faults)
                sh -= tp.w_forfeit * (left if ended else 0.0)
            if tp.potential != 0.0:
                sh += tp.gamma * phi - phi_prev[b, s]
            if tp.w_touch != 0.0:
                sh += tp.w_touch * (touches[b, s] - prev_touches[b, s])
            if not active:
                sh = 0.0
            reward_shaping[b, s] = sh
            reward[b, s] = reward_score[b, s] + sh
            prev_faults[b, s] = faults[b, s]
            prev_touches[b, s] = touches[b, s]
        if tp.potential != 0.0 and active:
            phi_prev[b, s] = phi


@njit(cache=True, inline="always")
def fill_info(
    b,
    k,
    herded,
    lost,
    faults,
    touches,
    blocks,
    score,
    time,
    reward_score,
    reward_shaping,
    info_f,
    info_i,
    tp,
):
    """UAV k's info of world b into the info buffers (:data:`INFO_FLOAT`,
    :data:`INFO_INT`; Mission7a-v0's Info)."""
    info_f[k, b, 0] = score[b, k]
    info_f[k, b, 1] = time[b]
    info_f[k, b, 2] = reward_score[b, k]
    info_f[k, b, 3] = reward_shaping[b, k]
    info_i[k, b, 0] = herded[b, k]
    info_i[k, b, 1] = lost[b, k]
    info_i[k, b, 2] = faults[b, k]
    info_i[k, b, 3] = touches[b, k]
    info_i[k, b, 4] = blocks[b, k]
    info_i[k, b, 5] = 1 if herded[b, k] >= tp.success_herded else 0


@njit(cache=True, inline="always")
def _observe_and_info(
    b,
    time,
    tpos,
    tdir,
    tmode,
    trev,
    in_play,
    opos,
    upos,
    uvel,
    herded,
    lost,
    faults,
    touches,
    blocks,
    score,
    reward_score,
    reward_shaping,
    info_f,
    info_i,
    tp,
    obs_k,
    off,
    obs,
):
    """World b's bound observation (UAV obs_k's, its own frame; none when obs_k < 0) and
    the info of every UAV."""
    if obs_k >= 0:
        fill_goal_obs(
            b,
            obs_k,
            obs_k,
            off,
            obs,
            time,
            tpos,
            tdir,
            tmode,
            trev,
            in_play,
            opos,
            upos,
            uvel,
            tp.obs_half,
            tp.obs_ceiling,
            tp.obs_vmax_xy,
            tp.obs_vmax_z,
            tp.obs_reverse_period,
            tp.obs_time_limit,
            tp.obs_bound,
        )
    for k in range(upos.shape[1]):
        fill_info(
            b,
            k,
            herded,
            lost,
            faults,
            touches,
            blocks,
            score,
            time,
            reward_score,
            reward_shaping,
            info_f,
            info_i,
            tp,
        )


@njit(cache=True, inline="always")
def _hold(b, k, uav_vel):
    """UAV k of world b has left a match that goes on (7b: docs/rules.md, "UAV faults"):
    it stays where it is, at rest."""
    for c in range(3):
        uav_vel[b, k, c] = 0.0


@structref.register
class StepArgsType(types.StructRef):
    """The numba type of :class:`StepArgs`."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(t)) for name, t in fields)


class StepArgs(structref.StructRefProxy):
    """Everything the fused step reads but ``active``, held once per task: passing one
    object costs a fraction of a microsecond, where the 50 arrays it holds would cost
    about 4 us per call to hand over one by one (:func:`new_step_args`)."""


_STEP_ARGS = (
    "a_veh",
    "a_x8rec",
    "a_dt",
    "a_uav_radius",
    "a_params",
    "a_world",
    "a_extra",
    "a_task",
    "a_tp",
    "a_obs_k",
    "a_off",
    "a_obs",
)
structref.define_proxy(StepArgs, StepArgsType, list(_STEP_ARGS))


@njit(cache=True)
def new_step_args(veh, x8rec, dt, uav_radius, params, st, extra, tk, tp, obs_k, off, obs):
    """A :class:`StepArgs` of the arguments of :func:`_fused_batch` (built compiled and
    cached, so that no constructor is compiled in each process)."""
    return StepArgs(veh, x8rec, dt, uav_radius, params, st, extra, tk, tp, obs_k, off, obs)


def _fused_batch(args, active):
    """One env step of every world (module docstring). ``args`` (:class:`StepArgs`):
    ``veh`` and ``x8rec`` from :func:`vehicle_params`, ``params`` the rules' kernel
    record, ``world`` the packed world state (``World.packed``), ``extra`` its
    ``uav_extra``, ``task`` the task's arrays (commands, previous values, rewards, info
    buffers), ``tp`` :func:`task_params`, the bound observation (``obs_k``, field offsets,
    buffer)."""
    veh, x8rec, dt, uav_radius = args.a_veh, args.a_x8rec, args.a_dt, args.a_uav_radius
    params, st, extra, tk, tp = args.a_params, args.a_world, args.a_extra, args.a_task, args.a_tp
    obs_k, off, obs = args.a_obs_k, args.a_off, args.a_obs
    (time, rng_key, target_pos, target_heading, target_dir, target_mode,
     target_maneuver_left, target_turn_rate, target_noise_elapsed, target_reverse_elapsed,
     target_noise_count, target_in_play, target_exit_edge, target_exit_time, obstacle_pos,
     obstacle_heading, obstacle_stopped, pole_height, uav_pos, uav_vel, uav_floor,
     uav_touch_latch, uav_obstacle_latch, uav_ceiling_latch, uav_uav_latch, uav_outside_time,
     uav_faults, uav_fault_flags, uav_touches, uav_blocks, edge_exits, herded, lost, score,
     terminated, truncated) = st  # fmt: skip
    (cmd, prev_score, prev_faults, prev_touches, phi_prev, reward_score, reward_shaping, reward,
     info_f, info_i) = tk  # fmt: skip
    kind, decay, dv_xy, dv_z, n_sub, h, x8_decay = veh
    for b in prange(time.shape[0]):
        p = tp[0]  # (records are read inside the loop: numba's parallel lowering wants it)
        act = active[b]
        if act:
            running = not terminated[b] and not truncated[b]
            if kind == 0:
                for k in range(uav_pos.shape[1]):
                    if running and uav_faults[b, k] >= p.max_faults:
                        _hold(b, k, uav_vel)
                    else:
                        kinematic_step_one(
                            b, k, uav_pos, uav_vel, cmd, uav_floor, dt, decay, dv_xy, dv_z
                        )
            elif kind == 1:
                P = x8rec[0]
                for k in range(uav_pos.shape[1]):
                    if running and uav_faults[b, k] >= p.max_faults:
                        _hold(b, k, uav_vel)
                    else:
                        x8_advance_one(
                            b,
                            k,
                            uav_pos,
                            uav_vel,
                            extra,
                            cmd,
                            X8_VELOCITY,
                            uav_floor,
                            P,
                            n_sub,
                            h,
                            x8_decay,
                        )
            if not terminated[b] and not truncated[b]:
                step_world(b, dt, uav_radius, params[0], st)
        _rewards(
            b,
            act,
            target_pos,
            uav_pos,
            target_in_play,
            uav_faults,
            uav_touches,
            score,
            terminated,
            prev_score,
            prev_faults,
            prev_touches,
            phi_prev,
            reward_score,
            reward_shaping,
            reward,
            p,
        )
        _observe_and_info(
            b,
            time,
            target_pos,
            target_dir,
            target_mode,
            target_reverse_elapsed,
            target_in_play,
            obstacle_pos,
            uav_pos,
            uav_vel,
            herded,
            lost,
            uav_faults,
            uav_touches,
            uav_blocks,
            score,
            reward_score,
            reward_shaping,
            info_f,
            info_i,
            p,
            obs_k,
            off,
            obs,
        )


_fused_serial, _fused_parallel = serial_and_parallel(_fused_batch)


def fused_step(parallel: bool):
    """The fused step kernel, serial or with a thread per core (same results)."""
    return _fused_parallel if parallel else _fused_serial


@njit(cache=True)
def after_reset(mask, st, tk, tp, obs_k, off, obs):
    """For the worlds in ``mask``, just reset: the previous-step values (score, faults,
    touches, phi) from the new state, rewards 0, and the bound observation and the info
    written (what :meth:`Mission7Batch.reset` does after the world's reset)."""
    (time, rng_key, target_pos, target_heading, target_dir, target_mode,
     target_maneuver_left, target_turn_rate, target_noise_elapsed, target_reverse_elapsed,
     target_noise_count, target_in_play, target_exit_edge, target_exit_time, obstacle_pos,
     obstacle_heading, obstacle_stopped, pole_height, uav_pos, uav_vel, uav_floor,
     uav_touch_latch, uav_obstacle_latch, uav_ceiling_latch, uav_uav_latch, uav_outside_time,
     uav_faults, uav_fault_flags, uav_touches, uav_blocks, edge_exits, herded, lost, score,
     terminated, truncated) = st  # fmt: skip
    (cmd, prev_score, prev_faults, prev_touches, phi_prev, reward_score, reward_shaping, reward,
     info_f, info_i) = tk  # fmt: skip
    p = tp[0]
    for b in range(time.shape[0]):
        if not mask[b]:
            continue
        for s in range(score.shape[1]):
            prev_score[b, s] = score[b, s]
            phi_prev[b, s] = potential(
                b, s, target_pos, uav_pos, target_in_play, terminated, uav_faults, p
            )
        for k in range(uav_pos.shape[1]):
            prev_faults[b, k] = uav_faults[b, k]
            prev_touches[b, k] = uav_touches[b, k]
            reward_score[b, k] = 0.0
            reward_shaping[b, k] = 0.0
        _observe_and_info(
            b,
            time,
            target_pos,
            target_dir,
            target_mode,
            target_reverse_elapsed,
            target_in_play,
            obstacle_pos,
            uav_pos,
            uav_vel,
            herded,
            lost,
            uav_faults,
            uav_touches,
            uav_blocks,
            score,
            reward_score,
            reward_shaping,
            info_f,
            info_i,
            p,
            obs_k,
            off,
            obs,
        )


@njit(cache=True)
def potentials(target_pos, uav_pos, target_in_play, terminated, faults, tp, out):
    """:func:`potential` of every world and side into ``out`` (B, S)."""
    p = tp[0]
    for b in range(out.shape[0]):
        for s in range(out.shape[1]):
            out[b, s] = potential(b, s, target_pos, uav_pos, target_in_play, terminated, faults, p)
    return out
