"""The adapter's safety supervisor and pre-arm checks (:class:`SupervisorMixin`, a part of
:class:`~.vehicle.MavlinkVehicle`).

Run by the reader thread on every message: a lost link, a mode taken over, the geofence
and the command watchdog stop the policy's commands; a breach or a silent policy then
gets zero velocity for a hold time and the autopilot's land mode, resent until the
heartbeat shows it (:mod:`.safety`; docs/mavlink.md, "Safety flags").
"""

from __future__ import annotations

import math
import time

import numpy as np

from .modes import control_mode, land_mode
from .safety import ActuationDisabled, SafetyError, SafetyEvent, geofence_breach

__all__ = ["SupervisorMixin"]


class SupervisorMixin:
    """The safety layer of :class:`~.vehicle.MavlinkVehicle`.

    State (set by its ``__init__``): ``events`` (time, :class:`~.safety.SafetyEvent`,
    detail), ``halted`` (the first event, until :meth:`clear_halt`), ``_in_control``,
    ``_fallback_until`` (s, the end of the zero-velocity hold), ``_land_tries``,
    ``_land_sent_at``, ``_last_fallback_sp``, ``_link_lost``.
    """

    def _event(self, kind: SafetyEvent, detail: str) -> None:
        self.events.append((time.monotonic(), kind, detail))
        if self.halted is None:
            self.halted = kind

    def _supervise(self, now: float) -> None:
        tel = self._tel
        if tel.heartbeat_time is not None and not self._link_lost:
            if now - tel.heartbeat_time > self.safety.link_timeout_s:
                self._link_lost = True
                self._in_control = False
                self._event(
                    SafetyEvent.LINK_LOST,
                    f"no heartbeat for {now - tel.heartbeat_time:.1f} s: the autopilot's "
                    "ground-station failsafe takes over",
                )
        if self._in_control and self.halted is None:
            want = control_mode(self.autopilot)
            if tel.mode != want:
                self._in_control = False
                self._event(
                    SafetyEvent.MODE_CHANGED, f"mode changed to {tel.mode}: commanding stopped"
                )
                return
            if tel.position_enu is not None:
                why = geofence_breach(tel.position_enu, self.safety)
                if why is not None:
                    self._start_fallback(SafetyEvent.GEOFENCE, why, self.safety.fence_hold_s)
                    return
            if now - self._last_cmd_time > self.safety.watchdog_s:
                self._start_fallback(
                    SafetyEvent.WATCHDOG,
                    f"no command for {now - self._last_cmd_time:.2f} s",
                    self.safety.watchdog_hold_s,
                )
                return
        if self._fallback_until is not None:
            self._run_fallback(now)

    def _start_fallback(self, kind: SafetyEvent, detail: str, hold_s: float) -> None:
        self._event(kind, detail + ": zero velocity, then land")
        self._fallback_until = time.monotonic() + hold_s
        self._land_tries = 0
        self._land_sent_at = -math.inf

    def _run_fallback(self, now: float) -> None:
        """Zero velocity until ``_fallback_until``, then the land mode, resent every
        ``ack_timeout_s`` (up to ``ack_retries`` times) until the heartbeat shows it."""
        land = land_mode(self.autopilot)
        if self._land_tries == 0 and self._tel.mode != control_mode(self.autopilot):
            self._fallback_until = None  # someone else has the vehicle now
            self._in_control = False
            return
        if now < self._fallback_until:
            if now - self._last_fallback_sp >= self.link.setpoint_period_s:
                self._last_fallback_sp = now
                self._send_setpoint(np.zeros(4))
            return
        self._in_control = False
        if self._tel.mode == land or self._land_tries >= self.link.ack_retries:
            self._fallback_until = None
            return
        if now - self._land_sent_at >= self.link.ack_timeout_s:
            self._land_tries += 1
            self._land_sent_at = now
            self._send_mode(land)

    def clear_halt(self) -> None:
        """Forget a safety halt once the vehicle is disarmed, to fly again."""
        if self._tel.armed:
            raise SafetyError("the vehicle is armed: land and disarm before clearing a halt")
        self.halted = None
        self._fallback_until = None

    def _require_actuation(self, what: str) -> None:
        if not self.allow_actuation:
            raise ActuationDisabled(
                f"{what} would actuate the vehicle; open it with allow_actuation=True"
            )

    def preflight_problems(self) -> list[str]:
        """The adapter's pre-arm checks (docs/mavlink.md, "Safety flags"): a fresh
        heartbeat, a healthy SYS_STATUS, a valid local position, enough battery. Returns
        what failed."""
        tel, now = self._tel, time.monotonic()
        out = []
        if not self.link_ok:
            out.append("no recent heartbeat from the vehicle")
        if tel.status_time is None:
            out.append("no SYS_STATUS received")
        else:
            if not tel.sensors_healthy:
                out.append("SYS_STATUS reports an unhealthy sensor")
            b = tel.battery_percent
            if b is None or b < self.safety.min_battery_percent:
                out.append(f"battery {b}% below {self.safety.min_battery_percent:g}%")
        if tel.position_time is None or now - tel.position_time > self.link.position_max_age_s:
            out.append("no valid local position (LOCAL_POSITION_NED)")
        return out
