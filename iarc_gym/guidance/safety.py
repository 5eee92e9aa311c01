"""A safety filter for velocity commands among cylindrical obstacles: a velocity-obstacle
rotation that keeps the command's speed, then a braking barrier on the closing speeds.

This is the obstacle term of ``pfpn_safe`` (:mod:`iarc_gym.guidance.pfpn`), a law beyond
the thesis (docs/guidance.md, "pfpn_safe"). Both steps act on the horizontal components
only: obstacles are vertical cylinders taller than any flight altitude (as in
:mod:`iarc_gym.guidance.fields`). Inputs are batched: command and UAV state (..., D) m/s
and m (D = 2 or 3, world frame), obstacle centres (..., M, 2 or D) m, radii (..., M) m (the
obstacle's grown by the UAV's body radius, so that a distance of 0 is a contact) and a
validity mask (..., M). NaN or inf in any input raises ``ValueError``.

**Velocity obstacle.** With the UAV at r, an obstacle j (centre o_j, radius R_j) is the
disc of radius R_j + ``margin``. A heading phi is *blocked* by j when the ray from r
along phi enters that disc within the stopping distance D(s) = s ``lag`` +
s^2 / (2 ``brake_accel``) of the command's horizontal speed s: with p = o_j - r,
d = |p|, beta its bearing, alpha = asin((R_j + margin) / d) and delta = phi - beta
wrapped to [-pi, pi), blocked iff |delta| < alpha and
d cos(delta) - sqrt((R_j + margin)^2 - d^2 sin^2(delta)) < D(s). An unblocked command is
left as it is. A blocked one is turned to the nearest unblocked heading among the edges of
the cones, beta_j +/- (alpha_j + ``edge``) for every obstacle, at the same speed s (a tie
goes counter-clockwise, so a head-on approach passes an obstacle on its right-hand side
seen from the UAV). Obstacles whose margin disc already holds the UAV are left to the
barrier. When every edge is blocked the command is left to the barrier.

**Braking barrier.** For each obstacle within ``watch`` m, with n the unit vector from
the obstacle to the UAV and g = |r - o| - R - ``barrier_margin`` the gap, the gap expected
after ``lag`` s at the present closing speed, g' = g - lag max(0, -n . r_dot), bounds the
closing speed of the command, -n . v <= c(g') with c = min(``gap_gain`` g',
sqrt(2 ``barrier_accel`` g')) for g' > 0 and c = ``push_gain`` g' (< 0: away) inside it:
what the vehicle, lagging, can still brake before the gap closes. The excess closing speed
is removed along n, obstacle by obstacle, ``passes`` times, so that a push away from one
obstacle does not drive the UAV into another.

The barrier is one compiled function of one command (:func:`barrier_one`), which the
herding planner's filter (:func:`iarc_gym.planning.skills.safe` and its compiled form)
runs too: there the obstacles move (the closing speeds are relative to theirs) and an
obstacle is watched by its gap after the lag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from ..checks import check_int, check_number
from ._checks import as_finite

__all__ = [
    "SafetyParams",
    "allowed_closing",
    "barrier_one",
    "barrier_batch",
    "braking_barrier",
    "safety_filter",
    "velocity_obstacle",
]


@dataclass(frozen=True)
class SafetyParams:
    """Settings of the safety filter (module docstring), for the kinematic UAV of the
    Intercept experiments (6 m/s, 4.06 m/s^2, 0.4 s lag); SI units.

    Attributes:
        margin: clearance the velocity obstacle keeps beyond the grown radius, m.
        lag: the vehicle's velocity lag, s: reaction time of the stopping distance and
            horizon of the barrier's expected gap (the kinematic model's 0.4 s).
        brake_accel: deceleration of the stopping distance, m/s^2 (half the vehicle's
            4.06 m/s^2: it also turns while it brakes).
        edge: angle beyond a cone's edge at which the turned command points, rad.
        barrier_margin: gap the barrier keeps between the surfaces, m.
        barrier_accel: deceleration the barrier plans with, m/s^2.
        gap_gain: closing speed the barrier allows per metre of gap, 1/s.
        push_gain: speed away per metre inside ``barrier_margin``, 1/s.
        watch: obstacles whose gap is below this are braked for, m.
        passes: passes of the barrier over the obstacles.
        speed_eps: speed below which a command has no heading to turn, m/s.
    """

    margin: float = 0.3
    lag: float = 0.4
    brake_accel: float = 2.0
    edge: float = 0.02
    barrier_margin: float = 0.05
    barrier_accel: float = 1.5
    gap_gain: float = 1.2
    push_gain: float = 2.0
    watch: float = 3.0
    passes: int = 3
    speed_eps: float = 1e-6

    def __post_init__(self) -> None:
        for f in fields(self):
            name = f"SafetyParams.{f.name}"
            if f.name == "passes":
                check_int(name, self.passes, 1, 100)
            elif f.name in ("margin", "lag", "edge", "barrier_margin"):
                check_number(name, getattr(self, f.name), 0.0, 1e6)
            else:
                check_number(name, getattr(self, f.name), 0.0, 1e6, low_open=True)
        if self.edge >= 0.5 * math.pi:
            raise ValueError(f"SafetyParams.edge must be below pi/2 rad, got {self.edge!r}")


@njit(cache=True, inline="always")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, inline="always")
def _blocked(phi, rx, ry, o, rad, valid, i, margin, reach):
    """Whether heading ``phi`` of world i enters a margin disc within ``reach`` m."""
    for j in range(o.shape[1]):
        if not valid[i, j]:
            continue
        px = o[i, j, 0] - rx
        py = o[i, j, 1] - ry
        d = math.sqrt(px * px + py * py)
        rm = rad[i, j] + margin
        if d <= rm or d - rm >= reach:
            continue
        delta = _wrap(phi - math.atan2(py, px))
        if abs(delta) >= math.asin(rm / d):
            continue
        sd = d * math.sin(delta)
        if d * math.cos(delta) - math.sqrt(max(rm * rm - sd * sd, 0.0)) < reach:
            return True
    return False


@njit(cache=True)
def _velocity_obstacle(v, r, o, rad, valid, margin, lag, brake, edge, speed_eps, boxed):
    """Turn each world's horizontal command v (n, 2) out of the velocity obstacles, in
    place (module docstring); ``boxed`` (n,) is set where every edge is blocked."""
    for i in range(v.shape[0]):
        boxed[i] = False
        vx = v[i, 0]
        vy = v[i, 1]
        s = math.sqrt(vx * vx + vy * vy)
        if s <= speed_eps:
            continue
        reach = s * lag + s * s / (2.0 * brake)
        rx = r[i, 0]
        ry = r[i, 1]
        theta = math.atan2(vy, vx)
        if not _blocked(theta, rx, ry, o, rad, valid, i, margin, reach):
            continue
        best = np.inf
        best_phi = theta
        for j in range(o.shape[1]):
            if not valid[i, j]:
                continue
            px = o[i, j, 0] - rx
            py = o[i, j, 1] - ry
            d = math.sqrt(px * px + py * py)
            rm = rad[i, j] + margin
            if d <= rm or d - rm >= reach:
                continue
            beta = math.atan2(py, px)
            half = math.asin(rm / d) + edge
            for side in (1.0, -1.0):
                phi = beta + side * half
                turn = _wrap(phi - theta)
                dev = abs(turn)
                # the nearest free edge; of two as near, the counter-clockwise one
                if (dev < best or (dev == best and turn > 0.0)) and not _blocked(
                    phi, rx, ry, o, rad, valid, i, margin, reach
                ):
                    best = dev
                    best_phi = phi
        if best == np.inf:
            boxed[i] = True
            continue
        v[i, 0] = s * math.cos(best_phi)
        v[i, 1] = s * math.sin(best_phi)


@njit(cache=True, inline="always")
def allowed_closing(g, accel, gap_gain, push_gain):
    """The closing speed, m/s, a braking barrier allows at gap ``g`` m (module docstring):
    min(``gap_gain`` g, sqrt(2 ``accel`` g)) for g > 0, else ``push_gain`` g (< 0: away)."""
    if g > 0.0:
        return min(gap_gain * g, math.sqrt(2.0 * accel * g))
    return push_gain * g


@njit(cache=True, inline="always")
def barrier_one(
    v,
    rx,
    ry,
    rvx,
    rvy,
    o,
    o_vel,
    rad,
    valid,
    margin,
    lag,
    accel,
    gap_gain,
    push_gain,
    watch,
    passes,
    floor,
    watch_lagged,
):
    """The braking barrier of one command (module docstring), in place: ``v`` (>= 2,) m/s,
    its x and y capped; the UAV at (``rx``, ``ry``) m moving at (``rvx``, ``rvy``) m/s;
    obstacles ``o`` (M, 2) m moving at ``o_vel`` (M, 2) m/s (the closing speeds are taken
    relative to them), radii ``rad`` (M,) m (grown by the UAV's), mask ``valid`` (M,).

    Two settings tell its two users apart: ``floor`` (m), the distance below which the
    unit vector from an obstacle is the offset over ``floor`` (0: exactly unit, +x on the
    centre, as ``braking_barrier``); ``watch_lagged``, whether an obstacle is watched by
    its gap after ``lag`` (the planner's filter, :func:`iarc_gym.planning.skills.safe`)
    or by its gap now (``braking_barrier``)."""
    m = o.shape[0]
    if m == 0:
        return
    t = np.empty((m, 4))  # n_x, n_y, the allowed closing speed, watched (1.0)
    for j in range(m):
        dx = rx - o[j, 0]
        dy = ry - o[j, 1]
        c = math.sqrt(dx * dx + dy * dy)
        if c > floor:
            nx = dx / c
            ny = dy / c
        elif floor > 0.0:
            nx = dx / floor
            ny = dy / floor
        else:  # on the centre: push along +x (as the repulsive field)
            nx = 1.0
            ny = 0.0
        gap = c - rad[j] - margin
        now = -((rvx - o_vel[j, 0]) * nx + (rvy - o_vel[j, 1]) * ny)
        g = gap - lag * max(now, 0.0)
        t[j, 0] = nx
        t[j, 1] = ny
        t[j, 2] = allowed_closing(g, accel, gap_gain, push_gain)
        t[j, 3] = 1.0 if valid[j] and (g if watch_lagged else gap) < watch else 0.0
    for _ in range(passes):
        for j in range(m):
            if t[j, 3] == 0.0:
                continue
            nx = t[j, 0]
            ny = t[j, 1]
            closing = -((v[0] - o_vel[j, 0]) * nx + (v[1] - o_vel[j, 1]) * ny)
            excess = closing - t[j, 2]
            if excess > 0.0:
                v[0] += excess * nx
                v[1] += excess * ny


@njit(cache=True)
def barrier_batch(
    v,
    r,
    r_dot,
    o,
    o_vel,
    rad,
    valid,
    margin,
    lag,
    accel,
    gap_gain,
    push_gain,
    watch,
    passes,
    floor,
    watch_lagged,
):
    """:func:`barrier_one` of each world i, in place: v, r, r_dot (n, 2), o and o_vel
    (n, M, 2), rad and valid (n, M)."""
    for i in range(v.shape[0]):
        barrier_one(
            v[i],
            r[i, 0],
            r[i, 1],
            r_dot[i, 0],
            r_dot[i, 1],
            o[i],
            o_vel[i],
            rad[i],
            valid[i],
            margin,
            lag,
            accel,
            gap_gain,
            push_gain,
            watch,
            passes,
            floor,
            watch_lagged,
        )


def _inputs(v, r, obstacles, radii, mask):
    """Flattened float64 (n, 2) command and position, (n, M, 2) obstacles, (n, M) radii and
    mask, and the leading shape and the command (for the output)."""
    v = as_finite("v (velocity command)", v, 1)
    r = as_finite("r (UAV position)", r, 1)
    o = as_finite("obstacles", obstacles, 2)
    if v.shape[-1] < 2 or r.shape[-1] < 2 or o.shape[-1] < 2:
        raise ValueError("positions and velocities need at least x and y on their last axis")
    lead = np.broadcast_shapes(v.shape[:-1], r.shape[:-1], o.shape[:-2])
    m = o.shape[-2]
    rad = as_finite("radii", 0.0 if radii is None else radii)
    if (rad < 0).any():
        raise ValueError("radii must be >= 0")
    valid = np.ones(lead + (m,), np.bool_) if mask is None else np.asarray(mask, np.bool_)
    out = np.array(np.broadcast_to(v, lead + v.shape[-1:]), np.float64)
    flat = int(np.prod(lead, dtype=np.int64))
    return (
        out,
        lead,
        np.ascontiguousarray(out[..., :2].reshape(flat, 2)),
        np.ascontiguousarray(np.broadcast_to(r[..., :2], lead + (2,)).reshape(flat, 2)),
        np.ascontiguousarray(np.broadcast_to(o[..., :2], lead + (m, 2)).reshape(flat, m, 2)),
        np.ascontiguousarray(np.broadcast_to(rad, lead + (m,)).reshape(flat, m)),
        np.ascontiguousarray(np.broadcast_to(valid, lead + (m,)).reshape(flat, m)),
    )


def _params(params) -> SafetyParams:
    p = SafetyParams() if params is None else params
    if not isinstance(p, SafetyParams):
        raise TypeError(f"params must be SafetyParams, got {type(p).__name__}")
    return p


def velocity_obstacle(v, r, obstacles, *, radii=None, mask=None, params=None):
    """``v`` (..., D) m/s turned out of the obstacles' velocity obstacles at its own speed
    (module docstring), and a (...) bool array, True where every edge was blocked (the
    command is then unchanged).

    Args:
        v: velocity command (..., D), m/s.
        r: UAV position (..., D), m.
        obstacles: centres (..., M, 2 or D), m; radii: (..., M) or a scalar, m (grown by
            the UAV's radius); mask: (..., M) bool, False for padding.
        params: :class:`SafetyParams`.
    """
    p = _params(params)
    out, lead, vf, rf, of, radf, valf = _inputs(v, r, obstacles, radii, mask)
    boxed = np.zeros(vf.shape[0], np.bool_)
    _velocity_obstacle(
        vf, rf, of, radf, valf, p.margin, p.lag, p.brake_accel, p.edge, p.speed_eps, boxed
    )
    out[..., :2] = vf.reshape(lead + (2,))
    return out, boxed.reshape(lead)


def braking_barrier(v, r, r_dot, obstacles, *, radii=None, mask=None, params=None):
    """``v`` (..., D) m/s with its closing speed on each obstacle capped at what the
    lagging vehicle can still brake (module docstring); ``r_dot`` (..., D) is the UAV's
    present velocity, m/s; the other arguments as in :func:`velocity_obstacle`."""
    p = _params(params)
    out, lead, vf, rf, of, radf, valf = _inputs(v, r, obstacles, radii, mask)
    r_dot = as_finite("r_dot (UAV velocity)", r_dot, 1)
    rdf = np.ascontiguousarray(np.broadcast_to(r_dot[..., :2], lead + (2,)).reshape(-1, 2))
    barrier_batch(
        vf,
        rf,
        rdf,
        of,
        np.zeros_like(of),
        radf,
        valf,
        p.barrier_margin,
        p.lag,
        p.barrier_accel,
        p.gap_gain,
        p.push_gain,
        p.watch,
        p.passes,
        0.0,
        False,
    )
    out[..., :2] = vf.reshape(lead + (2,))
    return out


def safety_filter(v, r, r_dot, obstacles, *, radii=None, mask=None, params=None):
    """The whole filter, (..., D) m/s: :func:`velocity_obstacle`, then
    :func:`braking_barrier` (module docstring)."""
    turned, _ = velocity_obstacle(v, r, obstacles, radii=radii, mask=mask, params=params)
    return braking_barrier(turned, r, r_dot, obstacles, radii=radii, mask=mask, params=params)
