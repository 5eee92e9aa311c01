"""The adapter's side of the link: connecting, the reader thread and what it parses into
:class:`Telemetry`, COMMAND_LONG with its acknowledgement and resends, the ground
station's heartbeat and the telemetry rates asked for (:class:`LinkClientMixin`, a part of
:class:`~.vehicle.MavlinkVehicle`; docs/mavlink.md, "Links and heartbeats", "State from
the vehicle").
"""

from __future__ import annotations

import math
import struct
import threading
import time
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from ._deps import mavutil
from .frames import ned_to_enu
from .modes import MAV_MODE_FLAG_SAFETY_ARMED, Autopilot, mode_name, param_from_wire

if TYPE_CHECKING:
    from .vehicle import MavlinkVehicle

__all__ = ["LinkParams", "Telemetry", "CommandError", "LinkClientMixin", "RESULT_ACCEPTED"]

# MAVLink numbers used here (common.xml)
_CMD_SET_MESSAGE_INTERVAL = 511
_MAV_TYPE_GCS = 6
_MAV_AUTOPILOT_INVALID = 8
RESULT_ACCEPTED = 0
"""MAV_RESULT_ACCEPTED."""
_RESULT_IN_PROGRESS = 5
_MSG_IDS = {"ATTITUDE": 30, "LOCAL_POSITION_NED": 32, "SYS_STATUS": 1, "GLOBAL_POSITION_INT": 33}
_DATA_STREAMS = {"EXTENDED_STATUS": 2, "POSITION": 6, "EXTRA1": 10}
"""REQUEST_DATA_STREAM ids: SYS_STATUS, LOCAL/GLOBAL position, ATTITUDE."""


class CommandError(RuntimeError):
    """A COMMAND_LONG was refused (its COMMAND_ACK result) or never acknowledged."""


@dataclass(frozen=True)
class LinkParams:
    """Rates and timeouts of the link and the takeoff profile (durations in s of the
    vehicle's clock; see
    :meth:`scaled` for a simulated vehicle running faster than real time).

    Attributes:
        connect_timeout_s: wait for the first autopilot heartbeat.
        ack_timeout_s: wait for one COMMAND_ACK; ``ack_retries`` sends in all, the
            confirmation field counting them (0, 1, 2 ...), as MAVLink's command protocol
            says.
        in_progress_timeout_s: after a COMMAND_ACK MAV_RESULT_IN_PROGRESS, wait this long
            for the final result without resending (a long-running command).
        param_retries: PARAM_REQUEST_READ / PARAM_SET sends in all for a parameter that
            does not come back (a lost packet).
        statustext_keep: how many of the vehicle's STATUSTEXTs :attr:`MavlinkVehicle.statustext`
            keeps.
        param_timeout_s: wait for PARAM_VALUE answers (the thesis' ``recv_match``
            timeout, appendix C "Fetch Parameters from UAV").
        heartbeat_period_s: the ground station's heartbeat, 1 Hz (docs/mavlink.md, "Links and
            heartbeats").
        setpoint_period_s: setpoint stream period while holding or taking off on PX4
            (20 Hz; ArduCopter wants 10-20 Hz, PX4 more than 2 Hz).
        telemetry_rate_hz: LOCAL_POSITION_NED and ATTITUDE rate asked for.
        status_rate_hz: SYS_STATUS rate asked for.
        position_max_age_s: a local position older than this is not valid for arming.
        px4_prestream_s: setpoints streamed before asking PX4 for OFFBOARD.
        mode_timeout_s: wait for the heartbeat to show a commanded mode or arm state.
        prearm_wait_s: how long :meth:`MavlinkVehicle.arm` waits for its pre-arm checks
            to pass before refusing.
        takeoff_timeout_s: wait to reach the takeoff altitude.
        takeoff_tolerance_m: the takeoff is done within this of the altitude.
        takeoff_gain: 1/s, PX4 takeoff: climb rate = gain x altitude error, between
            ``takeoff_min_climb`` (m/s) and the climb clamp.
        land_timeout_s: wait to land and disarm in :meth:`MavlinkVehicle.land`.
        poll_s: longest wait of the reader thread for one message.
        source_system: the ground station's system id (ArduPilot's SYSID_MYGCS, 255).
        source_component: its component id (190, MAV_COMP_ID_MISSIONPLANNER).
    """

    connect_timeout_s: float = 10.0
    ack_timeout_s: float = 1.0
    ack_retries: int = 3
    in_progress_timeout_s: float = 30.0
    param_timeout_s: float = 1.0
    param_retries: int = 3
    statustext_keep: int = 100
    heartbeat_period_s: float = 1.0
    setpoint_period_s: float = 0.05
    telemetry_rate_hz: float = 20.0
    status_rate_hz: float = 2.0
    position_max_age_s: float = 1.0
    px4_prestream_s: float = 1.0
    mode_timeout_s: float = 3.0
    prearm_wait_s: float = 2.0
    takeoff_timeout_s: float = 20.0
    takeoff_tolerance_m: float = 0.1
    takeoff_gain: float = 1.5
    takeoff_min_climb: float = 0.3
    land_timeout_s: float = 30.0
    poll_s: float = 0.01
    source_system: int = 255
    source_component: int = 190

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"LinkParams.{f.name} must be a finite number, got {v!r}")
            if v <= 0:
                raise ValueError(f"LinkParams.{f.name} must be positive, got {v!r}")

    _DURATIONS = (
        "ack_timeout_s",
        "in_progress_timeout_s",
        "param_timeout_s",
        "heartbeat_period_s",
        "setpoint_period_s",
        "position_max_age_s",
        "px4_prestream_s",
        "mode_timeout_s",
        "prearm_wait_s",
        "takeoff_timeout_s",
        "land_timeout_s",
    )

    def scaled(self, time_scale: float) -> LinkParams:
        """A copy with the vehicle-side durations divided and the rates multiplied by
        ``time_scale`` (a simulated vehicle ``time_scale`` times faster than real time)."""
        k = float(time_scale)
        if not (math.isfinite(k) and k > 0):
            raise ValueError(f"time_scale must be a positive number, got {time_scale!r}")
        ch = {n: getattr(self, n) / k for n in self._DURATIONS}
        ch["telemetry_rate_hz"] = self.telemetry_rate_hz * k
        ch["status_rate_hz"] = self.status_rate_hz * k
        return replace(self, **ch)


@dataclass(frozen=True)
class Telemetry:
    """The latest state reported by the vehicle. Times are ``time.monotonic()`` s of
    this machine at reception; ``None`` where no message has arrived yet."""

    heartbeat_time: float | None = None
    armed: bool = False
    mode: str = ""
    custom_mode: int = 0
    system_status: int = 0
    position_enu: np.ndarray | None = None  # (3,) m, arena frame, z up
    velocity_enu: np.ndarray | None = None  # (3,) m/s, arena frame
    position_time: float | None = None
    attitude: np.ndarray | None = None  # (3,) rad: roll, pitch (nose down +), yaw (CCW from east)
    yaw_rate_enu: float = 0.0  # rad/s, CCW
    attitude_time: float | None = None
    battery_percent: float | None = None  # %, -1 when the autopilot does not know
    voltage_v: float | None = None
    sensors_healthy: bool = False
    status_time: float | None = None


class LinkClientMixin:
    """The link of :class:`~.vehicle.MavlinkVehicle`.

    State (set by its ``__init__``): ``conn``, ``autopilot``, ``target_system`` and
    ``target_component`` (the vehicle's ids from its heartbeat), ``_tel`` (the latest
    :class:`Telemetry`, replaced whole by the reader), ``_acks`` (COMMAND_ACK results by
    command), ``_params`` and ``_param_count`` (PARAM_VALUEs), ``statustext``, and the
    reader thread with its locks (``_cond`` notified on every ack and parameter).
    """

    def connect(self) -> MavlinkVehicle:
        """Open the link, wait for an autopilot heartbeat (sending ours meanwhile, so a
        ``udpout`` link is heard), start the reader and ask for telemetry."""
        mu = mavutil()
        self.conn = mu.mavlink_connection(
            self.url,
            baud=self.baud,
            source_system=int(self.link.source_system),
            source_component=int(self.link.source_component),
        )
        deadline = time.monotonic() + self.link.connect_timeout_s
        hb = None
        try:
            while time.monotonic() < deadline:
                self._heartbeat_if_due()
                m = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
                if m is None or m.type == _MAV_TYPE_GCS:
                    continue
                if m.autopilot == _MAV_AUTOPILOT_INVALID:
                    continue
                hb = m
                break
            if hb is None:
                raise TimeoutError(
                    f"no autopilot heartbeat on {self.url} within {self.link.connect_timeout_s:g} s"
                )
            self.autopilot = Autopilot.from_heartbeat(hb.autopilot)
        except BaseException:
            self.conn.close()
            self.conn = None
            raise
        self.target_system = hb.get_srcSystem()
        self.target_component = hb.get_srcComponent()
        self._on_heartbeat(hb, time.monotonic())
        self._stop.clear()
        self._reader = threading.Thread(target=self._read_loop, name="mavlink-reader", daemon=True)
        self._reader.start()
        self.request_telemetry()
        return self

    def close(self) -> None:
        """Stop the reader and close the link (does not land: call :meth:`land` first)."""
        self._stop.set()
        if self._reader is not None:
            self._reader.join(timeout=2.0)
            self._reader = None
        if self.conn is not None:
            self.conn.close()
            self.conn = None

    @property
    def link_ok(self) -> bool:
        """Whether a vehicle heartbeat arrived within ``safety.link_timeout_s``."""
        t = self._tel.heartbeat_time
        return t is not None and time.monotonic() - t <= self.safety.link_timeout_s

    @property
    def telemetry(self) -> Telemetry:
        """The latest :class:`Telemetry` (an immutable snapshot)."""
        return self._tel

    def _send(self, name: str, *args) -> None:
        if self.conn is None:
            raise RuntimeError("the vehicle is not connected")
        with self._send_lock:
            getattr(self.conn.mav, name + "_send")(*args)

    def _heartbeat_if_due(self) -> None:
        now = time.monotonic()
        if now - self._last_hb_sent >= self.link.heartbeat_period_s:
            self._last_hb_sent = now
            self._send("heartbeat", _MAV_TYPE_GCS, _MAV_AUTOPILOT_INVALID, 0, 0, 4)

    def tick(self) -> Telemetry:
        """One pass of the control loop: our heartbeat when due; returns the telemetry.
        Every waiting call runs it, and :meth:`command_velocity` does."""
        self._heartbeat_if_due()
        return self._tel

    def _sleep(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            self.tick()
            left = end - time.monotonic()
            if left <= 0:
                return
            time.sleep(min(left, self.link.poll_s))

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                m = self.conn.recv_match(blocking=True, timeout=self.link.poll_s)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                m = None
            except Exception:  # a malformed frame pymavlink could not decode
                m = None
            now = time.monotonic()
            if m is not None:
                try:
                    self._dispatch(m, now)
                except (AttributeError, TypeError, ValueError, struct.error):
                    pass  # a message with fields we cannot read: ignored
            self._supervise(now)

    def _dispatch(self, m, now: float) -> None:
        t = m.get_type()
        if t == "BAD_DATA" or t.startswith("UNKNOWN"):
            return
        if m.get_srcSystem() != self.target_system:
            return
        if t == "HEARTBEAT":
            if m.get_srcComponent() == self.target_component:
                self._on_heartbeat(m, now)
        elif t == "LOCAL_POSITION_NED":
            pos = ned_to_enu([m.x, m.y, m.z]) + self.origin_enu
            vel = ned_to_enu([m.vx, m.vy, m.vz])
            pos.setflags(write=False)
            vel.setflags(write=False)
            self._tel = replace(self._tel, position_enu=pos, velocity_enu=vel, position_time=now)
        elif t == "ATTITUDE":
            _, yaw, rate = ned_to_enu([0.0, 0.0, 0.0], yaw=m.yaw, yaw_rate=m.yawspeed)
            att = np.array([m.roll, -m.pitch, yaw])  # FRD body angles to the X8's FLU
            att.setflags(write=False)
            self._tel = replace(self._tel, attitude=att, yaw_rate_enu=rate, attitude_time=now)
        elif t == "SYS_STATUS":
            en = m.onboard_control_sensors_enabled & m.onboard_control_sensors_present
            healthy = (en & ~m.onboard_control_sensors_health) == 0
            self._tel = replace(
                self._tel,
                battery_percent=float(m.battery_remaining),
                voltage_v=m.voltage_battery / 1000.0,
                sensors_healthy=bool(healthy),
                status_time=now,
            )
        elif t == "COMMAND_ACK":
            with self._cond:
                c, r = int(m.command), int(m.result)
                old = self._acks.get(c)
                # a late or duplicated IN_PROGRESS never hides the final result
                if not (r == _RESULT_IN_PROGRESS and old is not None and old != r):
                    self._acks[c] = r
                self._cond.notify_all()
        elif t == "STATUSTEXT":
            text = m.text if isinstance(m.text, str) else bytes(m.text).decode("utf-8", "replace")
            self.statustext.append((now, int(m.severity), text.rstrip("\0")))
        elif t == "PARAM_VALUE":
            name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
            name = name.rstrip("\0")
            val = param_from_wire(m.param_value, m.param_type, self.autopilot)
            with self._cond:
                self._params[name] = (val, int(m.param_type))
                self._param_count = int(m.param_count)
                self._cond.notify_all()

    def _on_heartbeat(self, m, now: float) -> None:
        self._tel = replace(
            self._tel,
            heartbeat_time=now,
            armed=bool(m.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
            custom_mode=int(m.custom_mode),
            mode=mode_name(self.autopilot, m.custom_mode),
            system_status=int(m.system_status),
        )
        self._link_lost = False

    def command(self, command: int, *params: float, wait: bool = True) -> int | None:
        """Send COMMAND_LONG ``command`` (params 1-7, missing ones 0) and return the
        COMMAND_ACK result (0 accepted), retrying ``ack_retries`` times with a rising
        confirmation; ``CommandError`` if never acknowledged. After an IN_PROGRESS ack it
        stops resending and waits up to ``in_progress_timeout_s`` for the final result.
        ``wait=False`` sends once."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        if len(p) != 7:
            raise ValueError(f"COMMAND_LONG takes at most 7 parameters, got {len(params)}")
        for confirmation in range(int(self.link.ack_retries)):
            with self._cond:
                self._acks.pop(int(command), None)
            self._send(
                "command_long",
                self.target_system,
                self.target_component,
                int(command),
                confirmation,
                *p,
            )
            if not wait:
                return None
            end = time.monotonic() + self.link.ack_timeout_s
            in_progress = False
            while time.monotonic() < end:
                self.tick()
                self._stream_if_px4()
                with self._cond:
                    r = self._acks.get(int(command))
                    if r is not None and r != _RESULT_IN_PROGRESS:
                        return r
                    if r == _RESULT_IN_PROGRESS and not in_progress:
                        in_progress = True  # the command runs: wait, do not resend
                        end = time.monotonic() + self.link.in_progress_timeout_s
                    self._cond.wait(self.link.poll_s)
            if in_progress:
                raise CommandError(f"command {command} stayed in progress")
        raise CommandError(f"command {command} was not acknowledged")

    def texts_since(self, t: float) -> list[str]:
        """The STATUSTEXTs received since ``time.monotonic()`` ``t``."""
        return [text for when, _, text in list(self.statustext) if when >= t]

    def request_telemetry(self) -> str:
        """Ask for LOCAL_POSITION_NED, ATTITUDE (``telemetry_rate_hz``) and SYS_STATUS
        (``status_rate_hz``) with SET_MESSAGE_INTERVAL; if the autopilot refuses or
        ignores it, with the deprecated REQUEST_DATA_STREAM (docs/mavlink.md, "State from the
        vehicle"). Returns
        ``"message_interval"`` or ``"data_stream"``."""
        rates = {
            "LOCAL_POSITION_NED": self.link.telemetry_rate_hz,
            "ATTITUDE": self.link.telemetry_rate_hz,
            "SYS_STATUS": self.link.status_rate_hz,
        }
        ok = True
        for name, hz in rates.items():
            try:
                r = self.command(_CMD_SET_MESSAGE_INTERVAL, _MSG_IDS[name], 1e6 / hz)
            except CommandError:
                r = None
            ok = ok and r == RESULT_ACCEPTED
            if not ok:
                break
        if ok:
            self.telemetry_method = "message_interval"
            return self.telemetry_method
        for sid, hz in (
            (_DATA_STREAMS["POSITION"], self.link.telemetry_rate_hz),
            (_DATA_STREAMS["EXTRA1"], self.link.telemetry_rate_hz),
            (_DATA_STREAMS["EXTENDED_STATUS"], self.link.status_rate_hz),
        ):
            self._send(
                "request_data_stream",
                self.target_system,
                self.target_component,
                sid,
                max(1, int(round(hz))),
                1,
            )
        self.telemetry_method = "data_stream"
        return self.telemetry_method
