"""Bounds on everything that reaches the simulated vehicle, and the guard that keeps it
inside them (docs/mavlink.md, "Limits of the simulated vehicle").

Pure data and functions (no I/O); :class:`~.sim_vehicle.SimVehicle` applies them:

- :class:`VehicleLimits`: the flight envelope in the vehicle's local ENU frame (the
  arena plus a margin, below the ceiling, above the floor), the top speeds, and the
  constants of the guard;
- :func:`position_problem`, :func:`altitude_problem`: why a target position or a
  takeoff altitude is refused (a COMMAND_ACK DENIED, a dropped setpoint);
- :func:`param_range`, :func:`param_problem`: the range of every parameter of the
  simulated vehicle (PARAM_SET outside it is refused);
- :func:`speed_problem`: DO_CHANGE_SPEED, as a command or a mission item;
- :func:`mission_item_problem`: a mission item whose position, altitude or speed is out
  of bounds (refused at upload with its MAV_MISSION_RESULT);
- :func:`guard_velocity` and :func:`attitude_headed_out`: the last line, whatever target
  is stored: the velocity command toward a bound is limited so that the vehicle stops
  at it, and an attitude target whose stopping point lies beyond a bound is dropped.

Positions are m in the local ENU frame (origin where the vehicle boots, on the floor),
speeds m/s, accelerations m/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ..rules import get_rules
from .modes import Autopilot

__all__ = [
    "VehicleLimits",
    "position_problem",
    "altitude_problem",
    "param_range",
    "param_problem",
    "speed_problem",
    "mission_item_problem",
    "guard_velocity",
    "attitude_headed_out",
    "stopping_distance",
]

_RULES = get_rules()

INVALID_PARAM2, INVALID_PARAM5_X, INVALID_PARAM6_Y, INVALID_PARAM7 = 7, 10, 11, 12
"""MAV_MISSION_RESULT values of an item refused for a bound."""

_NAV_WAYPOINT, _NAV_LAND, _NAV_TAKEOFF, _DO_CHANGE_SPEED = 16, 21, 22, 178
_RELATIVE_FRAMES = (3, 6)


@dataclass(frozen=True)
class VehicleLimits:
    """The simulated vehicle's flight envelope and top speeds (SI units).

    The horizontal envelope is the arena plus ``fence_margin_m`` on every side, placed in
    the vehicle's local frame by where it boots in the arena: by default Mission 7a's
    start, 1 m inside the red edge (``iarc-gym fly`` assumes the vehicle boots there,
    :func:`~iarc_gym.mavlink.real_env.arena_start`); the same fence as the adapter's
    safety layer (:class:`~.safety.SafetyParams`).

    Attributes:
        ceiling_m: m above the local origin, the highest altitude a target may have and
            the vehicle may reach (rules: the 3 m ceiling).
        floor_m: m, the lowest altitude a position target may have (the floor it boots
            on).
        arena_half_size_m: m, half the arena side (rules: 10 m).
        fence_margin_m: m, how far beyond the arena edge the envelope reaches (as
            ``SafetyParams.fence_margin``).
        boot_arena_x_m, boot_arena_y_m: m, where the vehicle boots in the arena frame
            (arena centre at 0, ENU).
        max_speed_xy: m/s, the top horizontal speed any parameter or command may ask (the
            X8's top horizontal command, docs/x8.md).
        max_speed_z: m/s, the top climb or descent rate (PX4's factory MPC_Z_VEL_MAX_UP,
            the larger of the two autopilots' defaults).
        brake_accel: m/s^2, the deceleration the guard plans with (half of what the
            X8's velocity loop can give horizontally, g tan(pi/8) = 4 m/s^2, and
            vertically, 4 m/s^2).
        guard_gain: 1/s, near a bound the allowed speed toward it is at most this times
            the distance (the hold gain of the simulated vehicle).
        guard_lookahead_s: s, an attitude target is dropped when the stopping point of
            the velocity it would reach this much later lies beyond a bound (the hand-over
            to the velocity loop takes about one attitude-loop settling time).
    """

    ceiling_m: float = field(default=_RULES.ceiling)
    floor_m: float = 0.0
    arena_half_size_m: float = field(default=_RULES.half_size)
    fence_margin_m: float = 1.0
    boot_arena_x_m: float = 0.0
    boot_arena_y_m: float = field(default=-(_RULES.half_size - _RULES.uav_start_inset))
    max_speed_xy: float = 6.0
    max_speed_z: float = 3.0
    brake_accel: float = 2.0
    guard_gain: float = 1.5
    guard_lookahead_s: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"VehicleLimits.{f.name} must be a finite number, got {v!r}")
        for name in (
            "ceiling_m",
            "arena_half_size_m",
            "max_speed_xy",
            "max_speed_z",
            "brake_accel",
            "guard_gain",
            "guard_lookahead_s",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"VehicleLimits.{name} must be positive")
        if self.fence_margin_m < 0 or self.floor_m >= self.ceiling_m:
            raise ValueError("VehicleLimits: fence_margin_m >= 0 and floor_m < ceiling_m")
        lim = self.arena_half_size_m
        if abs(self.boot_arena_x_m) > lim or abs(self.boot_arena_y_m) > lim:
            raise ValueError("VehicleLimits: the boot point must lie inside the arena")

    @property
    def low(self) -> np.ndarray:
        """(3,) m, the envelope's lower corner (local ENU; z the floor)."""
        r = self.arena_half_size_m + self.fence_margin_m
        return np.array([-r - self.boot_arena_x_m, -r - self.boot_arena_y_m, self.floor_m])

    @property
    def high(self) -> np.ndarray:
        """(3,) m, the envelope's upper corner (local ENU; z the ceiling)."""
        r = self.arena_half_size_m + self.fence_margin_m
        return np.array([r - self.boot_arena_x_m, r - self.boot_arena_y_m, self.ceiling_m])


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def position_problem(pos_enu, limits: VehicleLimits) -> str | None:
    """Why the target position ``pos_enu`` (m, local ENU; a NaN component is not a
    target and passes) lies outside the envelope, or None; inf is never a position."""
    p = np.asarray(pos_enu, dtype=np.float64).ravel()[:3]
    if np.isinf(p).any():
        return "position not finite"
    lo, hi = limits.low, limits.high
    for i, axis in enumerate("xy"):
        if not math.isnan(p[i]) and not lo[i] <= p[i] <= hi[i]:
            return f"{axis} {_fmt(p[i])} m outside fence"
    if not math.isnan(p[2]):
        return altitude_problem(p[2], limits)
    return None


def altitude_problem(z: float, limits: VehicleLimits) -> str | None:
    """Why the altitude ``z`` (m above the local origin) is refused: not finite, above
    the ceiling or below the floor; None when allowed."""
    z = float(z)
    if not math.isfinite(z):
        return f"altitude {z} not finite"
    if z > limits.ceiling_m:
        return f"alt {_fmt(z)} m above {_fmt(limits.ceiling_m)} m ceiling"
    if z < limits.floor_m:
        return f"alt {_fmt(z)} m below the floor"
    return None


def param_range(personality, name: str, limits: VehicleLimits) -> tuple[float, float] | None:
    """(low, high) of parameter ``name`` of the simulated ``personality``, in its own
    units (docs/mavlink.md, "Parameters of the simulated vehicle"): the autopilot's
    documented range, narrowed to the envelope for the altitudes (``RTL_ALT``,
    ``RTL_RETURN_ALT``, ``MIS_TAKEOFF_ALT`` at most the ceiling), the speeds (at most
    ``max_speed_xy`` / ``max_speed_z``) and radii (at most the envelope's side); None
    for a name the personality does not have."""
    side = 2.0 * (limits.arena_half_size_m + limits.fence_margin_m)
    xy, z, top = limits.max_speed_xy, limits.max_speed_z, limits.ceiling_m
    if name.startswith("RC") and name[-4:] in ("_MIN", "TRIM", "_MAX"):
        return (800.0, 2200.0)
    if Autopilot(personality) is Autopilot.ARDUPILOT:
        table = {
            "SYSID_THISMAV": (1, 255),
            "SYSID_MYGCS": (1, 255),
            "GUID_TIMEOUT": (0.1, 5.0),
            "FS_GCS_ENABLE": (0, 7),
            "FS_GCS_TIMEOUT": (2.0, 120.0),
            "LAND_SPEED": (30, min(200.0, 100.0 * z)),
            "RTL_ALT": (min(30.0, 100.0 * top), 100.0 * top),
            "DISARM_DELAY": (0, 127),
            "ANGLE_MAX": (1000, 8000),
            "RCMAP_ROLL": (1, 16),
            "RCMAP_PITCH": (1, 16),
            "RCMAP_THROTTLE": (1, 16),
            "RCMAP_YAW": (1, 16),
            "WPNAV_SPEED": (20.0, 100.0 * xy),
            "WPNAV_SPEED_UP": (10.0, 100.0 * z),
            "WPNAV_SPEED_DN": (10.0, 100.0 * z),
            "WPNAV_RADIUS": (5.0, 1000.0),
            "CIRCLE_RADIUS": (0.0, 100.0 * side),
            "CIRCLE_RATE": (-90.0, 90.0),
            "GUID_OPTIONS": (0, 2**16 - 1),
            "AUTO_OPTIONS": (0, 2**8 - 1),
            "FENCE_ENABLE": (0, 1),
            "FENCE_ACTION": (0, 7),
            "ARMING_CHECK": (0, 2**31 - 1),
            "BATT_CAPACITY": (0, 1_000_000),
            "SR0_EXT_STAT": (0, 50),
            "SR0_POSITION": (0, 50),
            "SR0_EXTRA1": (0, 50),
            "SR0_EXTRA2": (0, 50),
            "SR0_EXTRA3": (0, 50),
        }
    else:
        table = {
            "MAV_SYS_ID": (1, 255),
            "COM_OF_LOSS_T": (0.0, 60.0),
            "COM_OBL_RC_ACT": (0, 7),
            "NAV_DLL_ACT": (0, 6),
            "COM_DL_LOSS_T": (5, 300),
            "MPC_LAND_SPEED": (0.6, z),
            "RTL_RETURN_ALT": (0.0, top),
            "MIS_TAKEOFF_ALT": (0.0, top),
            "COM_DISARM_LAND": (-1.0, 20.0),
            "COM_DISARM_PRFLT": (-1.0, 20.0),
            "MPC_XY_CRUISE": (min(3.0, xy), xy),
            "MPC_Z_VEL_MAX_UP": (0.5, z),
            "MPC_Z_VEL_MAX_DN": (0.5, z),
            "MPC_YAWRAUTO_MAX": (0.0, 360.0),
            "NAV_ACC_RAD": (0.05, 200.0),
            "NAV_MC_ALT_RAD": (0.05, 200.0),
            "GF_ACTION": (0, 5),
            "COM_ARM_WO_GPS": (0, 2),
        }
    r = table.get(name)
    return None if r is None else (float(r[0]), float(r[1]))


def param_problem(
    personality, name: str, value: float, integer: bool, *, limits: VehicleLimits
) -> str | None:
    """Why ``value`` may not be written to parameter ``name`` (not finite, not a whole
    number for an integer parameter, outside :func:`param_range`), or None."""
    v = float(value)
    if not math.isfinite(v):
        return f"{name} {v} refused"
    if integer and v != round(v):
        return f"{name} {_fmt(v)} refused: not whole"
    r = param_range(personality, name, limits)
    if r is not None and not r[0] <= v <= r[1]:
        return f"{name} {_fmt(v)} refused: {_fmt(r[0])}..{_fmt(r[1])}"
    return None


def speed_problem(kind: int, speed: float, limits: VehicleLimits) -> str | None:
    """Why DO_CHANGE_SPEED's speed ``speed`` (m/s) of speed type ``kind`` (0 airspeed,
    taken as ground speed, 1 ground speed, 2 climb, 3 descent) is refused: another
    type, not finite, or beyond ``max_speed_xy`` / ``max_speed_z``; None when allowed.
    Zero or negative speeds (MAVLink's "no change") are the caller's to read."""
    if kind not in (0, 1, 2, 3):
        return f"speed type {kind} unsupported"
    s = float(speed)
    if not math.isfinite(s):
        return f"speed {s} not finite"
    top = limits.max_speed_xy if kind in (0, 1) else limits.max_speed_z
    if s > top:
        return f"speed {_fmt(s)} m/s above {_fmt(top)} m/s"
    return None


def mission_item_problem(item, item_enu, limits: VehicleLimits) -> tuple[int, str] | None:
    """(MAV_MISSION_RESULT, why) refusing a mission ``item`` (:class:`~.mission.MissionItem`)
    whose local ENU position ``item_enu`` (m, at upload: relative altitudes above the
    home of that moment) lies outside the envelope, or whose speed is out of bounds;
    None when it may be flown. NAV_TAKEOFF climbs where the vehicle is, and NAV_LAND at
    latitude and longitude 0 lands there: only their altitude counts."""
    if item.command == _DO_CHANGE_SPEED:
        s = float(item.params[1])
        if s in (-1.0, 0.0):  # MAVLink: no change
            return None
        if s < 0:
            return INVALID_PARAM2, f"speed {_fmt(s)} m/s refused"
        why = speed_problem(1, s, limits)
        return None if why is None else (INVALID_PARAM2, why)
    if item.command not in (_NAV_WAYPOINT, _NAV_LAND, _NAV_TAKEOFF):
        return None
    p = np.asarray(item_enu, dtype=np.float64)
    here = item.command == _NAV_TAKEOFF or (item.command == _NAV_LAND and item.x == item.y == 0)
    if not here:
        lo, hi = limits.low, limits.high
        if not lo[0] <= p[0] <= hi[0]:
            return INVALID_PARAM6_Y, f"item {item.seq}: east {_fmt(p[0])} m outside fence"
        if not lo[1] <= p[1] <= hi[1]:
            return INVALID_PARAM5_X, f"item {item.seq}: north {_fmt(p[1])} m outside fence"
    if item.command == _NAV_LAND:
        return None  # it descends to the floor whatever its altitude
    why = altitude_problem(p[2], limits)
    return None if why is None else (INVALID_PARAM7, f"item {item.seq}: {why}")


def stopping_distance(speed: float, lag_s: float, limits: VehicleLimits) -> float:
    """m a vehicle moving at ``speed`` (m/s, toward a bound) travels before it stops:
    ``lag_s`` s at that speed (the velocity loop's time constant) plus braking at
    ``brake_accel``."""
    v = max(float(speed), 0.0)
    return v * lag_s + v * v / (2.0 * limits.brake_accel)


def _toward_limit(dist: float, speed: float, lag_s: float, limits: VehicleLimits) -> float:
    """m/s, the largest speed toward a bound ``dist`` m away (negative: beyond it) that
    still stops at it: sqrt(2 a d) on the braking curve and ``guard_gain`` x d near it,
    d shortened by the lag of the velocity loop at the present ``speed``."""
    d = max(dist - max(speed, 0.0) * lag_s, 0.0)
    return min(limits.guard_gain * d, math.sqrt(2.0 * limits.brake_accel * d))


def guard_velocity(cmd, pos_enu, vel_enu, lag_s, *, limits: VehicleLimits) -> np.ndarray:
    """The velocity command ``cmd`` (vx, vy, vz, yaw rate; m/s, rad/s, ENU) after the
    last-line clamp: the horizontal speed at most ``max_speed_xy`` and the vertical at
    most ``max_speed_z``, then on each axis the speed toward each bound of the envelope
    (the floor excepted: the vehicle rests on it) at most what stops there
    (:func:`_toward_limit`; ``lag_s`` (3,) s, the velocity loop's time constant per
    axis). Away from a bound nothing changes; beyond one only a return is allowed."""
    c = np.array(cmd, dtype=np.float64)
    n = float(np.hypot(c[0], c[1]))
    if n > limits.max_speed_xy:
        c[:2] *= limits.max_speed_xy / n
    c[2] = min(max(c[2], -limits.max_speed_z), limits.max_speed_z)
    p = np.asarray(pos_enu, dtype=np.float64)
    v = np.asarray(vel_enu, dtype=np.float64)
    lo, hi = limits.low, limits.high
    for i in range(3):
        up = _toward_limit(hi[i] - p[i], v[i], lag_s[i], limits)
        c[i] = min(c[i], up)
        if i < 2:
            down = _toward_limit(p[i] - lo[i], -v[i], lag_s[i], limits)
            c[i] = max(c[i], -down)
    return c


def attitude_headed_out(pos_enu, vel_enu, accel_enu, lag_s, *, limits: VehicleLimits) -> str | None:
    """Why an attitude target must be dropped now, or None: on some axis the stopping
    point (:func:`stopping_distance`) of the velocity the vehicle reaches
    ``guard_lookahead_s`` s later at acceleration ``accel_enu`` (m/s^2, what the
    target's tilt and thrust give) lies beyond a bound of the envelope (the floor
    excepted)."""
    p = np.asarray(pos_enu, dtype=np.float64)
    v = np.asarray(vel_enu, dtype=np.float64)
    a = np.asarray(accel_enu, dtype=np.float64)
    lo, hi = limits.low, limits.high
    h = limits.guard_lookahead_s
    for i, name in enumerate(("fence", "fence", "ceiling")):
        ahead = v[i] + max(a[i], 0.0) * h
        if p[i] + stopping_distance(ahead, lag_s[i], limits) >= hi[i]:
            return f"attitude target dropped: {name} ahead"
        if i < 2:
            back = -v[i] + max(-a[i], 0.0) * h
            if p[i] - stopping_distance(back, lag_s[i], limits) <= lo[i]:
                return "attitude target dropped: fence ahead"
    return None
