"""Missions and fences of the simulated vehicle: the mission protocol on the link, the
mission flown in AUTO / AUTO.MISSION and the uploaded fence enforced
(:class:`MissionsMixin`, a part of :class:`~.sim_vehicle.SimVehicle`).

The protocol's bookkeeping is :class:`~.mission.MissionStore` (an item beyond the
envelope is refused at upload, :func:`~.limits.mission_item_problem`); this part answers
for it on the link and flies the items: NAV_TAKEOFF, NAV_WAYPOINT with its hold time,
NAV_LAND, NAV_RETURN_TO_LAUNCH and DO_CHANGE_SPEED. A fence breach runs ArduCopter's
FENCE_ACTION or PX4's GF_ACTION (:func:`~.safety.fence_zones_breach`; docs/mavlink.md,
"Missions and fences").
"""

from __future__ import annotations

import math

import numpy as np

from .frames import enu_to_ned
from .limits import mission_item_problem
from .mission import (
    DO_CHANGE_SPEED,
    FENCE,
    MISSION,
    NAV_LAND,
    NAV_RTL,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
    MissionStore,
    fence_zones,
    item_position_enu,
)
from .modes import Autopilot
from .safety import fence_zones_breach
from .setpoints import position_target
from .sim_personality import LAND_MODES, PX4_GEOFENCE_MODE

__all__ = ["MissionsMixin"]


class MissionsMixin:
    """Missions and fences of :class:`~.sim_vehicle.SimVehicle`.

    State (:meth:`_init_missions`): ``missions`` (the uploaded plans, a
    :class:`~.mission.MissionStore`), ``_fence`` (the fence's zones) and
    ``_fence_breached``; the flight of the current item: ``_mis_reached_at`` (s),
    ``_mis_climb`` (climbing straight up before the first waypoint), ``_mis_speed`` (m/s,
    a DO_CHANGE_SPEED item's) and ``_auto_landing``.
    """

    def _init_missions(self) -> None:
        self.missions = MissionStore(home_is_item0=self.personality is Autopilot.ARDUPILOT)
        self.missions.item_check = self._mission_item_problem
        self._fence = []  # FenceZone list of the uploaded fence
        self._fence_breached = False
        self._mis_reached_at: float | None = None  # s, the current item was reached
        self._mis_climb = False  # climbing straight up before the first waypoint
        self._mis_speed: float | None = None  # m/s, a DO_CHANGE_SPEED item's speed
        self._auto_landing = False  # a NAV_LAND item descends

    # ------------------------------------------------------------------ the protocol
    def _home_item(self) -> MissionItem:
        lat, lon, alt = self.origin.to_geodetic(enu_to_ned(self._home_enu))
        return MissionItem(
            0,
            0,
            NAV_WAYPOINT,
            0,
            1,
            (0.0, 0.0, 0.0, 0.0),
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            alt,
        )

    def _mission_type(self, m) -> int:
        return int(getattr(m, "mission_type", MISSION))

    def _on_MISSION_COUNT(self, m) -> None:
        if not self._for_me(m):
            return
        before, mt = self.missions.changed, self._mission_type(m)
        out = self.missions.on_count(self._peer(m), int(m.count), mt, self.t)
        if self.missions.changed != before:  # a count of 0 clears the plan
            self._plans_changed(mt)
        self._send_all(out)

    def _item_of(self, m, lat: int, lon: int) -> MissionItem:
        params = (float(m.param1), float(m.param2), float(m.param3), float(m.param4))
        return MissionItem(
            int(m.seq),
            int(m.frame),
            int(m.command),
            int(m.current),
            int(m.autocontinue),
            params,
            lat,
            lon,
            float(m.z),
            self._mission_type(m),
        )

    def _on_MISSION_ITEM_INT(self, m) -> None:
        if self._for_me(m):
            self._store_item(m, self._item_of(m, int(m.x), int(m.y)))

    def _on_MISSION_ITEM(self, m) -> None:
        if not self._for_me(m):
            return
        x, y = float(m.x), float(m.y)
        if not (math.isfinite(x) and math.isfinite(y) and abs(x) <= 90 and abs(y) <= 180):
            x, y = 1e3, 1e3  # out of range: refused as invalid
        self._store_item(m, self._item_of(m, int(round(x * 1e7)), int(round(y * 1e7))))

    def _store_item(self, m, item: MissionItem) -> None:
        before = self.missions.changed
        out = self.missions.on_item(self._peer(m), item, self.t)
        if self.missions.changed != before:
            self._plans_changed(item.mission_type)  # in force when the ack goes out
        if self.missions.refused:
            self._text(f"Mission refused: {self.missions.refused}")
            self.missions.refused = None
        self._send_all(out)

    def _mission_item_problem(self, item: MissionItem) -> tuple[int, str] | None:
        """A mission item beyond the envelope (:func:`~.limits.mission_item_problem`; its
        position from the home of now), refused at upload; fence items are not checked
        (a fence only narrows where the vehicle may fly)."""
        if item.mission_type != MISSION:
            return None
        home_amsl = self.p.home_alt_m + float(self._home_enu[2])
        try:
            pos = item_position_enu(item, self.origin, home_amsl)
        except ValueError:
            pos = np.full(3, math.nan)
        return mission_item_problem(item, pos, self.limits)

    def _plans_changed(self, mission_type: int) -> None:
        if mission_type == FENCE:
            self._fence = fence_zones(self.missions.plans[FENCE], self.origin)
            self._fence_breached = False
        else:
            self._mission_restart()
            self._emit("MISSION_CURRENT")

    def _on_MISSION_REQUEST_LIST(self, m) -> None:
        if self._for_me(m):
            out = self.missions.on_request_list(
                self._peer(m), self._mission_type(m), self._home_item()
            )
            self._send_all(out)

    def _on_MISSION_REQUEST_INT(self, m) -> None:
        if self._for_me(m):
            self._send_all(
                self.missions.on_request(
                    self._peer(m), int(m.seq), self._mission_type(m), self._home_item()
                )
            )

    def _on_MISSION_REQUEST(self, m) -> None:
        if self._for_me(m):
            self._send_all(
                self.missions.on_request(
                    self._peer(m),
                    int(m.seq),
                    self._mission_type(m),
                    self._home_item(),
                    as_int=False,
                )
            )

    def _on_MISSION_CLEAR_ALL(self, m) -> None:
        if self._for_me(m):
            mt = self._mission_type(m)
            out = self.missions.on_clear(self._peer(m), mt)
            if mt in self.missions.plans:
                self._plans_changed(mt)
            self._send_all(out)

    def _on_MISSION_SET_CURRENT(self, m) -> None:
        """MISSION_SET_CURRENT: fly item ``seq`` next; answered with MISSION_CURRENT (an
        item that does not exist: a STATUSTEXT)."""
        if not self._for_me(m):
            return
        if self.missions.set_current(int(m.seq)):
            self._mis_reached_at, self._mis_climb = None, False
            self._auto_landing = False
        else:
            self._text(f"Mission set current failed: no item {int(m.seq)}")
        self._emit("MISSION_CURRENT")

    # ------------------------------------------------------------------ the fence
    def _fence_zones(self) -> list:
        """The uploaded fence's zones in force: on ArduCopter only with FENCE_ENABLE."""
        if self.personality is Autopilot.ARDUPILOT and self.param("FENCE_ENABLE") == 0:
            return []
        return self._fence

    def _check_fence(self) -> None:
        """The uploaded fence, flying: a breach runs :meth:`_fence_action` once (again
        only after the vehicle came back inside)."""
        if self._fence and self.armed and self.flying:
            why = fence_zones_breach(self.position_enu, self._fence_zones())
            if why and not self._fence_breached:
                self._fence_breached = True
                self._fence_action(why)
            elif not why:
                self._fence_breached = False

    def _fence_action(self, why: str) -> None:
        """A fence breach: ArduCopter FENCE_ACTION (0 report, 1 RTL, 2 and others land),
        PX4 GF_ACTION (1 warn, 2 Hold, 3 Return, 5 Land)."""
        if self.personality is Autopilot.ARDUPILOT:
            self._text("Fence Breach", 2)
            action = int(self.param("FENCE_ACTION"))
            if action == 1 and self.mode not in LAND_MODES:
                self._enter_mode("RTL")
            elif action >= 2 and self.mode != "LAND":
                self._enter_mode("LAND")
            return
        self._text("Geofence violated", 2)
        mode = PX4_GEOFENCE_MODE.get(int(self.param("GF_ACTION")))
        if mode is not None and self.mode != mode:
            self._enter_mode(mode)

    # ------------------------------------------------------------------ the mission flown
    def _mission_problem(self) -> str | None:
        """Why the uploaded mission cannot be flown from here (AUTO refused), or None."""
        items = self.missions.mission()
        first = 1 if self.personality is Autopilot.ARDUPILOT else 0
        if len(items) <= first:
            return "Auto: no mission" if first else "Mission rejected: no valid mission"
        if not first <= self.missions.current < len(items):
            self.missions.current = first  # a finished mission starts again
        cur = self.missions.current
        if (
            self.personality is Autopilot.ARDUPILOT
            and self.armed
            and not self.flying
            and items[cur].command != NAV_TAKEOFF
        ):
            return "Auto: Missing Takeoff Cmd"
        return None

    def _mission_restart(self, keep_speed: bool = False) -> None:
        """Fly the current item from its start (``keep_speed``: the mission's
        DO_CHANGE_SPEED stays, as when moving on to the next item)."""
        self._mis_reached_at, self._mis_climb, self._auto_landing = None, False, False
        if not keep_speed:
            self._mis_speed = None
        self._rtl_phase, self._rtl_descending = 0, False

    def _mission_advance(self) -> None:
        """The current item is done: MISSION_ITEM_REACHED was sent; go to the next one,
        or, after the last, hold (ArduCopter, in AUTO) or switch to AUTO.LOITER (PX4)."""
        items = self.missions.mission()
        self._mission_restart(keep_speed=True)
        if self.missions.current + 1 < len(items):
            self.missions.current += 1
            self._emit("MISSION_CURRENT")
            return
        self.missions.current = len(items)  # done
        self._hold = self.position_enu
        if self.personality is Autopilot.PX4:
            self._enter_mode("AUTO.LOITER")

    def _mission_command(self, pos: np.ndarray, out: np.ndarray) -> np.ndarray:
        """AUTO / AUTO.MISSION: fly the current item (NAV_TAKEOFF, NAV_WAYPOINT with its
        hold time param1, NAV_LAND at its position or here, NAV_RETURN_TO_LAUNCH). On the
        floor a waypoint first climbs straight to its altitude."""
        items = self.missions.mission()
        seq = self.missions.current
        if not self.armed or seq >= len(items):
            return out  # nothing (left) to fly: hold
        it = items[seq]
        home_amsl = self.p.home_alt_m + float(self._home_enu[2])
        if it.command == DO_CHANGE_SPEED:  # a "do" item: done at once
            speed = it.params[1]
            if speed > 0:
                self._mis_speed = float(speed)
            if self.personality is Autopilot.PX4:  # PX4 reports every item, ArduPilot
                self._send("mission_item_reached", seq)  # only navigation items
            self._mission_advance()
            return out
        if it.command == NAV_RTL:
            if not self._rtl_descending:
                return self._return_home(pos, out)
            self._auto_landing = True
            out[2] = -self._land_speed()
            return out
        goal = item_position_enu(it, self.origin, home_amsl) if it.frame != 2 else pos.copy()
        if it.command == NAV_TAKEOFF or (not self.flying and it.command == NAV_WAYPOINT):
            alt = max(goal[2], float(self._home_enu[2]) + self.p.airborne_altitude_m * 2)
            if self._takeoff_alt is None and not self._mis_climb:
                self._takeoff_alt, self._mis_climb = alt, True
                self.flying = True
            if self._takeoff_alt is not None:
                return self._climb(pos, out, None)
            if it.command == NAV_TAKEOFF:
                self._send("mission_item_reached", seq)
                self._mission_advance()
                return out
        if it.command == NAV_LAND:
            if it.x == 0 and it.y == 0:
                goal[:2] = pos[:2]
            far = np.hypot(*(goal[:2] - pos[:2])) > self.p.rtl_home_radius_m
            if far and not self._auto_landing:
                return self._guide(position_target([goal[0], goal[1], pos[2]]), pos)
            self._auto_landing = True
            self._hold = np.array([goal[0], goal[1], pos[2]])
            out[:] = 0.0
            out[:2] = self.p.hold_gain * (goal[:2] - pos[:2])
            out[2] = -self._land_speed()
            return out
        # NAV_WAYPOINT
        cmd = self._guide(position_target(goal), pos)
        if self._mis_reached_at is None and self._reached(goal, pos, it):
            self._mis_reached_at = self.t
            self._send("mission_item_reached", seq)
        hold_s = it.params[0] if math.isfinite(it.params[0]) and it.params[0] > 0 else 0.0
        if self._mis_reached_at is not None and self.t - self._mis_reached_at >= hold_s:
            self._mission_advance()
        return cmd

    def _reached(self, goal: np.ndarray, pos: np.ndarray, it: MissionItem) -> bool:
        """A waypoint is reached: ArduCopter within WPNAV_RADIUS (3D); PX4 within the
        item's param2 (or NAV_ACC_RAD) horizontally and NAV_MC_ALT_RAD vertically."""
        if self.personality is Autopilot.ARDUPILOT:
            return float(np.linalg.norm(goal - pos)) <= self.param("WPNAV_RADIUS") / 100.0
        r = it.params[1] if math.isfinite(it.params[1]) and it.params[1] > 0 else None
        r = r or self.param("NAV_ACC_RAD")
        dz = abs(goal[2] - pos[2])
        return float(np.hypot(*(goal[:2] - pos[:2]))) <= r and dz <= self.param("NAV_MC_ALT_RAD")
