"""What a target does if left alone, and what a top touch or a block does to it.

A target of the firmware drives straight at ``target_speed`` between events; every
``reverse_period`` it turns by ``reverse_angle`` clockwise (``target_reverse_in`` of the
observation is the time to the next one); each top touch turns it ``touch_angle``
clockwise; a front-bumper contact (a block by a landed UAV) starts a reversal
(``docs/rules.md``, "Target robot"). Headings are radians counter-clockwise from +x; the
green line is at y = +half_size in the observing side's frame.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "off_north",
    "touches_needed",
    "exit_in",
    "noise_drift_rate",
    "noise_spread",
    "aim_bias",
    "rotate",
]

NORTH = 0.5 * np.pi


def off_north(heading_xy: np.ndarray) -> np.ndarray:
    """(...,) the clockwise angle from the heading (unit vectors (..., 2)) to +y, in
    [0, 2 pi): the turn that clockwise spins must give to point it at the green line."""
    theta = np.arctan2(heading_xy[..., 1], heading_xy[..., 0])
    return np.mod(theta - NORTH, 2.0 * np.pi)


def noise_drift_rate(rules) -> float:
    """Mean heading drift of a target from its trajectory noise, rad/s (CCW positive):
    the mean of ``rules.noise_turn_range`` (uniform) once every ``noise_period``
    (``docs/rules.md``, "Target robot"). About -0.0007 rad/s for the firmware's wheel
    offsets, 0 for ``rules_text``'s +/-20 deg, and -0.035 rad/s (10 deg clockwise every
    5 s) for the thesis' clockwise-only noise."""
    lo, hi = rules.noise_turn_range
    return 0.5 * (lo + hi) / rules.noise_period


def noise_spread(rules, t: np.ndarray) -> np.ndarray:
    """(...,) rad: the standard deviation of a target's heading change from its trajectory
    noise over ``t`` (...,) s: one turn uniform in ``rules.noise_turn_range`` (standard
    deviation (max - min) / sqrt(12)) every ``noise_period``, independent, so it grows as
    the square root of ``t / noise_period`` (``docs/rules.md``, "Trajectory noise"). After
    15 s: about 12 deg for the firmware, 20 deg for ``rules_text``, 10 deg for the thesis."""
    lo, hi = rules.noise_turn_range
    return (hi - lo) / np.sqrt(12.0) * np.sqrt(np.maximum(t, 0.0) / rules.noise_period)


def rotate(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(..., 2): the vectors ``v`` (..., 2) turned by ``angle`` (...,) rad counter-clockwise."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def aim_bias(dist: np.ndarray, speed: float, drift: float, horizon: float) -> np.ndarray:
    """(...,) rad: the heading, counter-clockwise of north, that a target ``dist`` (...,) m
    from the green line should be given so that its mean heading on the way there is
    north, for a drift of ``drift`` rad/s (:func:`noise_drift_rate`): half the drift over
    the drive of ``dist / speed`` s, at most ``horizon`` s (the leg before its next
    reversal). Positive for a clockwise drift."""
    t = np.clip(np.asarray(dist, np.float64) / speed, 0.0, horizon)
    return -0.5 * drift * t


def touches_needed(off: np.ndarray, touch_angle: float, tolerance: float) -> np.ndarray:
    """(...,) int: top touches (each ``touch_angle`` clockwise) that bring a heading
    ``off`` rad clockwise of north within ``tolerance`` of it."""
    k = np.ceil((off - tolerance) / touch_angle)
    k = np.where(off <= tolerance, 0, k)
    return np.where(2.0 * np.pi - off <= tolerance, 0, k).astype(np.int64)


def exit_in(pos: np.ndarray, vel: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and edge a target at ``pos`` (..., 2) m moving at ``vel`` (..., 2) m/s
    crosses the arena's boundary if it drives straight: edge 0 north (the green line),
    1 south, 2 east, 3 west; inf and -1 when it does not move."""
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(
            vel[..., 0] > 0,
            (half - pos[..., 0]) / vel[..., 0],
            np.where(vel[..., 0] < 0, (-half - pos[..., 0]) / vel[..., 0], np.inf),
        )
        ty = np.where(
            vel[..., 1] > 0,
            (half - pos[..., 1]) / vel[..., 1],
            np.where(vel[..., 1] < 0, (-half - pos[..., 1]) / vel[..., 1], np.inf),
        )

    t = np.minimum(tx, ty)
    edge = np.where(ty <= tx, np.where(vel[..., 1] > 0, 0, 1), np.where(vel[..., 0] > 0, 2, 3))
    return t, np.where(np.isfinite(t), edge, -1)
