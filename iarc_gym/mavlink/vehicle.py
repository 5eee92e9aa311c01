"""A real (or simulated) multicopter over MAVLink, in the suite's arena ENU frame.

:class:`MavlinkVehicle` opens any link that pymavlink's ``mavlink_connection`` takes
(``udpin:``, ``udpout:``, ``udp:``, ``tcp:``, a serial port with ``baud``), identifies
ArduPilot or PX4 from the heartbeat and flies in velocity control: GUIDED on ArduCopter,
OFFBOARD on PX4 (docs/mavlink.md, "Velocity control in guided flight").

Threads: a reader thread receives every message, keeps the latest telemetry and runs the
safety supervisor (geofence, watchdog, mode taken over, lost link; :mod:`.safety`). The
ground station's own HEARTBEAT is sent only by :meth:`MavlinkVehicle.tick`, which every
call of the control loop runs (:meth:`command_velocity`, the waits of :meth:`arm`,
:meth:`takeoff` ...): a stalled controller stops the heartbeat and looks like a lost link
to the autopilot (docs/mavlink.md, "Links and heartbeats").

Frames: the vehicle's LOCAL_POSITION_NED is relative to its local origin; the arena
position is ``ned_to_enu(local) + origin_enu``, with the local axes aligned to the arena's
(north = arena +y). :mod:`.frames` holds the only ENU/NED conversion.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from collections import deque
from dataclasses import dataclass, fields, replace

import numpy as np

from ._deps import mavutil
from .frames import enu_to_ned, ned_to_enu
from .modes import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_PARAM_TYPE_REAL32,
    PX4_MODES,
    Autopilot,
    control_mode,
    land_mode,
    mode_name,
    mode_number,
    param_from_wire,
    param_to_wire,
)
from .safety import (
    ActuationDisabled,
    SafetyError,
    SafetyEvent,
    SafetyParams,
    check_link,
    clamp_command,
    geofence_breach,
)

__all__ = [
    "MavlinkVehicle",
    "LinkParams",
    "Telemetry",
    "ArmingError",
    "CommandError",
    "rc_pwm",
    "VELOCITY_ONLY_MASK",
    "VELOCITY_YAW_RATE_MASK",
]

VELOCITY_ONLY_MASK = 0b110111000111
"""SET_POSITION_TARGET_LOCAL_NED type_mask: ignore all but vx, vy, vz (3527)."""
VELOCITY_YAW_RATE_MASK = 1479
"""The same, also using yaw_rate (docs/mavlink.md, "Velocity control in guided flight")."""

# MAVLink numbers used here (common.xml)
_CMD_DO_SET_MODE = 176
_CMD_ARM_DISARM = 400
_CMD_NAV_TAKEOFF = 22
_CMD_SET_MESSAGE_INTERVAL = 511
_MAV_FRAME_LOCAL_NED = 1
_MAV_TYPE_GCS = 6
_MAV_AUTOPILOT_INVALID = 8
_RESULT_ACCEPTED = 0
_RESULT_IN_PROGRESS = 5
_UINT16_MAX = 65535
_MSG_IDS = {"ATTITUDE": 30, "LOCAL_POSITION_NED": 32, "SYS_STATUS": 1, "GLOBAL_POSITION_INT": 33}
_DATA_STREAMS = {"EXTENDED_STATUS": 2, "POSITION": 6, "EXTRA1": 10}
"""REQUEST_DATA_STREAM ids: SYS_STATUS, LOCAL/GLOBAL position, ATTITUDE."""


class CommandError(RuntimeError):
    """A COMMAND_LONG was refused (its COMMAND_ACK result) or never acknowledged."""


class ArmingError(SafetyError):
    """Arming refused: a pre-arm check of the adapter failed, or the autopilot said no."""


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


def rc_pwm(value: float, rc_min: float, rc_trim: float, rc_max: float) -> int:
    """PWM (us) of a stick ``value`` in [-1, 1]: linear from ``rc_min`` through
    ``rc_trim`` (0) to ``rc_max``, the thesis' mapping (chapter 5, "Control Software")
    from the RCn_MIN / RCn_TRIM / RCn_MAX parameters. Values are clipped to [-1, 1]."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"an RC stick value must be finite, got {value!r}")
    if not rc_min <= rc_trim <= rc_max or rc_min >= rc_max:
        raise ValueError(f"need RC min <= trim <= max, got {rc_min}, {rc_trim}, {rc_max}")
    v = min(1.0, max(-1.0, v))
    span = (rc_max - rc_trim) if v >= 0 else (rc_trim - rc_min)
    return int(round(rc_trim + v * span))


class MavlinkVehicle:
    """A vehicle behind a MAVLink link, flown by world-frame velocity commands.

    Args:
        url: a pymavlink connection string (``udpin:127.0.0.1:14550``,
            ``udpout:127.0.0.1:14551``, ``tcp:127.0.0.1:5760``, ``/dev/ttyUSB0`` ...).
        allow_actuation: without it every call that could move the vehicle (mode, arm,
            takeoff, setpoints, land, disarm, RC override, parameter writes) raises
            :class:`~iarc_gym.mavlink.safety.ActuationDisabled`.
        allow_non_loopback: the second flag that actuation over a link that is not
            loopback needs (serial ports, remote addresses).
        baud: serial baud rate (57600 for the thesis' 915 MHz radios).
        link: :class:`LinkParams`.
        safety: :class:`~iarc_gym.mavlink.safety.SafetyParams`.
        origin_enu: (3,) m, the arena position of the vehicle's local origin.
        connect: open the link now (else call :meth:`connect`).

    Raises :class:`~iarc_gym.mavlink.safety.SafetyError` for a refused link and
    ``TimeoutError`` when no autopilot heartbeat arrives in ``connect_timeout_s``.
    """

    def __init__(
        self,
        url: str,
        *,
        allow_actuation: bool = False,
        allow_non_loopback: bool = False,
        baud: int = 57600,
        link: LinkParams | None = None,
        safety: SafetyParams | None = None,
        origin_enu=(0.0, 0.0, 0.0),
        connect: bool = True,
    ) -> None:
        if not isinstance(url, str) or not url:
            raise TypeError(f"url must be a pymavlink connection string, got {url!r}")
        check_link(url, bool(allow_actuation), bool(allow_non_loopback))
        self.url = url
        self.allow_actuation = bool(allow_actuation)
        self.baud = int(baud)
        self.link = link or LinkParams()
        self.safety = safety or SafetyParams()
        if not isinstance(self.link, LinkParams) or not isinstance(self.safety, SafetyParams):
            raise TypeError("link must be a LinkParams and safety a SafetyParams")
        o = np.asarray(origin_enu, dtype=np.float64)
        if o.shape != (3,) or not np.isfinite(o).all():
            raise ValueError(f"origin_enu must be 3 finite numbers (m), got {origin_enu!r}")
        self.origin_enu = o
        self.conn = None
        self.autopilot: Autopilot | None = None
        self.target_system = 0
        self.target_component = 0
        self.telemetry_method = ""
        self.events: list[tuple[float, SafetyEvent, str]] = []
        self.statustext: deque[tuple[float, int, str]] = deque(
            maxlen=int(self.link.statustext_keep)
        )
        """The vehicle's latest STATUSTEXTs: (``time.monotonic()`` s, MAV_SEVERITY, text)."""
        self.halted: SafetyEvent | None = None
        self._tel = Telemetry()
        self._lock = threading.RLock()
        self._send_lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._acks: dict[int, int] = {}
        self._params: dict[str, tuple[float, int]] = {}
        self._param_count = -1
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None
        self._last_hb_sent = -math.inf
        self._last_cmd = np.zeros(4)
        self._last_cmd_time = -math.inf
        self._in_control = False
        self._fallback_until: float | None = None
        self._land_tries = 0
        self._land_sent_at = -math.inf
        self._last_fallback_sp = -math.inf
        self._link_lost = False
        self.setpoints_sent = 0
        self._in_stream = False  # PX4: keep streaming _last_cmd while waiting
        self._last_stream = -math.inf
        self._rc = None
        self._t0 = time.monotonic()
        if connect:
            self.connect()

    # ------------------------------------------------------------------ link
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

    def __enter__(self) -> MavlinkVehicle:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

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

    # ------------------------------------------------------------------ reception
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

    # ------------------------------------------------------------------ safety supervisor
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

    # ------------------------------------------------------------------ commands
    def _require_actuation(self, what: str) -> None:
        if not self.allow_actuation:
            raise ActuationDisabled(
                f"{what} would actuate the vehicle; open it with allow_actuation=True"
            )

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

    def _send_mode(self, name: str) -> None:
        p = self._mode_params(name)
        self.command(_CMD_DO_SET_MODE, *p, wait=False)

    def _mode_params(self, name: str) -> tuple[float, ...]:
        flag = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        mode_number(self.autopilot, name)  # ValueError for a mode the autopilot lacks
        if self.autopilot is Autopilot.PX4:
            main, sub = PX4_MODES[name]
            return (flag, main, sub)
        return (flag, mode_number(self.autopilot, name))

    def set_mode(self, name: str) -> None:
        """Switch to mode ``name`` (see :mod:`.modes`) with DO_SET_MODE, check the
        COMMAND_ACK and wait for the heartbeat to show it."""
        self._require_actuation("set_mode")
        r = self.command(_CMD_DO_SET_MODE, *self._mode_params(name))
        if r != _RESULT_ACCEPTED:
            raise CommandError(f"mode {name} refused (MAV_RESULT {r})")
        self._wait(lambda t: t.mode == name, f"mode {name}", self.link.mode_timeout_s)

    def _wait(self, pred, what: str, timeout: float) -> Telemetry:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            tel = self.tick()
            if pred(tel):
                return tel
            if self.halted is not None:
                raise SafetyError(f"waiting for {what}: halted by {self.halted.value}")
            self._stream_if_px4()
            time.sleep(self.link.poll_s)
        raise TimeoutError(f"{what} not reached within {timeout:g} s")

    def _stream_if_px4(self) -> None:
        if self.autopilot is Autopilot.PX4 and self._in_stream:
            if time.monotonic() - self._last_stream >= self.link.setpoint_period_s:
                self._last_stream = time.monotonic()
                self._send_setpoint(self._last_cmd)

    def set_control_mode(self) -> None:
        """Enter velocity control: GUIDED (ArduCopter) or OFFBOARD (PX4). For PX4 zero
        setpoints stream for ``px4_prestream_s`` first and keep streaming (docs/mavlink.md,
        "Velocity control in guided flight")."""
        self._require_actuation("set_control_mode")
        if self.autopilot is Autopilot.PX4:
            self._in_stream = True
            self._last_cmd = np.zeros(4)
            end = time.monotonic() + self.link.px4_prestream_s
            while time.monotonic() < end:
                self.tick()
                self._stream_if_px4()
                time.sleep(self.link.poll_s)
        self.set_mode(control_mode(self.autopilot))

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

    def arm(self) -> None:
        """Arm once the pre-arm checks of :meth:`preflight_problems` pass (waiting up to
        ``prearm_wait_s``); the autopilot's own checks run too: the force-arm value is
        never sent. ``ArmingError`` when refused. On PX4 call it right after
        :meth:`set_control_mode`, whose setpoint stream it continues."""
        self._require_actuation("arm")
        if self.halted is not None:
            raise SafetyError(f"halted by {self.halted.value}; clear_halt() after landing")
        end = time.monotonic() + self.link.prearm_wait_s
        while (problems := self.preflight_problems()) and time.monotonic() < end:
            self.tick()
            self._stream_if_px4()
            time.sleep(self.link.poll_s)
        if problems:
            raise ArmingError("pre-arm checks failed: " + "; ".join(problems))
        sent = time.monotonic()
        r = self.command(_CMD_ARM_DISARM, 1.0, 0.0)
        if r != _RESULT_ACCEPTED:
            self._sleep(self.link.ack_timeout_s / 4)  # its STATUSTEXT may follow the ack
            why = "; ".join(self.texts_since(sent))
            raise ArmingError(
                f"the autopilot refused to arm (MAV_RESULT {r})" + (f": {why}" if why else "")
            )
        self._wait(lambda t: t.armed, "armed", self.link.mode_timeout_s)

    def disarm(self) -> None:
        """Disarm (no force: an autopilot refuses while flying)."""
        self._require_actuation("disarm")
        r = self.command(_CMD_ARM_DISARM, 0.0, 0.0)
        if r != _RESULT_ACCEPTED:
            raise CommandError(f"the autopilot refused to disarm (MAV_RESULT {r})")
        self._in_stream = False
        self._wait(lambda t: not t.armed, "disarmed", self.link.mode_timeout_s)

    def takeoff(self, altitude: float, climb_rate: float | None = None) -> Telemetry:
        """Climb to ``altitude`` m (arena z) and hand control to the policy. ArduCopter:
        MAV_CMD_NAV_TAKEOFF (param7, relative altitude) right after arming. PX4: an
        upward velocity stream in OFFBOARD. Starts the watchdog."""
        self._require_actuation("takeoff")
        alt = float(altitude)
        if not (math.isfinite(alt) and 0 < alt < self.safety.fence_ceiling):
            raise ValueError(
                f"takeoff altitude must be in (0, {self.safety.fence_ceiling:g}) m, got {altitude}"
            )
        tol = self.link.takeoff_tolerance_m
        if self.autopilot is Autopilot.ARDUPILOT:
            r = self.command(_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt - self.origin_enu[2])
            if r != _RESULT_ACCEPTED:
                raise CommandError(f"takeoff refused (MAV_RESULT {r})")
            tel = self._wait(
                lambda t: t.position_enu is not None and t.position_enu[2] >= alt - tol,
                f"altitude {alt:g} m",
                self.link.takeoff_timeout_s,
            )
        else:
            rate = self.safety.max_climb_rate if climb_rate is None else float(climb_rate)
            end = time.monotonic() + self.link.takeoff_timeout_s
            while True:
                tel = self.tick()
                z = None if tel.position_enu is None else tel.position_enu[2]
                if z is not None and z >= alt - tol:
                    break
                if time.monotonic() > end:
                    raise TimeoutError(f"altitude {alt:g} m not reached")
                if self.halted is not None:
                    raise SafetyError(f"takeoff halted by {self.halted.value}")
                lk = self.link
                vz = (
                    rate
                    if z is None
                    else min(rate, max(lk.takeoff_min_climb, lk.takeoff_gain * (alt - z)))
                )
                self._last_cmd = np.array([0.0, 0.0, vz, 0.0])
                self._stream_if_px4()
                time.sleep(self.link.poll_s)
            self._last_cmd = np.zeros(4)
            self._send_setpoint(self._last_cmd)
        self._last_cmd = np.zeros(4)
        self._last_cmd_time = time.monotonic()
        self._in_stream = False
        self._in_control = True
        return tel

    def _send_setpoint(self, cmd_enu: np.ndarray) -> None:
        v_ned, _, rate = enu_to_ned(cmd_enu[:3], yaw=0.0, yaw_rate=cmd_enu[3])
        mask = VELOCITY_YAW_RATE_MASK if cmd_enu[3] != 0.0 else VELOCITY_ONLY_MASK
        ms = int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF
        self._send(
            "set_position_target_local_ned",
            ms,
            self.target_system,
            self.target_component,
            _MAV_FRAME_LOCAL_NED,
            mask,
            0.0,
            0.0,
            0.0,
            float(v_ned[0]),
            float(v_ned[1]),
            float(v_ned[2]),
            0.0,
            0.0,
            0.0,
            0.0,
            float(rate),
        )
        self.setpoints_sent += 1

    @property
    def in_control(self) -> bool:
        """Whether the policy's commands are being passed on (after :meth:`takeoff`,
        until a safety event or :meth:`land`)."""
        return self._in_control and self.halted is None

    def command_velocity(self, vel_enu) -> np.ndarray | None:
        """Pass the policy's velocity (vx, vy, vz[, yaw_rate]) (m/s, rad/s; arena ENU) on
        as one SET_POSITION_TARGET_LOCAL_NED, after the clamps of
        :func:`~iarc_gym.mavlink.safety.clamp_command`; feeds the watchdog and runs
        :meth:`tick`. Returns the command sent, or ``None`` when a safety event has
        stopped commanding (see :attr:`halted`) or control was never handed over."""
        self._require_actuation("command_velocity")
        self.tick()
        cmd = clamp_command(vel_enu, self._last_cmd, self.safety)
        if not self.in_control:
            return None
        self._last_cmd = cmd
        self._last_cmd_time = time.monotonic()
        self._send_setpoint(cmd)
        return cmd

    def land(self, wait: bool = True) -> None:
        """Stop commanding and switch to the autopilot's land mode; with ``wait`` block
        until it has landed and disarmed itself (``land_timeout_s``)."""
        self._require_actuation("land")
        self._in_control = False
        self._in_stream = False
        name = land_mode(self.autopilot)
        if self._tel.mode != name:
            r = self.command(_CMD_DO_SET_MODE, *self._mode_params(name))
            if r != _RESULT_ACCEPTED:
                raise CommandError(f"land refused (MAV_RESULT {r})")
        if wait:
            end = time.monotonic() + self.link.land_timeout_s
            while time.monotonic() < end:
                if not self.tick().armed:
                    return
                time.sleep(self.link.poll_s)
            raise TimeoutError("the vehicle did not land and disarm in time")

    # ------------------------------------------------------------------ telemetry rates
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
            ok = ok and r == _RESULT_ACCEPTED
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

    # ------------------------------------------------------------------ parameters
    def get_params(self, names, timeout: float | None = None) -> dict[str, float | None]:
        """Fetch parameters by name: every PARAM_REQUEST_READ first, then the answers
        until all came or ``timeout`` (default ``param_timeout_s``) passed (the thesis'
        fetch, appendix C), asking again for the missing ones (``param_retries`` rounds).
        Missing ones map to ``None``; a parameter whose value is NaN (PX4 and ArduPilot
        have some) maps to NaN."""
        names = [names] if isinstance(names, str) else list(names)
        for n in names:
            if not isinstance(n, str) or not 0 < len(n) <= 16:
                raise ValueError(f"a parameter name has 1 to 16 characters, got {n!r}")
        timeout = self.link.param_timeout_s if timeout is None else float(timeout)
        with self._cond:
            for n in names:
                self._params.pop(n, None)
        for _ in range(int(self.link.param_retries)):
            with self._cond:
                missing = [n for n in names if n not in self._params]
            if not missing:
                break
            for n in missing:  # again for those lost on the way (either way)
                self._send(
                    "param_request_read", self.target_system, self.target_component,
                    n.encode(), -1,
                )  # fmt: skip
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                self.tick()
                with self._cond:
                    if all(n in self._params for n in names):
                        break
                    self._cond.wait(self.link.poll_s)
        with self._cond:
            return {n: self._params[n][0] if n in self._params else None for n in names}

    def get_param(self, name: str, timeout: float | None = None) -> float:
        """One parameter's value; ``TimeoutError`` if it does not come."""
        v = self.get_params([name], timeout)[name]
        if v is None:
            raise TimeoutError(f"parameter {name} not received")
        return v

    def fetch_all_params(self, timeout: float | None = None) -> dict[str, float]:
        """PARAM_REQUEST_LIST, then PARAM_VALUEs until ``param_count`` names arrived or
        none came for ``timeout`` s (the thesis' ``get_all_params``)."""
        timeout = self.link.param_timeout_s if timeout is None else float(timeout)
        with self._cond:
            self._params.clear()
            self._param_count = -1
        self._send("param_request_list", self.target_system, self.target_component)
        last_n, last_t = 0, time.monotonic()
        while True:
            self.tick()
            with self._cond:
                n = len(self._params)
                if n != last_n:
                    last_n, last_t = n, time.monotonic()
                if (self._param_count >= 0 and n >= self._param_count) or (
                    time.monotonic() - last_t > timeout
                ):
                    return {k: v[0] for k, v in self._params.items()}
                self._cond.wait(self.link.poll_s)

    def set_param(self, name: str, value: float, param_type: int | None = None) -> float:
        """Write a parameter (its known type, else REAL32) and return the value the
        vehicle echoes back, sending PARAM_SET again (``param_retries`` in all) when no
        echo of the written value comes. An echo of another value does not end the wait:
        over a link that delays or duplicates packets it may be a late answer to an
        earlier read. When only other values came back, the last one is returned (the
        vehicle kept or clamped its value). ``ValueError`` for a value that is not
        finite (autopilots drop it); ``TimeoutError`` when nothing came back."""
        self._require_actuation("set_param")
        if not math.isfinite(float(value)):
            raise ValueError(f"parameter {name}: the value must be finite, got {value!r}")
        if param_type is None:
            param_type = self._params.get(name, (0.0, MAV_PARAM_TYPE_REAL32))[1]
        with self._cond:
            self._params.pop(name, None)
        wire = param_to_wire(value, param_type, self.autopilot)
        # PARAM_VALUE carries a float32: the echo of the written value is that float
        want = param_from_wire(float(np.float32(wire)), param_type, self.autopilot)
        other = None
        for _ in range(int(self.link.param_retries)):
            self._send(
                "param_set", self.target_system, self.target_component, name.encode(), wire,
                int(param_type),
            )  # fmt: skip
            end = time.monotonic() + self.link.param_timeout_s
            while time.monotonic() < end:
                self.tick()
                with self._cond:
                    got = self._params.get(name)
                    if got is not None:
                        if got[0] == want:
                            return got[0]
                        other = got[0]
                        del self._params[name]
                    self._cond.wait(self.link.poll_s)
        if other is not None:
            with self._cond:
                self._params.setdefault(name, (other, int(param_type)))
            return other
        raise TimeoutError(f"parameter {name} not echoed after PARAM_SET")

    # ------------------------------------------------------------------ RC override
    def rc_override(self, roll: float, pitch: float, throttle: float, yaw: float) -> list[int]:
        """The low-level option the thesis used (chapter 5): RC_CHANNELS_OVERRIDE with
        sticks in [-1, 1] (throttle in [0, 1], RCn_MIN to RCn_MAX), mapped through the
        RCn_MIN / RCn_TRIM / RCn_MAX parameters of the channels RCMAP_* names. Its effect
        depends on the flight mode; it has no units or frame (docs/mavlink.md, "RC override").
        Feeds the
        watchdog. Returns the 8 channel values sent (65535: ignored)."""
        self._require_actuation("rc_override")
        if self._rc is None:
            self._rc = self._rc_calibration()
        pwm = [_UINT16_MAX] * 8
        for axis, v in (("ROLL", roll), ("PITCH", pitch), ("YAW", yaw)):
            ch, lo, trim, hi = self._rc[axis]
            pwm[ch - 1] = rc_pwm(v, lo, trim, hi)
        ch, lo, _, hi = self._rc["THROTTLE"]
        pwm[ch - 1] = rc_pwm(2.0 * float(throttle) - 1.0, lo, (lo + hi) / 2.0, hi)
        self.tick()
        self._last_cmd_time = time.monotonic()
        self._send("rc_channels_override", self.target_system, self.target_component, *pwm)
        return pwm

    def rc_release(self) -> None:
        """Hand every RC channel back to the radio (value 0)."""
        self._send("rc_channels_override", self.target_system, self.target_component, *[0] * 8)

    def _rc_calibration(self) -> dict[str, tuple[int, float, float, float]]:
        defaults = {"ROLL": 1, "PITCH": 2, "THROTTLE": 3, "YAW": 4}
        maps = self.get_params([f"RCMAP_{a}" for a in defaults])
        chans = {a: int(maps[f"RCMAP_{a}"] or d) for a, d in defaults.items()}
        names = [f"RC{c}_{k}" for c in chans.values() for k in ("MIN", "TRIM", "MAX")]
        vals = self.get_params(names)
        out = {}
        for a, c in chans.items():
            lo, trim, hi = (vals[f"RC{c}_{k}"] for k in ("MIN", "TRIM", "MAX"))
            if lo is None or hi is None:
                raise TimeoutError(f"RC{c}_MIN / RC{c}_MAX not received")
            out[a] = (c, lo, (lo + hi) / 2.0 if trim is None else trim, hi)
        return out
