"""The MAVLink mission protocol on the simulated vehicle's side (docs/mavlink.md, "Missions
and fences").

:class:`MissionStore` holds the uploaded plans (mission and fence) and answers the
protocol's messages; it does no I/O itself: each handler returns the messages to send as
``(name, args)`` pairs (``name`` as pymavlink's ``<name>_send``, the target system and
component first).

- upload: MISSION_COUNT, then the vehicle asks for each item with MISSION_REQUEST_INT
  (asking again for an item that does not come within ``retry_s``, up to ``retries``
  times) and ends with MISSION_ACK; the new plan replaces the old one only when complete;
- download: MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT (or the legacy
  MISSION_REQUEST) -> MISSION_ITEM_INT (MISSION_ITEM), ended by the ground station's ack;
- MISSION_CLEAR_ALL empties a plan; MISSION_SET_CURRENT picks the next item (answered
  by MISSION_CURRENT).

ArduPilot keeps home as mission item 0 (uploads carry a placeholder there, downloads
return home): ``home_is_item0``. Items the simulated vehicle cannot fly are refused at
upload (MAV_MISSION_UNSUPPORTED, or UNSUPPORTED_FRAME for their frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .frames import GeoOrigin, ned_to_enu
from .safety import FenceZone

__all__ = ["MissionItem", "MissionStore", "fence_zones", "item_position_enu"]

MISSION, FENCE, RALLY = 0, 1, 2
"""MAV_MISSION_TYPE."""
ACCEPTED, ERROR, UNSUPPORTED_FRAME, UNSUPPORTED, NO_SPACE = 0, 1, 2, 3, 4
INVALID, INVALID_PARAM1, INVALID_SEQUENCE = 5, 6, 13
"""MAV_MISSION_RESULT values used here."""

NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 20, 21, 22
DO_CHANGE_SPEED = 178
"""A "do" item: param2 the speed (m/s) of the waypoints after it (-1 or 0: unchanged)."""
FENCE_RETURN_POINT, FENCE_POLY_IN, FENCE_POLY_OUT, FENCE_CIRCLE_IN, FENCE_CIRCLE_OUT = (
    5000,
    5001,
    5002,
    5003,
    5004,
)
MISSION_COMMANDS = frozenset({NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED})
FENCE_COMMANDS = frozenset({FENCE_POLY_IN, FENCE_POLY_OUT, FENCE_CIRCLE_IN, FENCE_CIRCLE_OUT})
FENCE_COMMANDS |= {FENCE_RETURN_POINT}
AMSL_FRAMES, RELATIVE_FRAMES, MISSION_FRAME = (0, 5), (3, 6), 2
"""MAV_FRAME: GLOBAL(_INT), GLOBAL_RELATIVE_ALT(_INT), MISSION (no position)."""


@dataclass(frozen=True)
class MissionItem:
    """One item of a plan, as MISSION_ITEM_INT carries it: ``x``, ``y`` latitude and
    longitude in 1e-7 degrees, ``z`` altitude m (by ``frame``), ``params`` param1-4."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    params: tuple[float, float, float, float]
    x: int
    y: int
    z: float
    mission_type: int = MISSION


def _check_item(item: MissionItem) -> int:
    """ACCEPTED, or the MAV_MISSION_RESULT that refuses ``item``."""
    allowed = MISSION_COMMANDS if item.mission_type == MISSION else FENCE_COMMANDS
    if item.command not in allowed:
        return UNSUPPORTED
    if item.command == NAV_RTL:
        return ACCEPTED
    if item.command == DO_CHANGE_SPEED:  # no position: any frame (MAVSDK sends MISSION)
        return ACCEPTED if math.isfinite(item.params[1]) else INVALID
    if item.frame not in AMSL_FRAMES + RELATIVE_FRAMES:
        return UNSUPPORTED_FRAME
    if not (abs(item.x) <= 900_000_000 and abs(item.y) <= 1_800_000_000):
        return INVALID
    if not math.isfinite(item.z):
        return INVALID
    p1 = item.params[0]
    if item.command in FENCE_COMMANDS - {FENCE_RETURN_POINT} and not (math.isfinite(p1) and p1 > 0):
        return INVALID_PARAM1  # vertex count or radius
    if item.command in FENCE_COMMANDS - {FENCE_RETURN_POINT} and item.command < 5003:
        if p1 < 3 or p1 != int(p1):
            return INVALID_PARAM1
    return ACCEPTED


def item_position_enu(item: MissionItem, origin: GeoOrigin, home_alt_m: float):
    """(3,) m, the local ENU position of ``item`` (relative altitudes above home at
    ``home_alt_m`` m AMSL)."""
    alt = item.z + (home_alt_m if item.frame in RELATIVE_FRAMES else 0.0)
    return ned_to_enu(origin.to_local_ned(item.x * 1e-7, item.y * 1e-7, alt))


def fence_zones(items, origin: GeoOrigin) -> list[FenceZone]:
    """The :class:`~.safety.FenceZone` list of a fence plan: runs of
    FENCE_POLYGON_VERTEX_* items (param1 vertices each) and FENCE_CIRCLE_* items
    (param1 the radius, m), positions from ``origin``; ``ValueError`` when a polygon's
    run is cut short or its vertex count changes within it."""
    zones, i = [], 0
    items = list(items)
    while i < len(items):
        it = items[i]
        xy = tuple(float(v) for v in item_position_enu(it, origin, origin.alt_m)[:2])
        if it.command in (FENCE_CIRCLE_IN, FENCE_CIRCLE_OUT):
            zones.append(FenceZone(it.command == FENCE_CIRCLE_IN, centre=xy, radius=it.params[0]))
            i += 1
        elif it.command in (FENCE_POLY_IN, FENCE_POLY_OUT):
            n = int(it.params[0])
            run = items[i : i + n]
            if len(run) < n or any(r.command != it.command or r.params[0] != n for r in run):
                raise ValueError(f"fence polygon at item {i} is cut short")
            verts = tuple(
                tuple(float(v) for v in item_position_enu(r, origin, origin.alt_m)[:2]) for r in run
            )
            zones.append(FenceZone(it.command == FENCE_POLY_IN, vertices=verts))
            i += n
        else:
            i += 1  # the return point: not a zone
    return zones


@dataclass
class _Upload:
    mission_type: int
    count: int
    items: list
    peer: tuple[int, int]
    asked_at: float
    tries: int = 0


class MissionStore:
    """The vehicle's plans and the state of a transfer (module docstring).

    Args:
        home_is_item0: ArduPilot's convention (item 0 is home).
        max_items: most items a plan may hold (more: MAV_MISSION_NO_SPACE).
        retry_s: s before an item not received is asked for again.
        retries: how many times, then the upload is abandoned (MAV_MISSION_ERROR).
    """

    def __init__(
        self,
        home_is_item0: bool,
        max_items: int = 700,
        retry_s: float = 1.5,
        retries: int = 5,
    ) -> None:
        self.home_is_item0 = bool(home_is_item0)
        self.max_items = int(max_items)
        self.retry_s = float(retry_s)
        self.retries = int(retries)
        self.plans: dict[int, list[MissionItem]] = {MISSION: [], FENCE: []}
        self.current = 0
        """The mission item flown next (MISSION_CURRENT.seq)."""
        self._upload: _Upload | None = None
        self.changed = 0
        """Counts completed uploads and clears (a plan changed)."""
        self.item_check = None
        """None, or a callable ``item -> (MAV_MISSION_RESULT, why) | None`` that refuses
        an item the protocol takes (the simulated vehicle's bounds, :mod:`.limits`)."""
        self.refused: str | None = None
        """Why the last upload was refused by :attr:`item_check` (None: it was not)."""

    # ------------------------------------------------------------------ helpers
    def mission(self) -> list[MissionItem]:
        """The mission items in flight order (home, item 0 on ArduPilot, included)."""
        return self.plans[MISSION]

    def _ack(self, peer, result: int, mission_type: int):
        return ("mission_ack", (peer[0], peer[1], result, mission_type))

    def _request(self, up: _Upload, now: float):
        up.asked_at = now
        seq = len(up.items)
        return ("mission_request_int", (up.peer[0], up.peer[1], seq, up.mission_type))

    def uploading(self) -> bool:
        """Whether an upload is under way."""
        return self._upload is not None

    # ------------------------------------------------------------------ upload
    def on_count(self, peer, count: int, mission_type: int, now: float) -> list:
        """MISSION_COUNT from ``peer`` (system, component): start an upload."""
        if mission_type not in self.plans:
            return [self._ack(peer, UNSUPPORTED, mission_type)]
        if count > self.max_items or count < 0:
            return [self._ack(peer, NO_SPACE, mission_type)]
        if count == 0:
            self._commit(mission_type, [])
            self._upload = None
            return [self._ack(peer, ACCEPTED, mission_type)]
        self._upload = _Upload(mission_type, int(count), [], tuple(peer), now)
        return [self._request(self._upload, now)]

    def on_item(self, peer, item: MissionItem, now: float) -> list:
        """MISSION_ITEM_INT (or MISSION_ITEM, converted) of an upload."""
        up = self._upload
        if up is None or item.mission_type != up.mission_type:
            return []  # not asked for: ignored, as the autopilots do
        expected = len(up.items)
        if item.seq != expected:
            return [self._request(up, now)] if item.seq > expected else []
        result = ACCEPTED
        self.refused = None
        if not (self.home_is_item0 and up.mission_type == MISSION and item.seq == 0):
            result = _check_item(item)
            if result == ACCEPTED and self.item_check is not None:
                why = self.item_check(item)
                if why is not None:
                    result, self.refused = why
        if result != ACCEPTED:
            self._upload = None
            return [self._ack(peer, result, up.mission_type)]
        up.items.append(item)
        up.tries = 0
        if len(up.items) < up.count:
            return [self._request(up, now)]
        items = up.items
        if up.mission_type == FENCE:
            try:
                fence_zones(items, GeoOrigin(0.0, 0.0, 0.0))
            except ValueError:
                self._upload = None
                return [self._ack(peer, INVALID, up.mission_type)]
        self._upload = None
        self._commit(up.mission_type, items)
        return [self._ack(peer, ACCEPTED, up.mission_type)]

    def _commit(self, mission_type: int, items: list) -> None:
        self.plans[mission_type] = list(items)
        if mission_type == MISSION:
            self.current = 1 if self.home_is_item0 and len(items) > 1 else 0
        self.changed += 1

    def poll(self, now: float) -> list:
        """Ask again for an item that did not come (``retry_s``); abandon the upload
        after ``retries`` tries."""
        up = self._upload
        if up is None or now - up.asked_at < self.retry_s:
            return []
        up.tries += 1
        if up.tries > self.retries:
            self._upload = None
            return [self._ack(up.peer, ERROR, up.mission_type)]
        return [self._request(up, now)]

    # ------------------------------------------------------------------ download
    def on_request_list(self, peer, mission_type: int, home: MissionItem | None) -> list:
        """MISSION_REQUEST_LIST: the plan's size (with home as item 0 on ArduPilot)."""
        if mission_type not in self.plans:
            return [self._ack(peer, UNSUPPORTED, mission_type)]
        n = len(self._download(mission_type, home))
        return [("mission_count", (peer[0], peer[1], n, mission_type))]

    def _download(self, mission_type: int, home: MissionItem | None) -> list[MissionItem]:
        items = self.plans[mission_type]
        if self.home_is_item0 and mission_type == MISSION and home is not None:
            items = [home] + items[1:] if items else [home]
        return items

    def on_request(self, peer, seq: int, mission_type: int, home, *, as_int: bool = True) -> list:
        """MISSION_REQUEST_INT (or MISSION_REQUEST with ``as_int=False``): one item."""
        if mission_type not in self.plans:
            return [self._ack(peer, UNSUPPORTED, mission_type)]
        items = self._download(mission_type, home)
        if not 0 <= seq < len(items):
            return [self._ack(peer, INVALID_SEQUENCE, mission_type)]
        cur = int(mission_type == MISSION and seq == self.current)
        it = replace(items[seq], seq=seq, current=cur)
        if as_int:
            args = (
                peer[0],
                peer[1],
                it.seq,
                it.frame,
                it.command,
                it.current,
                it.autocontinue,
                *it.params,
                it.x,
                it.y,
                it.z,
                mission_type,
            )
            return [("mission_item_int", args)]
        args = (
            peer[0],
            peer[1],
            it.seq,
            it.frame,
            it.command,
            it.current,
            it.autocontinue,
            *it.params,
            it.x * 1e-7,
            it.y * 1e-7,
            it.z,
            mission_type,
        )
        return [("mission_item", args)]

    def on_clear(self, peer, mission_type: int) -> list:
        """MISSION_CLEAR_ALL."""
        if mission_type not in self.plans:
            return [self._ack(peer, UNSUPPORTED, mission_type)]
        self._commit(mission_type, [])
        return [self._ack(peer, ACCEPTED, mission_type)]

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: whether ``seq`` names an item of the mission."""
        first = 1 if self.home_is_item0 else 0
        if not first <= seq < len(self.plans[MISSION]):
            return False
        self.current = int(seq)
        return True
