"""The greedy planner compiled: prediction, valuation, the skills, the safety filter and
the choice of target, one world at a time.

:func:`plan_one` is the whole decision of :class:`~iarc_gym.planning.strategies.
GreedyPlanner` for world ``b`` of a batch, read straight from the raw float32
observation rows through the layout's offsets and scales (:func:`layout_args`); the
batched kernel :func:`plan_kernel` calls it under ``prange``, compiled serial and
parallel from one source (:func:`~iarc_gym._jit.serial_and_parallel`), so a batch of
one and a batch of thousands give the same commands bit for bit. The skills
(:func:`touch_one`, :func:`block_one`, :func:`hold_one`) and the filter
(:func:`safe_one`, the braking barrier of :func:`iarc_gym.guidance.safety.barrier_one`
with the arena's and the ceiling's caps) are per-command functions, which
:func:`skills_kernel` also runs for Mission7aMacro-v0's skills.

Every number comes from the record of :func:`plan_record` (the planner's and the skills'
parameters, the rules' kernel record, the UAV's body radius); the numpy planner
(``GreedyPlanner.reference_command``, :mod:`~iarc_gym.planning.predict`,
:mod:`~iarc_gym.planning.skills`) is the readable reference these equal
(``tests/planning/test_kernels.py``). With the camera the memory's beliefs (numpy,
:mod:`~iarc_gym.planning.memory`) come in as arrays instead of the observation's targets.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from ..guidance.safety import allowed_closing, barrier_one
from ..sim import TargetMode
from .predict import noise_drift_rate, noise_spread
from .skills import DIRECTION_EPS

__all__ = [
    "PLAN_FIELDS",
    "layout_args",
    "plan_record",
    "plan_one",
    "plan_kernel",
    "touch_one",
    "block_one",
    "hold_one",
    "safe_one",
    "skills_one",
    "skills_kernel",
]

PLAN_FIELDS = (
    "uav_pos",
    "uav_vel",
    "target_pos",
    "target_heading",
    "target_in_play",
    "target_mode",
    "target_reverse_in",
    "obstacle_pos",
    "time_left",
    "opponent_pos",
    "opponent_vel",
)
"""The observation fields the planner reads, in the order of :func:`layout_args`' offsets
(the last two only in Mission 7b)."""

(_O_UAV, _O_UVEL, _O_TP, _O_TH, _O_PLAY, _O_MODE, _O_REV, _O_OBST, _O_TL, _O_OPP,
 _O_OVEL) = range(len(PLAN_FIELDS))  # fmt: skip
_O_N, _O_M = len(PLAN_FIELDS), len(PLAN_FIELDS) + 1

(_C_COST, _C_NEED, _C_URGENT, _C_KNOWN, _C_MOVING, _C_BLOCK, _C_HX, _C_HY, _C_SX, _C_SY, _C_VX,
 _C_VY, _C_X, _C_Y, _C_MODE, _C_DIST) = range(16)  # fmt: skip
_N_COLS = 16

_NOISE, _REVERSE = int(TargetMode.NOISE), int(TargetMode.REVERSE)


def layout_args(layout) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, scale) of an observation layout for :func:`plan_kernel`: offsets (13,)
    int64, where each of :data:`PLAN_FIELDS` starts (-1: absent), then the number of
    target slots N and of obstacles M; scale (size,) float64, the SI units per unit of
    every value (``layout.value`` is ``obs * scale``)."""
    off = np.array(
        [layout.offset(f) if f in layout else -1 for f in PLAN_FIELDS]
        + [layout.field("target_pos").shape[0], layout.field("obstacle_pos").shape[0]],
        np.int64,
    )
    scale = np.concatenate(
        [np.broadcast_to(np.asarray(f.scale, np.float64), f.shape).ravel() for f in layout.fields]
    )
    return off, np.ascontiguousarray(scale, np.float64)


def plan_record(params, rules, body_radius: float, camera: bool) -> np.ndarray:
    """The numbers of the planner as a one-element numpy record for the kernels: the
    fields of ``params`` (:class:`~iarc_gym.planning.strategies.PlannerParams`, less its
    memory's) and of ``params.skills`` (:class:`~iarc_gym.planning.skills.SkillParams`)
    by their names, the times of a touch, a block and a leg under the rules
    (``touch_time``, ``block_time``, ``leg_time``, s) and the noise's mean drift
    (``noise_drift``, rad/s, :func:`~iarc_gym.planning.predict.noise_drift_rate`) and the
    spread of one noise turn (``noise_sigma``, rad, :func:`~iarc_gym.planning.predict.
    noise_spread` over one ``noise_period``), the
    rules' kernel record (``MissionRules.kernel_params``), the UAV's ``body_radius`` (m),
    ``camera`` (1.0 with the camera) and ``direction_eps``."""
    values = {}
    for src in (params, params.skills):
        for f in fields(src):
            v = getattr(src, f.name)
            if isinstance(v, (bool, int, float)):
                values[f.name] = float(v)
    # the times that follow the rules (spins, none with instant turns) and the noise's drift
    values.update(
        touch_time=params.touch_time(rules),
        block_time=params.block_time(rules),
        leg_time=params.leg_time(rules),
        noise_drift=noise_drift_rate(rules),
        noise_sigma=float(noise_spread(rules, rules.noise_period)),
    )
    rr = rules.kernel_params()
    for k in rr.dtype.names:
        if k in values:
            raise ValueError(f"planner parameter {k!r} has the name of a rule")
        values[k] = float(rr[0][k])
    values.update(
        body_radius=float(body_radius), camera=1.0 if camera else 0.0, direction_eps=DIRECTION_EPS
    )
    rec = np.zeros(1, np.dtype([(k, np.float64) for k in values]))
    for k, v in values.items():
        rec[0][k] = v
    return rec


# ----------------------------------------------------------------------------- prediction


@njit(cache=True, inline="always")
def _off_north(hx, hy):
    """:func:`iarc_gym.planning.predict.off_north` of one heading."""
    return (math.atan2(hy, hx) - 0.5 * math.pi) % (2.0 * math.pi)


@njit(cache=True, inline="always")
def _touches_needed(off, touch_angle, tolerance):
    """:func:`iarc_gym.planning.predict.touches_needed` of one heading (as a float)."""
    if off <= tolerance or 2.0 * math.pi - off <= tolerance:
        return 0.0
    return math.ceil((off - tolerance) / touch_angle)


@njit(cache=True, inline="always")
def _exit_in(px, py, vx, vy, half):
    """:func:`iarc_gym.planning.predict.exit_in` of one target: (time s, edge)."""
    if vx > 0:
        tx = (half - px) / vx
    elif vx < 0:
        tx = (-half - px) / vx
    else:
        tx = np.inf
    if vy > 0:
        ty = (half - py) / vy
    elif vy < 0:
        ty = (-half - py) / vy
    else:
        ty = np.inf
    t = min(tx, ty)
    if ty <= tx:
        edge = 0 if vy > 0 else 1
    else:
        edge = 2 if vx > 0 else 3
    return t, (edge if np.isfinite(t) else -1)


# ----------------------------------------------------------------------------- skills


@njit(cache=True, inline="always")
def _approach(ux, uy, ax, ay, avx, avy, p):
    """:func:`iarc_gym.planning.skills.approach` of one UAV: (vx, vy) m/s."""
    rx = ax - ux
    ry = ay - uy
    d = math.sqrt(rx * rx + ry * ry)
    speed = min(p.approach_gain * d, p.approach_speed)
    m = max(d, p.direction_eps)
    return rx / m * speed + avx, ry / m * speed + avy


@njit(cache=True, inline="always")
def _altitude(uz, z, p):
    return min(max(p.altitude_gain * (z - uz), -p.descend_speed), p.climb_speed)


@njit(cache=True, inline="always")
def touch_one(ux, uy, uz, tx, ty, tvx, tvy, spinning, p):
    """:func:`iarc_gym.planning.skills.touch` of one UAV (the plate at the rules'
    ``target_height``): (vx, vy, vz) m/s."""
    dx = tx - ux
    dy = ty - uy
    d = math.sqrt(dx * dx + dy * dy)
    lead = min(p.lead_time, d / p.approach_speed)
    vx, vy = _approach(ux, uy, tx + tvx * lead, ty + tvy * lead, tvx, tvy, p)
    if d < p.descend_radius and not spinning:
        return vx, vy, -p.descend_speed
    if spinning or d < p.near_radius:
        z = p.target_height + p.clear_altitude
    else:
        z = p.cruise_altitude
    return vx, vy, _altitude(uz, z, p)


@njit(cache=True, inline="always")
def block_one(ux, uy, uz, tx, ty, hx, hy, sx, sy, reversing, p):
    """:func:`iarc_gym.planning.skills.block` of one UAV (the target at (tx, ty) heading
    (hx, hy), the spot (sx, sy)): (vx, vy, vz) m/s."""
    dx = sx - ux
    dy = sy - uy
    d = math.sqrt(dx * dx + dy * dy)
    ahead = (ux - tx) * hx + (uy - ty) * hy > 0.0
    landed = uz < p.land_altitude
    if not reversing and (d < p.descend_radius or (landed and ahead and d < p.block_hold)):
        return 0.0, 0.0, -p.descend_speed
    vx, vy = _approach(ux, uy, sx, sy, 0.0, 0.0, p)
    return vx, vy, _altitude(uz, p.cruise_altitude, p)


@njit(cache=True, inline="always")
def hold_one(ux, uy, uz, px, py, p):
    """:func:`iarc_gym.planning.skills.hold` of one UAV: (vx, vy, vz) m/s."""
    vx, vy = _approach(ux, uy, px, py, 0.0, 0.0, p)
    return vx, vy, _altitude(uz, p.cruise_altitude, p)


@njit(cache=True, inline="always")
def safe_one(v, ux, uy, uz, uvx, uvy, uvz, have_vel, o, o_vel, rad, valid, p):
    """:func:`iarc_gym.planning.skills.safe` of one command ``v`` (3,) m/s, in place: the
    braking barrier on the obstacles ``o`` (M, 2) m moving at ``o_vel`` (M, 2) m/s,
    reaches ``rad`` (M,) m, then the arena's edges (``half_size - arena_inset``) and the
    ceiling; ``have_vel``: whether the UAV's velocity (uvx, uvy, uvz) m/s is known."""
    lag = p.lag if have_vel else 0.0
    barrier_one(
        v,
        ux,
        uy,
        uvx if have_vel else 0.0,
        uvy if have_vel else 0.0,
        o,
        o_vel,
        rad,
        valid,
        p.min_gap,
        lag,
        p.brake_accel,
        p.gap_gain,
        p.repulsion_gain,
        p.watch_distance,
        int(p.filter_passes),
        p.direction_eps,
        True,
    )
    lim = p.half_size - p.arena_inset
    for c in range(2):
        u = ux if c == 0 else uy
        for sgn in (1.0, -1.0):  # the edge at sgn * half: outward speed capped like a gap
            a = allowed_closing(lim - sgn * u, p.brake_accel, p.gap_gain, p.repulsion_gain)
            v[c] = sgn * min(sgn * v[c], a)
    if p.ceiling_brake != 0.0 and have_vel:
        g = p.max_altitude - uz - p.lag * max(uvz, 0.0)
        v[2] = min(v[2], allowed_closing(g, p.brake_accel, p.gap_gain, p.repulsion_gain))
    if uz > p.max_altitude:
        v[2] = min(v[2], -p.ceiling_descent)


# ----------------------------------------------------------------------------- the planner


@njit(cache=True, inline="always")
def _val(obs, scale, b, i):
    """Value i of world b's observation in SI units."""
    return obs[b, i] * scale[i]


@njit(cache=True, inline="always")
def _target(b, j, obs, off, scale, p, bpos, bhead, bknown, bmode, balive, bage):
    """Target j of world b as the planner reads it: (x, y, heading x, y, in play, heading
    known, mode); with the camera the memory's beliefs, else the observation."""
    if p.camera != 0.0:  # the beliefs: tracks and remembered targets
        return (
            bpos[b, j, 0],
            bpos[b, j, 1],
            bhead[b, j, 0],
            bhead[b, j, 1],
            balive[b, j],
            bknown[b, j],
            bmode[b, j],
        )
    play = obs[b, off[_O_PLAY] + j] > 0.5
    o = off[_O_MODE] + 4 * j
    mode = 0
    for k in range(1, 4):  # argmax, the first of equals
        if obs[b, o + k] > obs[b, o + mode]:
            mode = k
    i = off[_O_TP] + 2 * j
    h = off[_O_TH] + 2 * j
    return (
        _val(obs, scale, b, i),
        _val(obs, scale, b, i + 1),
        np.float64(obs[b, h]),
        np.float64(obs[b, h + 1]),
        play,
        play,
        mode,
    )


@njit(cache=True, inline="always")
def _terms(
    b, j, obs, off, scale, p, ux, uy, elapsed, bpos, bhead, bknown, bmode, balive, bage, tab
):
    """What the planner predicts of target j of world b (module docstring of
    :mod:`~iarc_gym.planning.strategies`) into row j of ``tab`` (N, 16), its columns
    (flags as 1.0 / 0.0): the cost before the candidacy, need, urgent, known, moving,
    block, the heading that counts (x, y), the block's spot (x, y), the velocity (x, y),
    the position (x, y), the mode and the distance from the UAV."""
    tx, ty, thx, thy, play, known, mode = _target(
        b, j, obs, off, scale, p, bpos, bhead, bknown, bmode, balive, bage
    )
    if p.camera != 0.0:  # the camera sees no timer: the shared clock
        rev_in = p.reverse_period - elapsed % p.reverse_period
    else:
        rev_in = _val(obs, scale, b, off[_O_REV] + j)
    half, v_t = p.half_size, p.target_speed
    moving = known and mode <= _NOISE
    tvx = v_t * thx if moving else 0.0
    tvy = v_t * thy if moving else 0.0
    dx = tx - ux
    dy = ty - uy
    dist = math.sqrt(dx * dx + dy * dy)
    travel = dist / p.travel_speed
    soon = moving and rev_in < travel + p.reversal_guard
    hx = -thx if soon else thx
    hy = -thy if soon else thy
    # aimed counter-clockwise of north by half the noise's mean drift on the way to the
    # green line (predict.aim_bias), so that the drift carries it through north
    bias = -0.5 * p.noise_drift * min(max((half - ty) / v_t, 0.0), p.leg_time)
    off_n = (_off_north(hx, hy) - bias) % (2.0 * math.pi)
    k_touch = _touches_needed(off_n, p.touch_angle, p.heading_tolerance)
    k_after = _touches_needed(
        (off_n - math.pi) % (2.0 * math.pi), p.touch_angle, p.heading_tolerance
    )
    cost_touch = k_touch * p.touch_time
    cost_block = p.block_time + k_after * p.touch_time
    lead = v_t * rev_in if soon else 0.0
    sx = tx + lead * thx + p.block_ahead * hx
    sy = ty + lead * thy + p.block_ahead * hy
    near = np.inf
    for m in range(off[_O_M]):
        ox = sx - _val(obs, scale, b, off[_O_OBST] + 2 * m)
        oy = sy - _val(obs, scale, b, off[_O_OBST] + 2 * m + 1)
        near = min(near, math.sqrt(ox * ox + oy * oy))
    spot_ok = near > p.block_clearance and max(abs(sx), abs(sy)) < half - p.block_clearance
    use_block = moving and spot_ok and cost_block < cost_touch and p.camera == 0.0
    fix = cost_block if use_block else cost_touch
    t_exit, edge = _exit_in(tx, ty, tvx, tvy, half)
    # crosses the green line before its next reversal (not with the camera: a remembered
    # heading may be stale)
    home = edge == 0 and t_exit < rev_in and p.camera == 0.0
    need = play and moving and k_touch > 0 and not home
    horizon = min(rev_in, p.urgent_horizon)
    urgent = moving and edge > 0 and t_exit < horizon
    # or once its noise has turned it one standard deviation either way (predict.noise_spread)
    spread = p.noise_sigma * math.sqrt(max(horizon, 0.0) / p.noise_period)
    spread = spread * (1.0 if p.camera == 0.0 else 0.0)  # the camera: its heading may be stale
    for sgn in (1.0, -1.0):
        c = math.cos(sgn * spread)
        s = math.sin(sgn * spread)
        t_r, e_r = _exit_in(tx, ty, v_t * (c * thx - s * thy), v_t * (s * thx + c * thy), half)
        urgent = urgent or (moving and e_r > 0 and t_r < horizon)
    left = (p.leg_time if soon else rev_in) - travel - fix
    herd_now = (half - ty) < v_t * max(left, 0.0)
    cost = travel + fix + p.north_weight * (half - ty)
    cost = (
        cost - p.urgent_bonus * (1.0 if urgent else 0.0) - p.herd_bonus * (1.0 if herd_now else 0.0)
    )
    if p.camera != 0.0:  # an old belief may be wrong: the fresh ones first
        cost = cost + p.camera_age_weight * min(bage[b, j], p.camera_age_cap)
    r = tab[j]
    r[_C_COST] = cost
    r[_C_NEED] = 1.0 if need else 0.0
    r[_C_URGENT] = 1.0 if urgent else 0.0
    r[_C_KNOWN] = 1.0 if known else 0.0
    r[_C_MOVING] = 1.0 if moving else 0.0
    r[_C_BLOCK] = 1.0 if use_block else 0.0
    r[_C_HX], r[_C_HY], r[_C_SX], r[_C_SY] = hx, hy, sx, sy
    r[_C_VX], r[_C_VY], r[_C_X], r[_C_Y] = tvx, tvy, tx, ty
    r[_C_MODE] = mode
    r[_C_DIST] = dist


@njit(cache=True)
def plan_one(
    b,
    obs,
    off,
    scale,
    p,
    loop,
    force,
    prev_target,
    prev_tl,
    bpos,
    bhead,
    bknown,
    bmode,
    balive,
    bage,
    cmd,
    cost,
    target,
    blocking,
):
    """World b's decision and command (``GreedyPlanner.command``): ``cost[b]`` (N,) each
    candidate's cost (inf: none), ``target[b]`` (-1: none), ``blocking[b]`` and the
    filtered velocity ``cmd[b]`` (3,) m/s; ``prev_target[b]`` and ``prev_tl[b]`` (the
    target of the last call and the raw ``time_left`` it saw) are updated; ``force[b]``
    a target to work on while it is a candidate (-1: the greedy choice)."""
    n_t, n_o = off[_O_N], off[_O_M]
    ux = _val(obs, scale, b, off[_O_UAV])
    uy = _val(obs, scale, b, off[_O_UAV] + 1)
    uz = _val(obs, scale, b, off[_O_UAV] + 2)
    tl_raw = np.float64(obs[b, off[_O_TL]])
    elapsed = p.time_limit - _val(obs, scale, b, off[_O_TL])
    prev = -1 if tl_raw > prev_tl[b] else prev_target[b]
    prev_tl[b] = tl_raw
    tab = np.empty((n_t, _N_COLS))
    for j in range(n_t):
        _terms(
            b, j, obs, off, scale, p, ux, uy, elapsed, bpos, bhead, bknown, bmode, balive, bage, tab
        )
        known = tab[j, _C_KNOWN] != 0.0
        moving = tab[j, _C_MOVING] != 0.0
        held = j == prev
        if (
            tab[j, _C_NEED] != 0.0
            or (tab[j, _C_URGENT] != 0.0 and known)
            or (held and known and not moving)
        ):
            c = tab[j, _C_COST]
            cost[b, j] = c - p.commit_bonus if held else c
        else:
            cost[b, j] = np.inf
    best = 0
    best_c = np.inf
    f = force[b]
    for j in range(n_t):
        c = cost[b, j]
        if j == f and np.isfinite(c):
            c = -np.inf
        if c < best_c:
            best = j
            best_c = c
    have = best_c < np.inf
    target[b] = best if have else -1
    prev_target[b] = target[b]
    blocking[b] = False
    v = cmd[b]
    if have:
        t = tab[best]
        tx, ty = t[_C_X], t[_C_Y]
        if t[_C_BLOCK] != 0.0:
            blocking[b] = True
            v[0], v[1], v[2] = block_one(
                ux,
                uy,
                uz,
                tx,
                ty,
                t[_C_HX],
                t[_C_HY],
                t[_C_SX],
                t[_C_SY],
                t[_C_MODE] == _REVERSE,
                p,
            )
        else:
            spinning = t[_C_MOVING] == 0.0
            if p.instant_turns != 0.0:  # no spin to see: on the plate means touched
                on_plate = uz <= p.target_height + p.touch_tolerance
                spinning = spinning or (on_plate and t[_C_DIST] < p.target_radius + p.body_radius)
            v[0], v[1], v[2] = touch_one(ux, uy, uz, tx, ty, t[_C_VX], t[_C_VY], spinning, p)
            if p.camera != 0.0 and bage[b, best] > p.camera_stale_s:
                # a target not seen lately: over it at cruise height, to find it again
                v[2] = hold_one(ux, uy, uz, tx, ty, p)[2]
    else:
        px = 0.0
        py = 0.0
        if p.camera != 0.0:  # look at a track of unknown heading, else search the loop
            k = int(elapsed // p.search_dwell) % loop.shape[0]
            px = loop[k, 0] * p.half_size
            py = loop[k, 1] * p.half_size
            du = np.inf
            for j in range(n_t):
                if balive[b, j] and tab[j, _C_KNOWN] == 0.0 and tab[j, _C_DIST] < du:
                    du = tab[j, _C_DIST]
                    px = tab[j, _C_X]
                    py = tab[j, _C_Y]
        else:  # the mean position of the targets in play
            w = 0.0
            for j in range(n_t):
                if obs[b, off[_O_PLAY] + j] > 0.5:
                    px += _val(obs, scale, b, off[_O_TP] + 2 * j)
                    py += _val(obs, scale, b, off[_O_TP] + 2 * j + 1)
                    w += 1.0
            px /= max(w, 1.0)
            py /= max(w, 1.0)
        inner = p.half_size - p.idle_inset
        v[0], v[1], v[2] = hold_one(
            ux, uy, uz, min(max(px, -inner), inner), min(max(py, -inner), inner), p
        )
    # the filter: the obstacles, in Mission 7b the other UAV too
    n_b = n_o + (1 if off[_O_OPP] >= 0 else 0)
    o = np.empty((n_b, 2))
    o_vel = np.empty((n_b, 2))
    rad = np.empty(n_b)
    valid = np.ones(n_b, np.bool_)
    for m in range(n_o):
        ox = _val(obs, scale, b, off[_O_OBST] + 2 * m)
        oy = _val(obs, scale, b, off[_O_OBST] + 2 * m + 1)
        r = max(math.sqrt(ox * ox + oy * oy), p.direction_eps)
        o[m, 0] = ox
        o[m, 1] = oy
        o_vel[m, 0] = p.obstacle_speed * (oy / r)  # clockwise on the circle
        o_vel[m, 1] = p.obstacle_speed * (-ox / r)
        rad[m] = p.obstacle_radius + p.body_radius
    if n_b > n_o:
        o[n_o, 0] = _val(obs, scale, b, off[_O_OPP])
        o[n_o, 1] = _val(obs, scale, b, off[_O_OPP] + 1)
        o_vel[n_o, 0] = _val(obs, scale, b, off[_O_OVEL])
        o_vel[n_o, 1] = _val(obs, scale, b, off[_O_OVEL] + 1)
        rad[n_o] = 2.0 * p.body_radius
    safe_one(
        v,
        ux,
        uy,
        uz,
        _val(obs, scale, b, off[_O_UVEL]),
        _val(obs, scale, b, off[_O_UVEL] + 1),
        _val(obs, scale, b, off[_O_UVEL] + 2),
        True,
        o,
        o_vel,
        rad,
        valid,
        p,
    )


def _plan_batch(
    obs,
    off,
    scale,
    rec,
    loop,
    force,
    prev_target,
    prev_tl,
    bpos,
    bhead,
    bknown,
    bmode,
    balive,
    bage,
    cmd,
    cost,
    target,
    blocking,
):
    """:func:`plan_one` of every world (the arguments of :func:`plan_one`; ``rec`` the
    record of :func:`plan_record`)."""
    for b in prange(obs.shape[0]):
        p = rec[0]  # (records are read inside the loop: numba's parallel lowering wants it;
        # the world's index is cast, so that the serial and the parallel kernel, whose
        # prange index is unsigned, call one compiled per-world function)
        plan_one(
            np.int64(b),
            obs,
            off,
            scale,
            p,
            loop,
            force,
            prev_target,
            prev_tl,
            bpos,
            bhead,
            bknown,
            bmode,
            balive,
            bage,
            cmd,
            cost,
            target,
            blocking,
        )


_plan_serial, _plan_parallel = serial_and_parallel(_plan_batch)


def plan_kernel(parallel: bool):
    """The batched planner, serial or with a thread per core (same results)."""
    return _plan_parallel if parallel else _plan_serial


# ----------------------------------------------------------------------------- macro skills


@njit(cache=True)
def skills_one(
    b,
    kind,
    uav,
    uav_vel,
    t_pos,
    t_vel,
    spinning,
    t_head,
    spot,
    reversing,
    anchor,
    obst,
    obst_vel,
    reach,
    valid,
    p,
    out,
):
    """World b's skill command of :func:`_skills_batch`, into ``out[b]``."""
    ux, uy, uz = uav[b, 0], uav[b, 1], uav[b, 2]
    v = out[b]
    if kind[b] == 0:
        v[0], v[1], v[2] = touch_one(
            ux, uy, uz, t_pos[b, 0], t_pos[b, 1], t_vel[b, 0], t_vel[b, 1], spinning[b], p
        )
    elif kind[b] == 1:
        v[0], v[1], v[2] = block_one(
            ux,
            uy,
            uz,
            t_pos[b, 0],
            t_pos[b, 1],
            t_head[b, 0],
            t_head[b, 1],
            spot[b, 0],
            spot[b, 1],
            reversing[b],
            p,
        )
    else:
        v[0], v[1], v[2] = hold_one(ux, uy, uz, anchor[b, 0], anchor[b, 1], p)
    safe_one(
        v,
        ux,
        uy,
        uz,
        uav_vel[b, 0],
        uav_vel[b, 1],
        uav_vel[b, 2],
        True,
        obst[b],
        obst_vel[b],
        reach,
        valid,
        p,
    )


def _skills_batch(
    kind,
    uav,
    uav_vel,
    t_pos,
    t_vel,
    spinning,
    t_head,
    spot,
    reversing,
    anchor,
    obst,
    obst_vel,
    reach,
    rec,
    out,
):
    """Mission7aMacro-v0's skill commands (:mod:`iarc_gym.envs.mission7a_macro`), m/s,
    into ``out`` (B, 3): per world ``kind`` 0 a touch of the target at ``t_pos`` (B, 2)
    moving at ``t_vel`` (``spinning``), 1 a block on ``spot`` ahead of it (heading
    ``t_head``; ``reversing``), 2 a hold of ``anchor``; then the filter on the obstacles
    ``obst`` (B, M, 2) moving at ``obst_vel``, reaches ``reach`` (M,) m."""
    valid = np.ones(reach.shape[0], np.bool_)
    for b in prange(kind.shape[0]):
        skills_one(
            np.int64(b),
            kind,
            uav,
            uav_vel,
            t_pos,
            t_vel,
            spinning,
            t_head,
            spot,
            reversing,
            anchor,
            obst,
            obst_vel,
            reach,
            valid,
            rec[0],
            out,
        )


_skills_serial, _skills_parallel = serial_and_parallel(_skills_batch)


def skills_kernel(parallel: bool):
    """The batched skills of Mission7aMacro-v0, serial or parallel (same results)."""
    return _skills_parallel if parallel else _skills_serial
