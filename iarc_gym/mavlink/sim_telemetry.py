"""Telemetry the simulated vehicle sends: its heartbeat, the streams at their rates
(ArduCopter's SR0_ streams, PX4's defaults, SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM),
messages on request, and the battery they report (:class:`TelemetryMixin`, a part of
:class:`~.sim_vehicle.SimVehicle`).

Positions go out in NED (:mod:`.frames`), geodetic ones as flat-earth offsets from the
local origin; SYS_STATUS carries the pre-arm bits, BATTERY_STATUS the discharge model of
:mod:`.battery` (docs/mavlink.md, "Telemetry the simulated vehicle sends").
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..vehicle import X8State
from .battery import battery_current, battery_voltage, drain
from .frames import enu_to_ned, ned_attitude_from_x8, quaternion_from_euler
from .modes import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_AUTOPILOT_PX4,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_GUIDED_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_MODE_FLAG_STABILIZE_ENABLED,
    Autopilot,
    mode_number,
)
from .sim_link import ACCEPTED, FAILED, UNSUPPORTED
from .sim_personality import (
    ARDUCOPTER_STREAMS,
    GUIDED_FLAG_MODES,
    PX4_STREAMS,
    RTL_MODES,
    SW_VERSION,
)

__all__ = ["TelemetryMixin", "MESSAGE_IDS"]

MESSAGE_IDS = dict(
    SYS_STATUS=1,
    SYSTEM_TIME=2,
    GPS_RAW_INT=24,
    ATTITUDE=30,
    ATTITUDE_QUATERNION=31,
    LOCAL_POSITION_NED=32,
    GLOBAL_POSITION_INT=33,
    MISSION_CURRENT=42,
    VFR_HUD=74,
    BATTERY_STATUS=147,
    HOME_POSITION=242,
    EXTENDED_SYS_STATE=245,
)
"""Telemetry the vehicle sends: name -> message id (SET_MESSAGE_INTERVAL, REQUEST_MESSAGE)."""
_MAV_TYPE_OCTOROTOR = 14
_MAV_STATE_STANDBY, _MAV_STATE_ACTIVE = 3, 4
_SENSORS = 1 | 2 | 4 | 8 | 32 | 1024 | 2048 | 4096 | 8192 | 16384 | 32768 | 2097152 | 33554432
"""SYS_STATUS sensor bits: gyro, accel, mag, baro, GPS, angle rate, attitude, yaw, altitude
and xy control, motor outputs, AHRS, battery."""
_PREARM = 268435456
"""SYS_STATUS bit MAV_SYS_STATUS_PREARM_CHECK: healthy when the pre-arm checks pass."""
_GEOFENCE = 1048576
"""SYS_STATUS bit MAV_SYS_STATUS_GEOFENCE (2^20)."""
_NEEDS_POSITION = 32 | 16384 | 2097152
"""Health bits lost without a position estimate: GPS, xy control, AHRS."""
_LANDED, _IN_AIR, _TAKING_OFF, _LANDING = 1, 2, 3, 4
"""EXTENDED_SYS_STATE.landed_state (MAV_LANDED_STATE)."""


class TelemetryMixin:
    """The telemetry of :class:`~.sim_vehicle.SimVehicle`.

    State (:meth:`_init_telemetry`): ``_intervals`` (s between two messages of each kind,
    None: not sent) and ``_next_due`` (s, simulated), ``_next_hb``; the battery:
    ``battery_percent`` (test hook), ``_current_a`` (A), ``_consumed_mah``; ``_home_known``
    (HOME_POSITION announced) and ``_unix_boot_us`` (SYSTEM_TIME's clock at boot).
    """

    def _init_telemetry(self) -> None:
        self.battery_percent = 100.0
        self._current_a = self.battery.avionics_current_a  # A
        self._consumed_mah = 0.0
        self._home_known = False  # HOME_POSITION announced once the position is known
        self._unix_boot_us = int(time.time() * 1e6)  # SYSTEM_TIME's clock at boot
        self._intervals = self._default_intervals()
        self._next_due = {name: 0.0 for name in MESSAGE_IDS}
        self._next_hb = 0.0

    def _announce_home(self) -> None:
        """Home is set once there is a position: announced, as both autopilots announce a
        new home."""
        if not self._home_known and self._has_position():
            self._home_known = True
            self._emit("HOME_POSITION")

    def _drain_battery(self, dt: float) -> None:
        """``dt`` s of the discharge model (:mod:`.battery`) at the present thrust."""
        self._current_a = battery_current(self.battery, self.armed, self._thrust_ratio())
        self.battery_percent = drain(self.battery, self.battery_percent, self._current_a, dt)
        self._consumed_mah += self._current_a * dt / 3.6

    # ------------------------------------------------------------------ rates
    def _default_intervals(self) -> dict[str, float | None]:
        """s between two messages of each kind: PX4's default streams; ArduCopter's from
        its SR0_ stream rates (others only on request)."""
        out: dict[str, float | None] = {name: None for name in MESSAGE_IDS}
        if self.personality is Autopilot.PX4:
            out.update({n: 1.0 / hz for n, hz in PX4_STREAMS.items()})
            return out
        for name, msgs in ARDUCOPTER_STREAMS.values():
            hz = self.param(name)
            for n in msgs:
                out[n] = 1.0 / hz if hz > 0 else None
        return out

    def _cmd_interval(self, msg_id: int, interval_us: float) -> int:
        if not self.p.message_interval_supported and self.personality is Autopilot.ARDUPILOT:
            return UNSUPPORTED
        names = [n for n, i in MESSAGE_IDS.items() if i == msg_id]
        if not names:
            return FAILED
        if interval_us < 0:
            self._intervals[names[0]] = None
        elif interval_us == 0:
            self._intervals[names[0]] = self._default_intervals()[names[0]]
        else:
            self._intervals[names[0]] = interval_us * 1e-6
        self._next_due[names[0]] = self.t
        return ACCEPTED

    def _cmd_request_message(self, msg_id: int) -> int:
        if msg_id == 148:
            # PARAM_FLOAT, MISSION_INT, COMMAND_INT, SET_ATTITUDE_TARGET,
            # SET_POSITION_TARGET_LOCAL_NED and _GLOBAL_INT, MAVLINK2, MISSION_FENCE (not
            # FTP: MAVFTP is answered with a NAK); PX4 also PARAM_ENCODE_BYTEWISE
            caps = 2 | 4 | 8 | 64 | 128 | 256 | 8192 | 16384
            if self.personality is Autopilot.PX4:
                caps |= 16
            major, minor, patch = SW_VERSION[self.personality]
            sw = (major << 24) | (minor << 16) | (patch << 8) | 255  # an official release
            self._send(
                "autopilot_version",
                caps,
                sw,
                0,
                0,
                0,
                [0] * 8,
                [0] * 8,
                [0] * 8,
                0,
                0,
                int(self.p.system_id),
            )
            return ACCEPTED
        names = [n for n, i in MESSAGE_IDS.items() if i == msg_id]
        if not names:
            return FAILED
        self._emit(names[0])
        return ACCEPTED

    def _on_REQUEST_DATA_STREAM(self, m) -> None:
        """ArduCopter's deprecated stream request: sets the stream's SR0_ rate (0 or
        start_stop 0: off), as ArduPilot does. PX4 does not implement it."""
        if self.personality is not Autopilot.ARDUPILOT:
            return
        sid = int(m.req_stream_id)
        ids = list(ARDUCOPTER_STREAMS) if sid == 0 else [sid] if sid in ARDUCOPTER_STREAMS else []
        rate = int(m.req_message_rate) if m.start_stop else 0
        for i in ids:
            name = ARDUCOPTER_STREAMS[i][0]
            self.param_table[name] = (max(0, min(rate, 50)), self.param_table[name][1])
            self._apply_stream(i)

    def _apply_stream(self, stream_id: int) -> None:
        """Set the intervals of a stream's messages from its SR0_ parameter (Hz)."""
        name, msgs = ARDUCOPTER_STREAMS[stream_id]
        hz = self.param(name)
        for n in msgs:
            self._intervals[n] = 1.0 / hz if hz > 0 else None
            self._next_due[n] = self.t

    def _telemetry(self) -> None:
        """What is due this tick: parameters of a list request, the heartbeat, streams."""
        self._send_params_due()
        if self.t >= self._next_hb:
            self._next_hb = self.t + self.p.heartbeat_period_s
            self._heartbeat()
        for name, interval in self._intervals.items():
            if interval is not None and self.t >= self._next_due[name]:
                self._next_due[name] = max(self._next_due[name] + interval, self.t - interval)
                self._emit(name)

    # ------------------------------------------------------------------ messages
    def _heartbeat(self) -> None:
        base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.mode in GUIDED_FLAG_MODES:
            base |= MAV_MODE_FLAG_GUIDED_ENABLED
        if self.armed:
            base |= MAV_MODE_FLAG_SAFETY_ARMED
        ap = (
            MAV_AUTOPILOT_ARDUPILOTMEGA
            if self.personality is Autopilot.ARDUPILOT
            else MAV_AUTOPILOT_PX4
        )
        state = _MAV_STATE_ACTIVE if self.armed else _MAV_STATE_STANDBY
        cm = mode_number(self.personality, self.mode)
        self._send("heartbeat", _MAV_TYPE_OCTOROTOR, ap, base, cm, state)

    def landed_state(self) -> int:
        """EXTENDED_SYS_STATE.landed_state: 1 on the ground, 2 in the air, 3 taking off,
        4 landing."""
        if not (self.armed and self.flying):
            return _LANDED
        if self._takeoff_alt is not None:
            return _TAKING_OFF
        if self._landing_now() and (self.mode not in RTL_MODES or self._rtl_descending):
            return _LANDING
        return _IN_AIR

    def _sys_status_bits(self) -> tuple[int, int, int]:
        """(present, enabled, health) of SYS_STATUS: every sensor healthy with a position
        estimate; without one (or before ``not_ready_s``) GPS, xy control, AHRS and the
        pre-arm check are not. ArduCopter adds its fence (MAV_SYS_STATUS_GEOFENCE, as
        GCS_Common.cpp does): present, enabled with FENCE_ENABLE, healthy unless breached
        (a ground station such as MAVProxy reads a missing health bit as a breach)."""
        present = _SENSORS | _PREARM
        health = present if self._has_position() else present & ~(_NEEDS_POSITION | _PREARM)
        enabled = present
        if self.personality is Autopilot.ARDUPILOT:
            present |= _GEOFENCE
            if self.param("FENCE_ENABLE") != 0:
                enabled |= _GEOFENCE
            if not self._fence_breached:
                health |= _GEOFENCE
        return present, enabled, health

    def _emit(self, name: str) -> None:
        """Send message ``name`` (a key of :data:`MESSAGE_IDS`) of the state now."""
        getattr(self, "_emit_" + name.lower())(int(self.t * 1000) & 0xFFFFFFFF)

    def _attitude_ned(self) -> tuple[float, float, float, tuple[float, float, float]]:
        """Roll, pitch, yaw (rad, NED) and the body rates (rad/s, FRD) of the X8 now."""
        ex = self._extra[0, 0]
        roll, pitch, yaw = ned_attitude_from_x8(ex[X8State.PHI], ex[X8State.THETA], ex[X8State.PSI])
        rates = (float(ex[X8State.P]), -float(ex[X8State.Q]), -float(ex[X8State.R]))
        return roll, pitch, yaw, rates

    def _emit_local_position_ned(self, ms: int) -> None:
        if self._has_position():
            pos_ned, vel_ned = enu_to_ned(self._pos[0, 0]), enu_to_ned(self._vel[0, 0])
            self._send("local_position_ned", ms, *map(float, pos_ned), *map(float, vel_ned))

    def _emit_attitude(self, ms: int) -> None:
        roll, pitch, yaw, rates = self._attitude_ned()
        self._send("attitude", ms, roll, pitch, yaw, *rates)

    def _emit_attitude_quaternion(self, ms: int) -> None:
        roll, pitch, yaw, rates = self._attitude_ned()
        q = quaternion_from_euler(roll, pitch, yaw)
        self._send("attitude_quaternion", ms, *map(float, q), *rates, [0.0] * 4)

    def _emit_sys_status(self, ms: int) -> None:
        present, enabled, health = self._sys_status_bits()
        volt = battery_voltage(self.battery, self.battery_percent, self._current_a)
        self._send(
            "sys_status",
            present,
            enabled,
            health,
            200,
            int(round(volt * 1000)),
            int(self._current_a * 100),
            int(round(self.battery_percent)),
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def _emit_battery_status(self, ms: int) -> None:
        self._battery_status()

    def _emit_global_position_int(self, ms: int) -> None:
        if not self._has_position():
            return
        pos_ned, vel_ned = enu_to_ned(self._pos[0, 0]), enu_to_ned(self._vel[0, 0])
        lat, lon, amsl = self.origin.to_geodetic(pos_ned)
        _, _, yaw, _ = self._attitude_ned()
        self._send(
            "global_position_int",
            ms,
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(amsl * 1000),
            int((-pos_ned[2] - float(self._home_enu[2])) * 1000),
            int(vel_ned[0] * 100),
            int(vel_ned[1] * 100),
            int(vel_ned[2] * 100),
            int(math.degrees(yaw) % 360.0 * 100),
        )

    def _emit_gps_raw_int(self, ms: int) -> None:
        has_pos = self._has_position()
        pos_ned, vel_ned = enu_to_ned(self._pos[0, 0]), enu_to_ned(self._vel[0, 0])
        lat, lon, amsl = self.origin.to_geodetic(pos_ned)
        fix = 3 if has_pos else 1  # 3D fix, or no fix
        speed = math.hypot(vel_ned[0], vel_ned[1])
        cog = math.degrees(math.atan2(vel_ned[1], vel_ned[0])) % 360.0 if speed > 0.1 else 0
        n_sat = int(self.p.gps_satellites) if has_pos else 0
        eph = int(self.p.gps_hdop * 100) if has_pos else 65535
        self._send(
            "gps_raw_int",
            int(self.t * 1e6),
            fix,
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(amsl * 1000),
            eph,
            eph,
            int(speed * 100),
            int(cog * 100) % 36000,
            n_sat,
        )

    def _emit_vfr_hud(self, ms: int) -> None:
        pos_ned, vel_ned = enu_to_ned(self._pos[0, 0]), enu_to_ned(self._vel[0, 0])
        _, _, amsl = self.origin.to_geodetic(pos_ned)
        _, _, yaw, _ = self._attitude_ned()
        speed = float(math.hypot(vel_ned[0], vel_ned[1]))
        xp = self.model.params
        ex = self._extra[0, 0]
        w = ex[X8State.W1 : X8State.W1 + 4] if self.armed else np.zeros(4)
        throttle = int(round(100.0 * float(np.sum(w * w)) / (4.0 * xp.rotor_speed_max**2)))
        heading = int(round(math.degrees(yaw))) % 360
        self._send("vfr_hud", speed, speed, heading, throttle, float(amsl), float(-vel_ned[2]))

    def _emit_system_time(self, ms: int) -> None:
        self._send("system_time", self._unix_boot_us + int(self.t * 1e6), ms)

    def _emit_home_position(self, ms: int) -> None:
        h_ned = enu_to_ned(self._home_enu)
        hlat, hlon, halt = self.origin.to_geodetic(h_ned)
        self._send(
            "home_position",
            int(round(hlat * 1e7)),
            int(round(hlon * 1e7)),
            int(halt * 1000),
            *map(float, h_ned),
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        )

    def _emit_extended_sys_state(self, ms: int) -> None:
        self._send("extended_sys_state", 0, self.landed_state())

    def _emit_mission_current(self, ms: int) -> None:
        self._send("mission_current", min(self.missions.current, 65535))

    def _battery_status(self) -> None:
        """BATTERY_STATUS of the discharge model (:mod:`.battery`): cell voltages (mV; 4
        cells, the rest unused), current (cA), charge used (mAh), charge left (%), the
        time left (s) at the present current and the charge state (1 OK, 2 low below 30%,
        3 critical below 15%)."""
        b = self.battery
        volt = battery_voltage(b, self.battery_percent, self._current_a)
        cell_mv = min(int(round(volt / b.cells * 1000)), 65534)
        cells = [cell_mv] * min(int(b.cells), 10) + [65535] * (10 - min(int(b.cells), 10))
        left_mah = b.capacity_mah * self.battery_percent / 100.0
        time_left = int(left_mah * 3.6 / self._current_a) if self._current_a > 0 else 0
        pct = self.battery_percent
        state = 1 if pct >= 30 else 2 if pct >= 15 else 3
        self._send(
            "battery_status",
            0,
            0,
            1,
            32767,
            cells,
            int(self._current_a * 100),
            int(self._consumed_mah),
            -1,
            int(round(pct)),
            time_left,
            state,
            [0] * 4,
            0,
            0,
        )
