"""Navigation laws on the line of sight (thesis chapter 3): pursuit, parallel navigation
(what the thesis calls "proportional navigation"), true and augmented proportional
navigation, and the analytic intercept bound.

Pure and batched: positions (..., D) m, velocities (..., D) m/s, D = 2 or 3, world
frame. LOS = t - r (eq. 3.11), b = LOS / |LOS| (eq. 3.19). Where the UAV is on the
target (|LOS| <= ``eps``) the line of sight has no direction; each function documents
its output there, and none returns NaN. NaN or inf inputs raise ``ValueError``.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import as_finite, unit

__all__ = [
    "line_of_sight",
    "pursuit",
    "normal_velocity",
    "parallel_navigation",
    "parallel_navigation_feasible",
    "true_proportional_navigation",
    "augmented_proportional_navigation",
    "intercept_time_bound",
]

EPS = 1e-9
"""Line-of-sight length, m, below which the UAV counts as on the target."""


def line_of_sight(r, t, eps: float = EPS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(LOS (..., D) m, |LOS| (...) m, b (..., D)) with LOS = t - r (eqs. 3.11, 3.19);
    b is the zero vector where |LOS| <= eps."""
    r = as_finite("r (UAV position)", r, 1)
    t = as_finite("t (target position)", t, 1)
    los = t - r
    b, dist = unit(los, eps)
    return los, dist, b


def pursuit(r, t, speed, eps: float = EPS) -> np.ndarray:
    """Pure pursuit k_r LOS / |LOS|, m/s (eq. 3.12): ``speed`` (k_r, m/s, scalar or (...))
    straight at the target. Zero velocity on the target."""
    _, _, b = line_of_sight(r, t, eps)
    return np.asarray(speed, np.float64)[..., None] * b


def normal_velocity(r, t, t_dot, eps: float = EPS) -> np.ndarray:
    """v_N = (I - b b^T) t_dot, m/s: the target's velocity normal to the line of sight
    (eqs. 3.21-3.24). On the target (no LOS) it is the whole of t_dot."""
    t_dot = as_finite("t_dot (target velocity)", t_dot, 1)
    _, _, b = line_of_sight(r, t, eps)
    return t_dot - (t_dot * b).sum(axis=-1, keepdims=True) * b


def parallel_navigation_feasible(r, t, t_dot, speed, *, eps: float = EPS) -> np.ndarray:
    """(...) bool: whether ``speed`` m/s can match the target's normal velocity,
    |v_N| <= speed (the square root of eq. 3.26 / 3.30 is real)."""
    vn = normal_velocity(r, t, t_dot, eps)
    return np.linalg.norm(vn, axis=-1) <= np.asarray(speed, np.float64)


def parallel_navigation(r, t, t_dot, speed, *, eps: float = EPS) -> np.ndarray:
    """Parallel navigation (constant-bearing pursuit) at ``speed`` m/s, (..., D) m/s.

    The thesis builds this as "proportional navigation" (eqs. 3.21-3.26, and 3.30 with
    ``speed`` = |v_att|): match the target's velocity normal to the line of sight, v_N,
    and spend the rest of the speed along it, v = sqrt(speed^2 - |v_N|^2) b + v_N. Against
    a constant-velocity target the line of sight then keeps its direction: it moves
    parallel to itself, and the UAV flies the straight collision course.

    Defined outputs where the formula has none:

    - infeasible, |v_N| > speed (the target crosses the line of sight faster than the UAV
      may fly): v = speed v_N / |v_N|, the continuous limit of the formula at
      |v_N| = speed (all of the speed spent on keeping up across the line of sight, none
      on closing);
    - on the target (|LOS| <= eps): the target's own velocity, shortened to ``speed``.
    """
    t_dot = as_finite("t_dot (target velocity)", t_dot, 1)
    speed = as_finite("speed", speed)
    if (speed < 0).any():
        raise ValueError("speed must be >= 0")
    _, dist, b = line_of_sight(r, t, eps)
    vn = t_dot - (t_dot * b).sum(axis=-1, keepdims=True) * b
    n_vn = np.linalg.norm(vn, axis=-1)
    tang = np.sqrt(np.maximum(speed * speed - n_vn * n_vn, 0.0))
    out = tang[..., None] * b + vn
    shrink = np.where(n_vn > speed, speed / np.where(n_vn > 0, n_vn, 1.0), 1.0)
    out = np.where((n_vn > speed)[..., None], vn * shrink[..., None], out)
    on = dist <= eps
    if on.any():
        nt = np.linalg.norm(t_dot, axis=-1)
        k = np.where(nt > speed, speed / np.where(nt > 0, nt, 1.0), 1.0)
        out = np.where(on[..., None], t_dot * k[..., None], out)
    return out


def true_proportional_navigation(r, r_dot, t, t_dot, *, nav_gain: float, eps: float = EPS):
    """True proportional navigation: a = N V_c Omega x b, m/s^2, (..., D).

    The commanded acceleration normal to the line of sight is the navigation gain N
    (typically 3-5) times the closing speed V_c = -d|LOS|/dt times the LOS rate
    (eq. 3.13 in vector form): with LOS_dot = t_dot - r_dot,
    a = N V_c (I - b b^T) LOS_dot / |LOS|. Zero on the target.
    """
    r_dot = as_finite("r_dot (UAV velocity)", r_dot, 1)
    t_dot = as_finite("t_dot (target velocity)", t_dot, 1)
    _, dist, b = line_of_sight(r, t, eps)
    los_dot = t_dot - r_dot
    vc = -(los_dot * b).sum(axis=-1)
    normal = los_dot - (los_dot * b).sum(axis=-1, keepdims=True) * b
    inv = np.where(dist > eps, 1.0 / np.where(dist > eps, dist, 1.0), 0.0)
    return float(nav_gain) * (vc * inv)[..., None] * normal


def augmented_proportional_navigation(
    r, r_dot, t, t_dot, *, t_ddot, nav_gain: float, eps: float = EPS
):
    """Augmented proportional navigation, m/s^2: true PN plus (N / 2) times the target's
    acceleration ``t_ddot`` (..., D) m/s^2 normal to the line of sight."""
    t_ddot = as_finite("t_ddot (target acceleration)", t_ddot, 1)
    a = true_proportional_navigation(r, r_dot, t, t_dot, nav_gain=nav_gain, eps=eps)
    _, _, b = line_of_sight(r, t, eps)
    an = t_ddot - (t_ddot * b).sum(axis=-1, keepdims=True) * b
    return a + 0.5 * float(nav_gain) * an


def intercept_time_bound(r0, t0, t_dot, v_max: float) -> np.ndarray:
    """Earliest time T > 0, s, at which a UAV flying at ``v_max`` m/s from ``r0`` can meet
    a target at ``t0`` moving with constant ``t_dot``: the smallest positive root of
    |t0 + t_dot T - r0| = v_max T, i.e. (|t_dot|^2 - v^2) T^2 + 2 (d . t_dot) T + |d|^2 = 0
    with d = t0 - r0. 0 where the UAV starts on the target; inf where no intercept exists
    (a target at least as fast as the UAV, moving away)."""
    r0 = as_finite("r0 (UAV start)", r0, 1)
    t0 = as_finite("t0 (target start)", t0, 1)
    t_dot = as_finite("t_dot (target velocity)", t_dot, 1)
    v = float(v_max)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"v_max must be a positive finite speed, got {v_max}")
    d = t0 - r0
    a = (t_dot * t_dot).sum(axis=-1) - v * v
    bq = 2.0 * (d * t_dot).sum(axis=-1)
    c = (d * d).sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = bq * bq - 4.0 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        lin = np.where(bq < 0, -c / np.where(bq != 0, bq, 1.0), np.inf)
        r1 = (-bq - sq) / np.where(a != 0, 2.0 * a, 1.0)
        r2 = (-bq + sq) / np.where(a != 0, 2.0 * a, 1.0)
        cand1 = np.where(r1 > 0, r1, np.inf)
        cand2 = np.where(r2 > 0, r2, np.inf)
        quad = np.where(disc >= 0, np.minimum(cand1, cand2), np.inf)
    out = np.where(a == 0, lin, quad)
    return np.where(c == 0, 0.0, out)
