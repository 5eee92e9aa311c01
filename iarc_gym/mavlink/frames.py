"""The one place where the suite's ENU world frame meets MAVLink's NED local frame.

MAVLink's MAV_FRAME_LOCAL_NED has x north, y east, z down (docs/mavlink.md, "Velocity
control in guided flight"); the suite's world frame is ENU, x east, y north, z up. A
vector maps by swapping x and y and negating z, the same map both ways. Headings: ENU
yaw is counted counter-clockwise from east, NED yaw clockwise from north, so
yaw_ned = pi/2 - yaw_enu, again the same map both ways; a yaw *rate* only changes sign.

Attitudes: MAVLink's quaternions (ATTITUDE_QUATERNION, SET_ATTITUDE_TARGET) turn the
body's forward-right-down axes into NED, w first; roll, pitch and yaw are the z-y-x Euler
angles of that rotation. The X8 model's body axes are forward-left-up in ENU: its roll is
MAVLink's roll, its pitch is minus MAVLink's pitch, its yaw maps as a heading.

Geodetic positions (GLOBAL_POSITION_INT, SET_POSITION_TARGET_GLOBAL_INT, mission items)
are a flat-earth offset from the vehicle's local origin (:class:`GeoOrigin`): at arena
scale the error of the flat earth is far below a centimetre.

Only the adapter (:mod:`.vehicle`) and the simulated vehicle's MAVLink side
(:mod:`.sim_vehicle`, :mod:`.setpoints`, :mod:`.mission`) call these functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "enu_to_ned",
    "ned_to_enu",
    "GeoOrigin",
    "quaternion_from_euler",
    "euler_from_quaternion",
    "x8_attitude_from_ned",
    "ned_attitude_from_x8",
    "rotate_xy",
]

METRES_PER_DEGREE = 111_320.0
"""m per degree of latitude (and of longitude at the equator) of the flat earth."""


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


@dataclass(frozen=True)
class GeoOrigin:
    """The geodetic position of the local origin: latitude and longitude in degrees,
    altitude in m above mean sea level. Local NED offsets map to geodetic positions as a
    flat earth (module docstring)."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        ok = all(math.isfinite(v) for v in (self.lat_deg, self.lon_deg, self.alt_m))
        if not ok or abs(self.lat_deg) >= 89.0 or abs(self.lon_deg) > 180.0:
            raise ValueError(f"GeoOrigin: not a position on the earth: {self}")

    def to_geodetic(self, ned) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt m AMSL) of the local NED offset ``ned`` (m)."""
        n, e, d = (float(v) for v in ned)
        lat = self.lat_deg + n / METRES_PER_DEGREE
        lon = self.lon_deg + e / (METRES_PER_DEGREE * math.cos(math.radians(self.lat_deg)))
        return lat, lon, self.alt_m - d

    def to_local_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
        """(3,) m, the local NED offset of a geodetic position (alt in m AMSL); the
        inverse of :meth:`to_geodetic`."""
        n = (float(lat_deg) - self.lat_deg) * METRES_PER_DEGREE
        scale = METRES_PER_DEGREE * math.cos(math.radians(self.lat_deg))
        e = (float(lon_deg) - self.lon_deg) * scale
        return np.array([n, e, self.alt_m - float(alt_m)])


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z) of the z-y-x Euler angles (rad) of a body FRD
    to NED rotation, as MAVLink's ATTITUDE_QUATERNION carries it."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_from_quaternion(q) -> tuple[float, float, float]:
    """(roll, pitch, yaw) rad of the quaternion ``q`` (w, x, y, z), normalised first;
    ``ValueError`` for a quaternion that is not finite or has no length."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (math.isfinite(n) and n > 1e-6):
        raise ValueError(f"not a rotation quaternion: {tuple(q)}")
    w, x, y, z = w / n, x / n, y / n, z / n
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def x8_attitude_from_ned(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """The X8 model's (phi, theta, psi) (rad; FLU body, ENU world) of MAVLink's roll,
    pitch and yaw (rad; FRD body, NED world)."""
    _, psi = ned_to_enu(np.zeros(3), yaw=yaw)
    return float(roll), -float(pitch), float(psi)


def ned_attitude_from_x8(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """MAVLink's (roll, pitch, yaw) of the X8 model's (phi, theta, psi); the inverse of
    :func:`x8_attitude_from_ned`."""
    _, yaw = enu_to_ned(np.zeros(3), yaw=psi)
    return float(phi), -float(theta), float(yaw)


def rotate_xy(vec, yaw_ned: float) -> np.ndarray:
    """A NED vector (3,) given in the body's heading frame (x forward, y right, z down:
    MAV_FRAME_BODY_NED's axes) turned into the local NED frame by the heading
    ``yaw_ned`` (rad, CW from north); z is unchanged."""
    v = np.asarray(vec, dtype=np.float64)
    c, s = math.cos(yaw_ned), math.sin(yaw_ned)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])
