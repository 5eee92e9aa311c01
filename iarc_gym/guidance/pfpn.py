"""The combined PF-PN guidance law (thesis chapter 3) and its rivals, as velocity
references.

Every law maps (UAV position r, velocity r_dot, target position t, velocity t_dot,
obstacles) to a reference velocity (..., D) m/s, shortened to ``speed_max``:

- ``khatib``: k_att (t - r) + repulsion (eqs. 3.4, 3.7, 3.10): trails a moving target.
- ``pf``: pursuit direction (3.12) at the speed of the velocity-aware field (3.28,
  3.29), plus repulsion (3.7): the thesis' chapter 6 baseline.
- ``pf_scaled``: ``pf`` with correlation-scaled repulsion (3.32).
- ``pfpn_unscaled``: parallel navigation at the attractive speed (3.30) + repulsion (3.7).
- ``pfpn``: (3.30) + correlation-scaled repulsion (3.32): the thesis' final law.
- ``true_pn``: true proportional navigation turning the UAV's velocity, at the
  attractive speed, + correlation-scaled repulsion.
- ``augmented_pn``: the same with the target's acceleration term.
- ``pfpn_safe`` (beyond the thesis; docs/guidance.md): the attractive part of ``pfpn``
  (3.30) with the repulsive field replaced by the safety filter of
  :mod:`iarc_gym.guidance.safety`: turned out of the obstacles' velocity obstacles at its
  own speed, then braked where the lagging vehicle could not stop short of one.

In 3D every law aims at the artificial target of eq. 3.33. The attractive part of every
law is saturated at ``speed_max`` before the repulsion is added (otherwise a far target's
pull would drown the repulsion when the sum is clipped), and for parallel navigation
before the split, so that the normal component still matches the target's (clipping
afterwards would turn the line of sight).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ._checks import as_finite, unit
from .fields import (
    artificial_potential,
    attractive_field,
    attractive_field_velocity,
    repulsive_field,
)
from .navigation import parallel_navigation, pursuit, true_proportional_navigation
from .safety import SafetyParams, safety_filter

__all__ = [
    "GuidanceParams",
    "LAWS",
    "artificial_target",
    "attractive_speed",
    "clip_speed",
    "pfpn",
    "reference_velocity",
    "u_art",
]

LAWS = (
    "khatib",
    "pf",
    "pf_scaled",
    "pfpn_unscaled",
    "pfpn",
    "true_pn",
    "augmented_pn",
    "pfpn_safe",
)
"""Names of the laws :func:`reference_velocity` computes."""


@dataclass(frozen=True)
class GuidanceParams:
    """Gains and radii of the guidance laws (SI units). The thesis gives none of its
    values; these are chosen for a 6 m/s UAV among 1 m obstacles and documented here.

    Attributes:
        k_att: attractive gain, 1/s (eqs. 3.3, 3.28): the speed falls off within
            speed_max / k_att = 3 m of the target.
        k_vel: target-velocity gain of eq. 3.28 (dimensionless); 1 makes the closing
            speed of PF-PN k_att |LOS| and the final relative speed 0.
        k_rep: repulsive gain, m^3/s (eq. 3.7).
        rho: radius of influence of an obstacle, m, measured from its surface.
        d_min: floor of the obstacle distance in the repulsive terms, m (keeps them finite).
        speed_max: top speed of the reference, m/s: half the kinematic UAV's 6 m/s, so
            that a vehicle limited to 4 m/s^2 can still turn away within rho when the
            repulsive field rises (at 4 m/s and more most runs of the grid end on an
            obstacle). ``math.inf``: no cap (the vehicle's own top speed shortens the
            command); with ``k_vel`` = 1 the attractive part of ``pfpn`` (3.30) is then
            the field of 3.28 itself.
        t_alt: height above the target of the far-field artificial target, m (eq. 3.33).
        t_rho: distance from the target inside which the UAV aims at the target itself,
            m (eq. 3.33); it must exceed t_alt, or the UAV would hover on the switch
            surface above the target.
        nav_gain: navigation constant N of true and augmented PN (3-5 is usual).
        pn_dt: horizon over which true PN's acceleration turns the measured velocity
            into the command, s: the guidance step plus the vehicle's velocity lag
            (0.1 s + 0.4 s for the kinematic UAV), so the vehicle turns at the rate PN asks.
        speed_eps: speed, m/s, below which a velocity has no direction (correlation
            scaling then applies full repulsion; true PN starts from pursuit).
        safety: the safety filter of ``pfpn_safe``
            (:class:`~iarc_gym.guidance.safety.SafetyParams`).
    """

    k_att: float = 1.0
    k_vel: float = 1.0
    k_rep: float = 4.0
    rho: float = 3.0
    d_min: float = 0.05
    speed_max: float = 3.0
    t_alt: float = 2.0
    t_rho: float = 3.0
    nav_gain: float = 4.0
    pn_dt: float = 0.5
    speed_eps: float = 1e-6
    safety: SafetyParams = SafetyParams()

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "safety":
                if not isinstance(v, SafetyParams):
                    raise TypeError(
                        f"GuidanceParams.safety must be SafetyParams, got {type(v).__name__}"
                    )
                continue
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v)
            ok = ok and (math.isfinite(v) or (f.name == "speed_max" and v > 0))
            if not ok or v < 0 or (v == 0 and f.name not in ("k_vel", "k_rep", "t_alt")):
                raise ValueError(f"GuidanceParams.{f.name} must be finite and > 0, got {v!r}")
        if self.t_rho <= self.t_alt:
            raise ValueError(
                f"GuidanceParams.t_rho ({self.t_rho}) must exceed t_alt ({self.t_alt})"
            )

    def replace(self, **changes) -> GuidanceParams:
        """A copy with ``changes``."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d.update(changes)
        return GuidanceParams(**d)


def artificial_target(r, t, t_alt: float, t_rho: float) -> np.ndarray:
    """The artificial target t_art, m (eq. 3.33): t raised by ``t_alt`` in z while the UAV
    is at least ``t_rho`` m from t, t itself inside. Needs D = 3."""
    r = as_finite("r (UAV position)", r, 1)
    t = as_finite("t (target position)", t, 1)
    if t.shape[-1] != 3:
        raise ValueError(f"artificial_target needs 3D positions, got D = {t.shape[-1]}")
    far = np.linalg.norm(r - t, axis=-1) >= float(t_rho)
    out = np.array(np.broadcast_to(t, np.broadcast_shapes(r.shape, t.shape)), np.float64)
    out[..., 2] += np.where(far, float(t_alt), 0.0)
    return out


def attractive_speed(r, t, t_dot, p: GuidanceParams) -> np.ndarray:
    """min(|k_att (t - r) + k_vel t_dot|, speed_max), m/s, (...) (eq. 3.29, saturated)."""
    v = attractive_field_velocity(r, t, t_dot, k_att=p.k_att, k_vel=p.k_vel)
    return np.minimum(np.linalg.norm(v, axis=-1), p.speed_max)


def clip_speed(v, speed_max: float) -> np.ndarray:
    """``v`` (..., D) shortened to at most ``speed_max`` m/s (direction kept)."""
    v = np.asarray(v, np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > speed_max, v * (speed_max / np.where(n > 0, n, 1.0)), v)


def _repulsion(r, r_dot, obstacles, radii, mask, p, scaled):
    if obstacles is None:
        return np.zeros_like(np.asarray(r, np.float64))
    return repulsive_field(
        r,
        obstacles,
        radii,
        rho=p.rho,
        k_rep=p.k_rep,
        d_min=p.d_min,
        mask=mask,
        r_dot=r_dot if scaled else None,
        speed_eps=p.speed_eps,
    )


def pfpn(r, r_dot, t, t_dot, *, obstacles=None, radii=None, mask=None, params=None, scaled=True):
    """The combined PF-PN reference velocity, m/s (eq. 3.30 plus eq. 3.32, or 3.7 when
    ``scaled`` is false): parallel navigation at the saturated attractive speed, plus
    repulsion, shortened to ``speed_max``. In 3D it aims at the artificial target
    (eq. 3.33). See :func:`~iarc_gym.guidance.navigation.parallel_navigation` for the
    infeasible and on-target cases."""
    return reference_velocity(
        r,
        r_dot,
        t,
        t_dot,
        obstacles=obstacles,
        radii=radii,
        mask=mask,
        params=params,
        law="pfpn" if scaled else "pfpn_unscaled",
    )


def _aim(r, t, p):
    r = as_finite("r (UAV position)", r, 1)
    t = as_finite("t (target position)", t, 1)
    if r.shape[-1] == 3:
        return artificial_target(r, t, p.t_alt, p.t_rho)
    return t


def reference_velocity(
    r,
    r_dot,
    t,
    t_dot,
    *,
    law: str,
    obstacles=None,
    radii=None,
    mask=None,
    params: GuidanceParams | None = None,
    t_ddot=None,
    aim: bool = False,
) -> np.ndarray:
    """The reference velocity (..., D) m/s of guidance law ``law`` (one of :data:`LAWS`;
    see the module docstring).

    Args:
        law: the guidance law, a name of :data:`LAWS` (keyword-only, like every
            argument after the four vectors).
        r, r_dot: UAV position (..., D) m and velocity (..., D) m/s.
        t, t_dot: target position (..., D) m (in 3D its top) and velocity m/s.
        obstacles: (..., M, D) or (..., M, 2) centres, m, or None.
        radii: (..., M) m (or a scalar); mask: (..., M) bool, False for padding.
        params: :class:`GuidanceParams`.
        t_ddot: the target's acceleration, m/s^2 (``augmented_pn`` only; default 0).
        aim: ``t`` is already the point to fly to (no artificial target, eq. 3.33).
    """
    p = params or GuidanceParams()
    if law not in LAWS:
        raise ValueError(f"unknown guidance law {law!r}; valid laws: {', '.join(LAWS)}")
    r = as_finite("r (UAV position)", r, 1)
    r_dot = as_finite("r_dot (UAV velocity)", r_dot, 1)
    t_dot = as_finite("t_dot (target velocity)", t_dot, 1)
    aim = as_finite("t (target position)", t, 1) if aim else _aim(r, t, p)
    if law == "khatib":
        att = clip_speed(attractive_field(r, aim, p.k_att), p.speed_max)
        scaled = False
    elif law in ("pf", "pf_scaled"):
        att = pursuit(r, aim, attractive_speed(r, aim, t_dot, p))
        scaled = law == "pf_scaled"
    elif law in ("pfpn", "pfpn_unscaled", "pfpn_safe"):
        att = parallel_navigation(r, aim, t_dot, attractive_speed(r, aim, t_dot, p))
        if law == "pfpn_safe":
            v = clip_speed(att, p.speed_max)
            if obstacles is None:
                return v
            return clip_speed(
                safety_filter(v, r, r_dot, obstacles, radii=radii, mask=mask, params=p.safety),
                p.speed_max,
            )
        scaled = law == "pfpn"
    else:
        if law == "augmented_pn" and t_ddot is not None:
            from .navigation import augmented_proportional_navigation

            acc = augmented_proportional_navigation(
                r, r_dot, aim, t_dot, t_ddot=t_ddot, nav_gain=p.nav_gain
            )
        else:
            acc = true_proportional_navigation(r, r_dot, aim, t_dot, nav_gain=p.nav_gain)
        speed = attractive_speed(r, aim, t_dot, p)
        turned, n = unit(r_dot + acc * p.pn_dt, p.speed_eps)
        start = pursuit(r, aim, 1.0)
        slow = np.linalg.norm(r_dot, axis=-1) <= 0.25 * speed
        direction = np.where((slow | (n <= p.speed_eps))[..., None], start, turned)
        att = speed[..., None] * direction
        scaled = True
    rep = _repulsion(r, r_dot, obstacles, radii, mask, p, scaled)
    return clip_speed(att + rep, p.speed_max)


def u_art(r, r_dot, t, t_dot, *, obstacles=None, radii=None, mask=None, params=None, scaled=True):
    """U_art (...) of the state (eq. 3.1 with 3.27 and 3.32, or 3.6 when not ``scaled``),
    measured to the target itself (not the artificial one)."""
    p = params or GuidanceParams()
    r = as_finite("r (UAV position)", r, 1)
    if obstacles is None:
        obstacles = np.zeros(r.shape[:-1] + (0, r.shape[-1]))
    return artificial_potential(
        r,
        t,
        t_dot,
        obstacles,
        radii=radii,
        k_att=p.k_att,
        k_vel=p.k_vel,
        rho=p.rho,
        k_rep=p.k_rep,
        d_min=p.d_min,
        mask=mask,
        r_dot=r_dot if scaled else None,
    )
