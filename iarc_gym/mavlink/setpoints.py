"""Guided-flight setpoints as the simulated vehicle reads them (docs/mavlink.md,
"Setpoints the simulated vehicle follows").

Pure functions: a SET_POSITION_TARGET_LOCAL_NED (84), SET_POSITION_TARGET_GLOBAL_INT
(86) or SET_ATTITUDE_TARGET (82) becomes a :class:`Target` or an :class:`AttitudeTarget`
in the vehicle's local ENU frame, read as the chosen autopilot reads it, or a
:class:`SetpointError` saying why it is dropped. :func:`guidance_velocity` turns a
:class:`Target` into the velocity command the X8's velocity loop follows.

``type_mask`` bits mark fields to ignore: x, y, z (bits 0-2), vx, vy, vz (3-5), ax, ay,
az (6-8), "acceleration is a force" (9), yaw (10), yaw rate (11).

- ArduCopter (GCS_MAVLink_Copter.cpp) ignores a whole group when any of its three bits is
  set, and takes position, position + velocity (+ acceleration), velocity
  (+ acceleration) or acceleration alone; frames LOCAL_NED (1), LOCAL_OFFSET_NED (7:
  position from the vehicle), BODY_NED (8) and BODY_OFFSET_NED (9) (position from the
  vehicle and vectors along its heading, yaw relative to it). GLOBAL_INT frames: 0 and 5
  (altitude above mean sea level), 3 and 6 (above home).
- PX4 (mavlink_receiver.cpp) reads LOCAL_NED axis by axis (an ignored axis is free) and
  BODY_NED velocity and acceleration turned by the vehicle's attitude (here its heading;
  the tilt is neglected), without a position; global frames 5 and 6.

Both refuse force setpoints (bit 9 with an acceleration); terrain frames need a terrain
database, which the simulated vehicle does not have. Non-finite values in used fields,
and velocities or accelerations beyond 1000 (ArduCopter's sanity bound), are refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .frames import GeoOrigin, euler_from_quaternion, ned_to_enu, rotate_xy, x8_attitude_from_ned
from .modes import Autopilot
from .safety import limit_velocity

__all__ = [
    "SetpointError",
    "Target",
    "AttitudeTarget",
    "GuidanceLimits",
    "local_ned_target",
    "global_int_target",
    "attitude_target",
    "guidance_velocity",
    "position_target",
]

POS_IGNORE, VEL_IGNORE, ACC_IGNORE = 0b111, 0b111 << 3, 0b111 << 6
FORCE_SET, YAW_IGNORE, YAW_RATE_IGNORE = 1 << 9, 1 << 10, 1 << 11
LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED = 1, 7, 8, 9
GLOBAL_AMSL_FRAMES = (0, 5)  # MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT
GLOBAL_RELATIVE_FRAMES = (3, 6)  # MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT)
TERRAIN_FRAMES = (10, 11)
SANE_LIMIT = 1000.0
"""m/s or m/s^2: larger velocity or acceleration fields are refused (ArduCopter's bound)."""

_NAN3 = (math.nan, math.nan, math.nan)


class SetpointError(ValueError):
    """Why a setpoint is dropped; the simulated vehicle sends its text as a STATUSTEXT."""


@dataclass(frozen=True)
class Target:
    """A guided-flight target in the local ENU frame; NaN marks a component not used.

    Attributes:
        pos: (3,) m, position.
        vel: (3,) m/s, velocity (with a position: its feed-forward).
        acc: (3,) m/s^2, acceleration (feed-forward).
        yaw: rad, heading (CCW from east).
        yaw_rate: rad/s, CCW.
    """

    pos: tuple[float, float, float] = _NAN3
    vel: tuple[float, float, float] = _NAN3
    acc: tuple[float, float, float] = _NAN3
    yaw: float = math.nan
    yaw_rate: float = math.nan

    @property
    def has_position(self) -> bool:
        """Whether any axis is a position target (which never times out on ArduCopter)."""
        return any(math.isfinite(v) for v in self.pos)


@dataclass(frozen=True)
class AttitudeTarget:
    """A SET_ATTITUDE_TARGET for the X8's attitude loop.

    Attributes:
        roll, pitch: rad, the X8's phi and theta (FLU body, ENU).
        yaw: rad, ENU heading.
        yaw_rate: rad/s, CCW feed-forward (0 when not given).
        thrust: 0-1, collective thrust as a fraction of full thrust; NaN when the
            target gives a climb rate instead.
        climb_rate: m/s up (ArduCopter reads ``thrust`` so unless told otherwise); NaN
            when ``thrust`` is used.
    """

    roll: float
    pitch: float
    yaw: float
    yaw_rate: float
    thrust: float
    climb_rate: float


@dataclass(frozen=True)
class GuidanceLimits:
    """Limits and gains of the simulated vehicle's position loop (SI units).

    Attributes:
        speed_xy: m/s, top horizontal speed (WPNAV_SPEED / MPC_XY_VEL_MAX).
        speed_up, speed_down: m/s, top climb and descent rates.
        pos_gain: 1/s, velocity per metre of position error.
        vel_gain: 1/s, the X8 velocity loop's horizontal gain: an acceleration a is fed
            forward as a velocity command a / vel_gain ahead of the current velocity.
        vel_gain_z: 1/s, the same vertically.
        yaw_gain: 1/s, yaw rate per radian of heading error.
        yaw_rate_max: rad/s, top yaw rate.
    """

    speed_xy: float
    speed_up: float
    speed_down: float
    pos_gain: float
    vel_gain: float
    vel_gain_z: float
    yaw_gain: float
    yaw_rate_max: float


def _finite(values, what: str) -> None:
    for v in values:
        if not math.isfinite(v):
            raise SetpointError(f"setpoint dropped: NaN or inf {what}")


def _sane(values, what: str) -> None:
    _finite(values, what)
    if any(abs(v) > SANE_LIMIT for v in values):
        raise SetpointError(f"setpoint dropped: {what} beyond {SANE_LIMIT:g}")


def _per_axis(mask: int, shift: int, vals, what: str) -> tuple[float, float, float]:
    """The axes of ``vals`` that ``mask`` uses (bits ``shift`` ..), NaN for the others;
    SetpointError when a used one is not finite."""
    out = tuple(math.nan if mask & (1 << (shift + i)) else float(v) for i, v in enumerate(vals))
    _finite([v for i, v in enumerate(vals) if not mask & (1 << (shift + i))], what)
    return out


def _enu(vec_ned) -> tuple[float, float, float]:
    """A NED triple with NaN components as ENU (NaN stays NaN)."""
    return tuple(float(v) for v in ned_to_enu(np.asarray(vec_ned, dtype=np.float64)))


def _yaw(mask: int, yaw_ned: float, rate_ned: float, rel_to: float | None):
    """(yaw ENU, yaw rate ENU) of the yaw fields (NaN when ignored); ``rel_to`` is the
    current NED yaw when the yaw is relative (body frames on ArduCopter)."""
    yaw = rate = math.nan
    if not mask & YAW_IGNORE:
        _finite([yaw_ned], "yaw")
        y = float(yaw_ned) + (rel_to or 0.0)
        _, yaw = ned_to_enu(np.zeros(3), yaw=y)
    if not mask & YAW_RATE_IGNORE:
        _finite([rate_ned], "yaw rate")
        rate = -float(rate_ned)
    return yaw, rate


def _ardu_groups(mask: int) -> tuple[bool, bool, bool]:
    """(position, velocity, acceleration) used, ArduCopter's way, or SetpointError."""
    pos, vel, acc = not mask & POS_IGNORE, not mask & VEL_IGNORE, not mask & ACC_IGNORE
    if mask & FORCE_SET and acc:
        raise SetpointError("setpoint dropped: force setpoints unsupported")
    valid = vel or (acc and not pos) or (pos and not acc)
    if not valid:
        raise SetpointError(f"setpoint dropped: type_mask {mask} unsupported")
    return pos, vel, acc


def local_ned_target(
    autopilot: Autopilot,
    frame: int,
    type_mask: int,
    *,
    xyz,
    vxyz,
    axyz,
    yaw: float,
    yaw_rate: float,
    pos_enu,
    yaw_enu: float,
) -> Target:
    """The :class:`Target` of a SET_POSITION_TARGET_LOCAL_NED (fields in its own units:
    m, m/s, m/s^2, rad, rad/s; NED) for a vehicle at ``pos_enu`` (m, local ENU) with
    heading ``yaw_enu`` (rad), read as ``autopilot`` reads it (module docstring)."""
    frame, mask = int(frame), int(type_mask)
    _, yaw_ned = ned_to_enu(np.zeros(3), yaw=yaw_enu)
    here_ned = ned_to_enu(np.asarray(pos_enu, dtype=np.float64))
    if Autopilot(autopilot) is Autopilot.ARDUPILOT:
        if frame not in (LOCAL_NED, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED):
            raise SetpointError(f"setpoint dropped: frame {frame} unsupported")
        use_pos, use_vel, use_acc = _ardu_groups(mask)
        body = frame in (BODY_NED, BODY_OFFSET_NED)
        pos = vel = acc = np.full(3, math.nan)
        if use_pos:
            _finite(xyz, "position")
            pos = np.asarray(xyz, dtype=np.float64)
            if body:
                pos = rotate_xy(pos, yaw_ned)
            if frame != LOCAL_NED:
                pos = pos + here_ned
        if use_vel:
            _sane(vxyz, "velocity")
            vel = np.asarray(vxyz, dtype=np.float64)
            vel = rotate_xy(vel, yaw_ned) if body else vel
        if use_acc:
            _sane(axyz, "acceleration")
            acc = np.asarray(axyz, dtype=np.float64)
            acc = rotate_xy(acc, yaw_ned) if body else acc
        y, r = _yaw(mask, yaw, yaw_rate, yaw_ned if body else None)
        return Target(_enu(pos), _enu(vel), _enu(acc), y, r)
    if frame == LOCAL_NED:
        pos = _per_axis(mask, 0, xyz, "position")
        vel = _per_axis(mask, 3, vxyz, "velocity")
        acc = _per_axis(mask, 6, axyz, "acceleration")
    elif frame == BODY_NED:  # any ignored axis ignores the vector, as PX4 reads it
        pos = vel = acc = _NAN3
        if not mask & VEL_IGNORE:
            _sane(vxyz, "velocity")
            vel = tuple(rotate_xy(vxyz, yaw_ned))
        if not mask & ACC_IGNORE:
            _sane(axyz, "acceleration")
            acc = tuple(rotate_xy(axyz, yaw_ned))
    else:
        raise SetpointError(f"setpoint dropped: frame {frame} unsupported")
    return _px4_target(mask, pos, vel, acc, yaw, yaw_rate)


def _px4_target(mask, pos, vel, acc, yaw, yaw_rate) -> Target:
    used = [v for v in (*pos, *vel, *acc) if not math.isnan(v)]
    if not used:
        raise SetpointError("setpoint dropped: invalid (nothing used)")
    if any(not math.isnan(v) for v in acc) and mask & FORCE_SET:
        raise SetpointError("setpoint dropped: force setpoints unsupported")
    _finite([v for v in pos if not math.isnan(v)], "position")
    _sane([v for v in (*vel, *acc) if not math.isnan(v)], "velocity or acceleration")
    y, r = _yaw(mask, yaw, yaw_rate, None)
    return Target(_enu(pos), _enu(vel), _enu(acc), y, r)


def global_int_target(
    autopilot: Autopilot,
    frame: int,
    type_mask: int,
    *,
    lat_int: int,
    lon_int: int,
    alt: float,
    vxyz,
    axyz,
    yaw: float,
    yaw_rate: float,
    origin: GeoOrigin,
    home_alt_m: float,
) -> Target:
    """The :class:`Target` of a SET_POSITION_TARGET_GLOBAL_INT: latitude and longitude
    in 1e-7 degrees, ``alt`` in m above mean sea level (frames 0, 5) or above home
    (frames 3, 6; home at ``home_alt_m`` m AMSL), velocity and acceleration NED;
    positions become local offsets from ``origin`` (:class:`~.frames.GeoOrigin`)."""
    frame, mask = int(frame), int(type_mask)
    ardu = Autopilot(autopilot) is Autopilot.ARDUPILOT
    if ardu:
        use_pos, use_vel, use_acc = _ardu_groups(mask)
    else:
        use_pos = not mask & POS_IGNORE
    pos = _NAN3
    if use_pos:
        amsl = GLOBAL_AMSL_FRAMES if ardu else (5,)
        rel = GLOBAL_RELATIVE_FRAMES if ardu else (6,)
        if frame in TERRAIN_FRAMES:
            raise SetpointError(f"setpoint dropped: frame {frame} needs terrain data")
        if frame not in amsl + rel:
            raise SetpointError(f"setpoint dropped: frame {frame} unsupported")
        if not (abs(int(lat_int)) <= 900_000_000 and abs(int(lon_int)) <= 1_800_000_000):
            raise SetpointError("setpoint dropped: latitude or longitude out of range")
        _finite([alt], "altitude")
        amsl_m = float(alt) + (home_alt_m if frame in rel else 0.0)
        pos = tuple(origin.to_local_ned(lat_int * 1e-7, lon_int * 1e-7, amsl_m))
        if not all(math.isfinite(v) and abs(v) < 1e7 for v in pos):
            raise SetpointError("setpoint dropped: position out of range")
    if ardu:
        vel = tuple(vxyz) if use_vel else _NAN3
        acc = tuple(axyz) if use_acc else _NAN3
        if use_vel:
            _sane(vel, "velocity")
        if use_acc:
            _sane(acc, "acceleration")
        y, r = _yaw(mask, yaw, yaw_rate, None)
        return Target(_enu(pos), _enu(vel), _enu(acc), y, r)
    vel, acc = _per_axis(mask, 3, vxyz, "velocity"), _per_axis(mask, 6, axyz, "acceleration")
    return _px4_target(mask, pos, vel, acc, yaw, yaw_rate)


_RATES_IGNORE, _THRUST_IGNORE, _ATTITUDE_IGNORE = 0b111, 1 << 6, 1 << 7


def attitude_target(
    autopilot: Autopilot,
    type_mask: int,
    *,
    q,
    body_rates,
    thrust: float,
    use_thrust: bool,
    speed_up: float,
    speed_down: float,
) -> AttitudeTarget:
    """The :class:`AttitudeTarget` of a SET_ATTITUDE_TARGET: quaternion ``q`` (w, x, y,
    z; body FRD to NED), body rates (rad/s), thrust 0-1. ArduCopter reads the thrust as
    a climb rate (0.5 holds the altitude, 1 climbs at ``speed_up``, 0 descends at
    ``speed_down``, m/s) unless ``use_thrust`` (GUID_OPTIONS bit 3); PX4 always as
    thrust. Body-rate-only targets (the attitude ignored) are refused: the X8 model has
    no rate-loop input."""
    mask = int(type_mask)
    rates_used = (~mask) & _RATES_IGNORE
    if mask & _ATTITUDE_IGNORE:
        raise SetpointError("attitude target dropped: body-rate targets unsupported")
    if Autopilot(autopilot) is Autopilot.ARDUPILOT:
        if mask & _THRUST_IGNORE:
            raise SetpointError("attitude target dropped: no thrust")
        if rates_used not in (0, _RATES_IGNORE):
            raise SetpointError("attitude target dropped: some body rates ignored")
    qv = [float(v) for v in q]
    _finite(qv, "quaternion")
    norm = math.sqrt(sum(v * v for v in qv))
    if Autopilot(autopilot) is Autopilot.ARDUPILOT and abs(norm - 1.0) > 1e-3:
        raise SetpointError("attitude target dropped: quaternion not of unit length")
    try:
        roll, pitch, yaw_ned = euler_from_quaternion(qv)
    except ValueError as e:
        raise SetpointError(f"attitude target dropped: {e}") from None
    rate = 0.0
    if rates_used & 0b100:
        _finite([body_rates[2]], "yaw rate")
        rate = -float(body_rates[2])
    phi, theta, psi = x8_attitude_from_ned(roll, pitch, yaw_ned)
    if mask & _THRUST_IGNORE:
        return AttitudeTarget(phi, theta, psi, rate, math.nan, 0.0)
    _finite([thrust], "thrust")
    th = float(thrust)
    if Autopilot(autopilot) is Autopilot.PX4 or use_thrust:
        return AttitudeTarget(phi, theta, psi, rate, min(max(th, 0.0), 1.0), math.nan)
    th = min(max(th, 0.0), 1.0)
    climb = (th - 0.5) * 2.0 * (speed_up if th >= 0.5 else speed_down)
    return AttitudeTarget(phi, theta, psi, rate, math.nan, climb)


def position_target(pos_enu, yaw_enu: float = math.nan) -> Target:
    """A :class:`Target` holding the position ``pos_enu`` (m, local ENU) and, when
    finite, the heading ``yaw_enu`` (rad): what DO_REPOSITION and mission waypoints set."""
    p = tuple(float(v) for v in np.asarray(pos_enu, dtype=np.float64).ravel()[:3])
    return Target(pos=p, yaw=float(yaw_enu))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def guidance_velocity(
    target: Target, pos_enu, vel_enu, yaw_enu: float, *, hold_enu, lim: GuidanceLimits
) -> np.ndarray:
    """(4,) ENU velocity (m/s) and yaw rate (rad/s) that fly ``target`` from position
    ``pos_enu``, velocity ``vel_enu`` and heading ``yaw_enu``; an axis without any target
    holds ``hold_enu``. Per axis: a position gives its velocity feed-forward (or 0) plus
    ``pos_gain`` x error; else a velocity is followed; an acceleration adds
    acceleration / ``vel_gain`` (the velocity loop's P gain, so it produces that
    acceleration) to the current velocity or the velocity target. The result keeps
    the speed limits (:func:`~.safety.limit_velocity`). Heading: ``yaw_gain`` x error
    plus the yaw rate, within ``yaw_rate_max``."""
    p = np.asarray(pos_enu, dtype=np.float64)
    v_now = np.asarray(vel_enu, dtype=np.float64)
    hold = np.asarray(hold_enu, dtype=np.float64)
    out = np.zeros(4)
    gains = (lim.vel_gain, lim.vel_gain, lim.vel_gain_z)
    for i in range(3):
        pt, vt, at = target.pos[i], target.vel[i], target.acc[i]
        if math.isfinite(pt):
            c = (vt if math.isfinite(vt) else 0.0) + lim.pos_gain * (pt - p[i])
        elif math.isfinite(vt):
            c = vt
        elif math.isfinite(at):
            c = v_now[i]
        else:
            c = lim.pos_gain * (hold[i] - p[i])
        if math.isfinite(at):
            c += at / gains[i]
        out[i] = c
    rate = target.yaw_rate if math.isfinite(target.yaw_rate) else 0.0
    if math.isfinite(target.yaw):
        rate += lim.yaw_gain * _wrap(target.yaw - yaw_enu)
    out[3] = min(max(rate, -lim.yaw_rate_max), lim.yaw_rate_max)
    return limit_velocity(out, lim.speed_xy, lim.speed_up, lim.speed_down)
