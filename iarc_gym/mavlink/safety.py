"""The adapter's safety layer: link checks, command clamps, geofence, watchdog
(docs/mavlink.md, "Safety flags").

Everything here is pure (no I/O): :class:`~iarc_gym.mavlink.vehicle.MavlinkVehicle`
applies it. Commands and positions are in the arena's ENU frame, m and m/s.
"""

from __future__ import annotations

import ipaddress
import math
from dataclasses import dataclass, field, fields, replace
from enum import Enum

import numpy as np

from ..rules import get_rules

__all__ = [
    "SafetyParams",
    "SafetyEvent",
    "SafetyError",
    "ActuationDisabled",
    "is_loopback",
    "check_link",
    "clamp_command",
    "geofence_breach",
    "FenceZone",
    "fence_zones_breach",
    "limit_velocity",
]

_RULES = get_rules()


class SafetyError(RuntimeError):
    """A safety rule refused an action."""


class ActuationDisabled(SafetyError):
    """An actuating call on a vehicle opened without ``allow_actuation=True``."""


class SafetyEvent(str, Enum):
    """Why the adapter stopped passing the policy's commands on."""

    GEOFENCE = "geofence"  # reported position outside the fence: hold, then land
    WATCHDOG = "watchdog"  # no command within the deadline: zero velocity, then land
    MODE_CHANGED = "mode_changed"  # someone else changed the mode: stop commanding
    LINK_LOST = "link_lost"  # no heartbeat from the vehicle: the autopilot's failsafe acts


@dataclass(frozen=True)
class SafetyParams:
    """Limits of the safety layer (SI units; durations in the vehicle's seconds, see
    :meth:`scaled`).

    Attributes:
        max_speed_xy: m/s, horizontal speed clamp (an indoor arena: 2 m/s).
        max_climb_rate: m/s, vertical speed clamp, up or down.
        max_yaw_rate: rad/s, yaw-rate clamp.
        max_delta_speed: m/s, largest change of the velocity command between two
            consecutive commands (per axis group: horizontal vector, vertical).
        max_delta_yaw_rate: rad/s, the same for the yaw rate.
        fence_half_size: m, half the arena side (rules: 10 m).
        fence_margin: m, how far beyond the arena edge the fence lies.
        fence_ceiling: m, highest allowed altitude (rules: the 3 m ceiling).
        fence_hold_s: s, zero velocity after a breach before switching to land.
        watchdog_s: s, deadline for the next command once the policy is in control.
        watchdog_hold_s: s, zero velocity after the watchdog fires before landing.
        link_timeout_s: s without a vehicle heartbeat before the link counts as lost
            (about 5 missed 1 Hz heartbeats, docs/mavlink.md, "Links and heartbeats").
        min_battery_percent: %, lowest SYS_STATUS.battery_remaining to arm.
    """

    max_speed_xy: float = 2.0
    max_climb_rate: float = 1.0
    max_yaw_rate: float = 1.0
    max_delta_speed: float = 0.5
    max_delta_yaw_rate: float = 0.5
    fence_half_size: float = field(default=_RULES.half_size)
    fence_margin: float = 1.0
    fence_ceiling: float = field(default=_RULES.ceiling)
    fence_hold_s: float = 1.0
    watchdog_s: float = 0.5
    watchdog_hold_s: float = 1.0
    link_timeout_s: float = 5.0
    min_battery_percent: float = 30.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"SafetyParams.{f.name} must be a finite number, got {v!r}")
            if v < 0 or (v == 0 and f.name not in ("fence_margin", "min_battery_percent")):
                raise ValueError(f"SafetyParams.{f.name} must be positive, got {v!r}")

    def scaled(self, time_scale: float) -> SafetyParams:
        """A copy whose durations are divided by ``time_scale``: the wall-clock deadlines
        for a simulated vehicle running ``time_scale`` times faster than real time."""
        k = _check_scale(time_scale)
        names = ("fence_hold_s", "watchdog_s", "watchdog_hold_s", "link_timeout_s")
        return replace(self, **{n: getattr(self, n) / k for n in names})


def _check_scale(time_scale) -> float:
    k = float(time_scale)
    if not (math.isfinite(k) and k > 0):
        raise ValueError(f"time_scale must be a positive number, got {time_scale!r}")
    return k


def is_loopback(url: str) -> bool:
    """Whether the pymavlink connection string ``url`` stays on this machine: a
    udp/udpin/udpout/tcp/tcpin address in 127.0.0.0/8 (or ``localhost``). Serial ports,
    remote addresses and 0.0.0.0 (every interface) are not loopback."""
    if not isinstance(url, str) or not url:
        raise TypeError(f"the link must be a pymavlink connection string, got {url!r}")
    scheme, _, rest = url.partition(":")
    if scheme not in ("udp", "udpin", "udpout", "udpbcast", "tcp", "tcpin"):
        return False
    host = rest.rsplit(":", 1)[0] if ":" in rest else rest
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_link(url: str, allow_actuation: bool, allow_non_loopback: bool) -> None:
    """Raise :class:`SafetyError` if actuation is allowed on a link that is not loopback
    without the second flag ``allow_non_loopback`` (docs/mavlink.md, "Safety flags")."""
    if allow_actuation and not allow_non_loopback and not is_loopback(url):
        raise SafetyError(
            f"the link {url!r} is not loopback: actuating a vehicle over it needs "
            "allow_non_loopback=True besides allow_actuation=True"
        )


def clamp_command(cmd, prev, params: SafetyParams) -> np.ndarray:
    """The command (vx, vy, vz, yaw_rate) (m/s, m/s, m/s, rad/s; arena ENU) after the
    clamps: the horizontal speed to ``max_speed_xy``, the climb rate to
    ``max_climb_rate``, the yaw rate to ``max_yaw_rate``, then the change from ``prev``
    (the last command sent) to ``max_delta_speed`` / ``max_delta_yaw_rate``. ``cmd``
    may have 3 entries (yaw rate 0). Raises ``ValueError`` on NaN, inf or a bad shape."""
    c = np.zeros(4)
    a = np.asarray(cmd, dtype=np.float64).ravel()
    if a.shape not in ((3,), (4,)):
        raise ValueError(f"a velocity command has 3 or 4 entries, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"a velocity command must be finite, got {a}")
    c[: a.size] = a
    p = np.zeros(4) if prev is None else np.asarray(prev, dtype=np.float64).ravel()
    c[:2] = _shorten(c[:2], params.max_speed_xy)
    c[2] = np.clip(c[2], -params.max_climb_rate, params.max_climb_rate)
    c[3] = np.clip(c[3], -params.max_yaw_rate, params.max_yaw_rate)
    c[:2] = p[:2] + _shorten(c[:2] - p[:2], params.max_delta_speed)
    c[2] = p[2] + np.clip(c[2] - p[2], -params.max_delta_speed, params.max_delta_speed)
    c[3] = p[3] + np.clip(c[3] - p[3], -params.max_delta_yaw_rate, params.max_delta_yaw_rate)
    return c


def _shorten(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.hypot(v[0], v[1]))
    return v * (limit / n) if n > limit else v


def geofence_breach(pos_enu, params: SafetyParams) -> str | None:
    """Why the arena position ``pos_enu`` (m, z up) is outside the software fence (the
    arena plus ``fence_margin``, below ``fence_ceiling``), or ``None`` inside it."""
    x, y, z = (float(v) for v in np.asarray(pos_enu, dtype=np.float64).ravel()[:3])
    lim = params.fence_half_size + params.fence_margin
    if abs(x) > lim or abs(y) > lim:
        return f"position ({x:.2f}, {y:.2f}) m is outside the fence (|x|, |y| <= {lim:g} m)"
    if z > params.fence_ceiling:
        return f"altitude {z:.2f} m is above the fence ceiling {params.fence_ceiling:g} m"
    return None


@dataclass(frozen=True)
class FenceZone:
    """One zone of an uploaded fence (MAV_MISSION_TYPE_FENCE), in local ENU m: a polygon
    (``vertices`` (N, 2), N >= 3) or a circle (``centre`` (2,), ``radius`` m > 0). An
    inclusion zone must contain the vehicle, an exclusion zone must not."""

    inclusion: bool
    vertices: tuple[tuple[float, float], ...] = ()
    centre: tuple[float, float] | None = None
    radius: float = 0.0

    def __post_init__(self) -> None:
        pts = [v for p in self.vertices for v in p]
        if self.centre is not None:
            pts += list(self.centre) + [self.radius]
        if not all(math.isfinite(v) for v in pts):
            raise ValueError("FenceZone: coordinates must be finite")
        if self.centre is None and len(self.vertices) < 3:
            raise ValueError("FenceZone: a polygon needs at least 3 vertices")
        if self.centre is not None and not self.radius > 0:
            raise ValueError("FenceZone: a circle needs a positive radius")

    def contains(self, xy) -> bool:
        """Whether the point ``xy`` (m, local ENU) lies inside the zone (even-odd rule
        for a polygon)."""
        x, y = float(xy[0]), float(xy[1])
        if self.centre is not None:
            return math.hypot(x - self.centre[0], y - self.centre[1]) <= self.radius
        inside = False
        pts = self.vertices
        for (x1, y1), (x2, y2) in zip(pts, pts[1:] + pts[:1], strict=True):
            if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
                inside = not inside
        return inside


def fence_zones_breach(pos_enu, zones) -> str | None:
    """Why the local position ``pos_enu`` (m) breaks the uploaded fence ``zones``
    (:class:`FenceZone`): outside every inclusion zone (when there is one) or inside an
    exclusion zone; ``None`` when it is allowed. The autopilots combine their zones so:
    inclusion zones as a union, exclusion zones each on its own."""
    xy = np.asarray(pos_enu, dtype=np.float64).ravel()[:2]
    if not np.isfinite(xy).all():
        return "position is not finite"
    inc = [z for z in zones if z.inclusion]
    if inc and not any(z.contains(xy) for z in inc):
        return f"position ({xy[0]:.2f}, {xy[1]:.2f}) m is outside the inclusion fence"
    for z in zones:
        if not z.inclusion and z.contains(xy):
            return f"position ({xy[0]:.2f}, {xy[1]:.2f}) m is inside an exclusion fence"
    return None


def limit_velocity(cmd, max_xy: float, max_up: float, max_down: float) -> np.ndarray:
    """The velocity command (vx, vy, vz[, yaw_rate]) (m/s, rad/s; ENU) with its
    horizontal speed shortened to ``max_xy`` and its climb rate clipped to
    [-``max_down``, ``max_up``] (an autopilot's speed limits); ``ValueError`` on NaN or
    inf."""
    c = np.array(cmd, dtype=np.float64).ravel()
    if c.shape not in ((3,), (4,)) or not np.isfinite(c).all():
        raise ValueError(f"a velocity command has 3 or 4 finite entries, got {c}")
    c[:2] = _shorten(c[:2], max(0.0, max_xy))
    c[2] = np.clip(c[2], -max(0.0, max_down), max(0.0, max_up))
    return c
