"""The one place where the suite's ENU world frame meets MAVLink's NED local frame.

MAVLink's MAV_FRAME_LOCAL_NED has x north, y east, z down (docs/mavlink.md, "Velocity
control in guided flight"); the suite's world frame is ENU, x east, y north, z up. A
vector maps by swapping x and y and negating z, the same map both ways. Headings: ENU
yaw is counted counter-clockwise from east, NED yaw clockwise from north, so
yaw_ned = pi/2 - yaw_enu, again the same map both ways; a yaw *rate* only changes sign.

Only the adapter (:mod:`.vehicle`) and the simulated vehicle's MAVLink side
(:mod:`.sim_vehicle`) call these functions.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["enu_to_ned", "ned_to_enu"]


def _swap(vec, yaw, yaw_rate, name):
    v = np.asarray(vec, dtype=np.float64)
    if v.shape[-1:] != (3,):
        raise ValueError(f"{name} takes vectors of shape (..., 3), got shape {v.shape}")
    out = np.empty_like(v)
    out[..., 0] = v[..., 1]
    out[..., 1] = v[..., 0]
    out[..., 2] = -v[..., 2]
    if yaw is None and yaw_rate is None:
        return out
    res = [out]
    if yaw is not None:
        y = math.pi / 2.0 - float(yaw)
        res.append((y + math.pi) % (2.0 * math.pi) - math.pi)
    if yaw_rate is not None:
        res.append(-float(yaw_rate))
    return tuple(res)


def enu_to_ned(vec, yaw: float | None = None, yaw_rate: float | None = None):
    """A world ENU vector (..., 3) (m or m/s) as NED; with ``yaw`` (rad, CCW from east)
    and/or ``yaw_rate`` (rad/s, CCW) also returns the NED yaw (rad, CW from north,
    wrapped to [-pi, pi)) and yaw rate, as a tuple ``(vec_ned, yaw_ned[, rate_ned])``."""
    return _swap(vec, yaw, yaw_rate, "enu_to_ned")


def ned_to_enu(vec, yaw: float | None = None, yaw_rate: float | None = None):
    """A NED vector (..., 3) as world ENU; ``yaw``/``yaw_rate`` as in :func:`enu_to_ned`,
    the other way."""
    return _swap(vec, yaw, yaw_rate, "ned_to_enu")
