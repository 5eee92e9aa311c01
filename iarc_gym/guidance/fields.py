"""Potential fields (thesis chapter 3): the attractive and repulsive velocity fields and
their potentials.

All functions are pure and batched: positions and velocities are arrays (..., D) in m
and m/s (D = 2 or 3, world frame, z up), obstacles (..., M, D) with radii (..., M) m and
an optional validity mask (..., M). Obstacles are vertical cylinders taller than any
flight altitude, so distances to them are horizontal (x, y) and the repulsion has no
z component. The distance d in the repulsive terms is measured from the obstacle's
surface, d = |r - o|_xy - radius, so that an obstacle of radius 0 gives the thesis'
point-obstacle formulas exactly; d is floored at ``d_min`` so the field stays finite.
NaN or inf in any input raises ``ValueError``.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_finite

__all__ = [
    "attractive_field",
    "attractive_field_velocity",
    "correlation_scale",
    "repulsive_field",
    "attractive_potential",
    "repulsive_potential",
    "artificial_potential",
]


def attractive_field(r, t, k_att: float) -> np.ndarray:
    """The classic attractive field k_att (t - r), m/s (eqs. 3.3, 3.4).

    Args:
        r: UAV position (..., D), m.
        t: target position (..., D), m.
        k_att: gain, 1/s.
    """
    r = as_finite("r (UAV position)", r, 1)
    t = as_finite("t (target position)", t, 1)
    return float(k_att) * (t - r)


def attractive_field_velocity(r, t, t_dot, *, k_att: float, k_vel: float) -> np.ndarray:
    """The velocity-aware attractive field k_att (t - r) + k_vel t_dot, m/s (eq. 3.28).

    Its magnitude is the speed of the combined law (eq. 3.29). ``t_dot`` is the target's
    velocity (..., D), m/s; ``k_vel`` is dimensionless.
    """
    r = as_finite("r (UAV position)", r, 1)
    t = as_finite("t (target position)", t, 1)
    t_dot = as_finite("t_dot (target velocity)", t_dot, 1)
    return float(k_att) * (t - r) + float(k_vel) * t_dot


def _obstacle_geometry(r, obstacles, radii, mask, d_min):
    """Horizontal offsets r - o (..., M, 2), surface distances d (..., M) (floored at
    d_min), unit vectors away from each obstacle (..., M, 2) and the validity mask."""
    r = as_finite("r (UAV position)", r, 1)
    o = as_finite("obstacles", obstacles, 2)
    if o.shape[-1] < 2 or r.shape[-1] < 2:
        raise ValueError("positions need at least x and y on their last axis")
    rad = as_finite("radii", 0.0 if radii is None else radii)
    rad = np.broadcast_to(rad, o.shape[:-1])
    off = r[..., None, :2] - o[..., :2]
    cen = np.linalg.norm(off, axis=-1)
    # on the centre the direction is undefined: push along +x (documented, finite)
    ux = np.where(cen > 0.0, off[..., 0] / np.where(cen > 0.0, cen, 1.0), 1.0)
    uy = np.where(cen > 0.0, off[..., 1] / np.where(cen > 0.0, cen, 1.0), 0.0)
    away = np.stack([ux, uy], axis=-1)
    d = np.maximum(cen - rad, float(d_min))
    valid = np.ones(d.shape, np.bool_) if mask is None else np.broadcast_to(mask, d.shape)
    return r, off, d, away, valid


def correlation_scale(r_dot, r, obstacles, speed_eps: float = 1e-6) -> np.ndarray:
    """f = max(0, cos angle(r_dot, o - r)) for each obstacle, (..., M) (eqs. 3.31, 3.32).

    The angle is taken in the horizontal plane. f is 1 when the UAV flies straight at the
    obstacle, 0 when it flies across or away. When the UAV's horizontal speed is at most
    ``speed_eps`` m/s the direction is undefined and f = 1 (full repulsion), so a UAV at
    rest is still pushed off an obstacle it sits next to.
    """
    r_dot = as_finite("r_dot (UAV velocity)", r_dot, 1)
    r = as_finite("r (UAV position)", r, 1)
    o = as_finite("obstacles", obstacles, 2)
    to_obs = o[..., :2] - r[..., None, :2]
    v = r_dot[..., None, :2]
    nv = np.linalg.norm(v, axis=-1)
    no = np.linalg.norm(to_obs, axis=-1)
    dot = (v * to_obs).sum(axis=-1)
    denom = np.where((nv > speed_eps) & (no > 0.0), nv * no, 1.0)
    cos = np.where((nv > speed_eps) & (no > 0.0), dot / denom, 1.0)
    return np.clip(cos, 0.0, 1.0)


def repulsive_field(
    r,
    obstacles,
    radii=None,
    *,
    rho: float,
    k_rep: float,
    d_min: float = 0.05,
    mask=None,
    r_dot=None,
    speed_eps: float = 1e-6,
) -> np.ndarray:
    """The repulsive velocity field, m/s, with the shape of ``r`` (eqs. 3.7, 3.8).

    Sum over obstacles within ``rho`` (m, from the surface) of
    k_rep (1/d - 1/rho) (1/d^2) u, u the horizontal unit vector from the obstacle to the
    UAV; zero beyond rho. With ``r_dot`` (the UAV's velocity) each term is scaled by
    :func:`correlation_scale` (eq. 3.32): repulsion only while closing on the obstacle.
    ``k_rep`` is in m^3/s when d is in m.
    """
    r, off, d, away, valid = _obstacle_geometry(r, obstacles, radii, mask, d_min)
    mag = float(k_rep) * (1.0 / d - 1.0 / float(rho)) / (d * d)
    mag = np.where(valid & (d <= float(rho)), np.maximum(mag, 0.0), 0.0)
    if r_dot is not None:
        mag = mag * correlation_scale(r_dot, r, obstacles, speed_eps)
    out = np.zeros(np.broadcast_shapes(r.shape, mag.shape[:-1] + r.shape[-1:]))
    out[..., :2] = (mag[..., None] * away).sum(axis=-2)
    return out


def attractive_potential(r, t, t_dot=None, *, k_att: float, k_vel: float = 0.0) -> np.ndarray:
    """U_att = k_att |t - r|^2 / 2 + k_vel |t_dot|^2 / 2, shape (...) (eqs. 3.2, 3.27)."""
    r = as_finite("r (UAV position)", r, 1)
    t = as_finite("t (target position)", t, 1)
    u = 0.5 * float(k_att) * ((t - r) ** 2).sum(axis=-1)
    if t_dot is not None:
        t_dot = as_finite("t_dot (target velocity)", t_dot, 1)
        u = u + 0.5 * float(k_vel) * (t_dot**2).sum(axis=-1)
    return u


def repulsive_potential(
    r,
    obstacles,
    radii=None,
    *,
    rho: float,
    k_rep: float,
    d_min: float = 0.05,
    mask=None,
    r_dot=None,
    speed_eps: float = 1e-6,
) -> np.ndarray:
    """U_rep = sum over obstacles within rho of k_rep (1/d - 1/rho)^2 / 2, shape (...)
    (eqs. 3.5, 3.6); with ``r_dot`` each term is scaled by f (eq. 3.32)."""
    r, off, d, away, valid = _obstacle_geometry(r, obstacles, radii, mask, d_min)
    u = 0.5 * float(k_rep) * (1.0 / d - 1.0 / float(rho)) ** 2
    u = np.where(valid & (d <= float(rho)), u, 0.0)
    if r_dot is not None:
        u = u * correlation_scale(r_dot, r, obstacles, speed_eps)
    return u.sum(axis=-1)


def artificial_potential(
    r,
    t,
    t_dot,
    obstacles,
    *,
    radii=None,
    k_att: float,
    k_vel: float,
    rho: float,
    k_rep: float,
    d_min: float = 0.05,
    mask=None,
    r_dot=None,
) -> np.ndarray:
    """U_art = U_att + U_rep, shape (...) (eq. 3.1 with 3.27 and 3.6 or 3.32): the energy
    whose decay over time the thesis plots (figures 6.6, 6.7)."""
    ua = attractive_potential(r, t, t_dot, k_att=k_att, k_vel=k_vel)
    ur = repulsive_potential(
        r, obstacles, radii, rho=rho, k_rep=k_rep, d_min=d_min, mask=mask, r_dot=r_dot
    )
    return ua + ur
