"""A simulated multicopter that speaks MAVLink over UDP and flies the suite's X8.

:class:`SimVehicle` runs the X8 plant and its feedback-linearised controller
(:class:`~iarc_gym.vehicle.X8Model`) in a thread and answers a ground station through
pymavlink like an autopilot of the chosen ``personality`` (docs/mavlink.md, "Testing
without hardware"):

- ``"arducopter"``: HEARTBEAT autopilot 3, custom_mode = the mode number; GUIDED (4)
  follows velocity setpoints and stops after GUID_TIMEOUT without one; arming needs a
  position estimate; MAV_CMD_NAV_TAKEOFF climbs to param7 (relative); an armed vehicle
  that has not taken off disarms after DISARM_DELAY; LAND (9) descends at LAND_SPEED
  and disarms on touchdown; the ground-station failsafe (FS_GCS_ENABLE, FS_GCS_TIMEOUT,
  heartbeats from SYSID_MYGCS) lands; SET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM.
- ``"px4"``: HEARTBEAT autopilot 12, main mode in bits 16-23 and sub mode in 24-31;
  OFFBOARD (6) and arming in it need setpoints already streaming at more than
  ``offboard_min_rate_hz``; after COM_OF_LOSS_T without one it falls back to
  COM_OBL_RC_ACT (0: Position); data-link loss (COM_DL_LOSS_T) runs NAV_DLL_ACT
  (3: Land); integer parameters travel bytewise; SET_MESSAGE_INTERVAL only, with
  default streams.

The failsafe parameters default to landing (FS_GCS_ENABLE 5, NAV_DLL_ACT 3), the values
docs/mavlink.md recommends, not the autopilots' factory defaults (both off). RTL climbs
to RTL_ALT (cm; 300 here, 1500 from the factory) or RTL_RETURN_ALT (m; 3 here, 60 from
the factory), flies home (the start point) and lands there. RC_CHANNELS_OVERRIDE is recorded in
:attr:`SimVehicle.rc_channels` but does not fly the vehicle (no pilot modes are
simulated). Every duration is in simulated seconds; ``time_scale`` runs the simulation
that many times faster than the wall clock.

The vehicle's local frame: ENU inside (the X8 model's frame), NED on the link, converted
by :mod:`.frames` only; the local origin is where the vehicle starts.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, fields

import numpy as np

from ..vehicle import X8Model, X8Params, X8State
from ._deps import mavutil
from .frames import enu_to_ned, ned_to_enu
from .modes import (
    ARDUCOPTER_MODES,
    FORCE_ARM_MAGIC,
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_AUTOPILOT_PX4,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_GUIDED_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_MODE_FLAG_STABILIZE_ENABLED,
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

__all__ = ["SimVehicle", "SimVehicleParams", "default_parameters"]

_INT32 = 6
_MAV_TYPE_OCTOROTOR = 14
_MAV_TYPE_GCS = 6
_MAV_STATE_STANDBY, _MAV_STATE_ACTIVE = 3, 4
_ACCEPTED, _TEMP_REJECTED, _DENIED, _UNSUPPORTED, _FAILED = 0, 1, 2, 3, 4

RECEIVE_BUDGET_S = 0.02
"""Wall seconds a tick may spend reading the link (a flood waits for the next ticks)."""

PARAMS_PER_TICK = 8
"""PARAM_VALUE messages sent per physics tick while answering PARAM_REQUEST_LIST."""


def _number(x: float, what: str, unused: float | None = None) -> float:
    """``x`` as a finite float; NaN is ``unused`` when the parameter may be left unused
    (MAVLink's convention), else ``ValueError`` naming ``what``."""
    x = float(x)
    if math.isnan(x) and unused is not None:
        return unused
    if not math.isfinite(x):
        raise ValueError(f"{what} is {x}")
    return x


def _whole(x: float, what: str, unused: int | None = None) -> int:
    """``x`` as an int (see :func:`_number`); ``ValueError`` beyond 32 bits."""
    v = _number(x, what, None if unused is None else float(unused))
    if abs(v) > 2**31:
        raise ValueError(f"{what} is {x}")
    return int(v)


_CMD = dict(
    NAV_LAND=21,
    NAV_TAKEOFF=22,
    DO_SET_MODE=176,
    ARM_DISARM=400,
    SET_MESSAGE_INTERVAL=511,
    REQUEST_MESSAGE=512,
    REQUEST_AUTOPILOT_CAPABILITIES=520,
)
_SW_VERSION = {Autopilot.ARDUPILOT: (4, 5, 7), Autopilot.PX4: (1, 15, 4)}
"""The flight software versions AUTOPILOT_VERSION reports (the releases whose behaviour
each personality follows)."""

_INT_COMMANDS = frozenset({21, 22, 176, 400, 511, 512, 520})
"""The commands COMMAND_INT carries here (as COMMAND_LONG, NAV_TAKEOFF's altitude in z)."""
_MSG = dict(SYS_STATUS=1, ATTITUDE=30, LOCAL_POSITION_NED=32, GLOBAL_POSITION_INT=33)
_STREAMS = {0: tuple(_MSG), 2: ("SYS_STATUS",), 6: ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")}
_STREAMS[10] = ("ATTITUDE",)
"""REQUEST_DATA_STREAM id -> messages (ALL, EXTENDED_STATUS, POSITION, EXTRA1)."""
_SENSORS = 1 | 2 | 4 | 8 | 32 | 1024 | 2048 | 16384
"""SYS_STATUS sensor bits: gyro, accel, mag, baro, GPS, angle rate, attitude, xy control."""
_HOLD_MODES = {"STABILIZE", "ALT_HOLD", "LOITER", "BRAKE", "POSCTL", "ALTCTL", "AUTO.LOITER"}
_HOLD_MODES |= {"MANUAL", "STABILIZED", "ACRO"}
_LAND_MODES = {"LAND", "RTL", "AUTO.LAND", "AUTO.RTL"}
"""Modes that end on the floor and disarm there."""
_RTL_MODES = {"RTL", "AUTO.RTL"}
"""Modes that climb, fly home and land (:meth:`SimVehicle._return_home`)."""
_PX4_OBL_ACT = {0: "POSCTL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO.RTL", 4: "AUTO.LAND"}
_PX4_OBL_ACT[5] = "AUTO.LOITER"
_PX4_DLL_ACT = {1: "AUTO.LOITER", 2: "AUTO.RTL", 3: "AUTO.LAND"}


def default_parameters(personality: str) -> dict[str, tuple[float, int]]:
    """The simulated vehicle's parameter table: name -> (value, MAV_PARAM_TYPE). Units as
    the autopilots define them (ArduCopter LAND_SPEED cm/s, ANGLE_MAX cdeg; PX4 s, m/s)."""
    rc = {}
    for ch in range(1, 5):
        trim = 1100.0 if ch == 3 else 1500.0  # throttle trim low (thesis, chapter 5)
        rc.update({f"RC{ch}_MIN": 1100.0, f"RC{ch}_TRIM": trim, f"RC{ch}_MAX": 1900.0})
    r = MAV_PARAM_TYPE_REAL32
    if Autopilot(personality) is Autopilot.ARDUPILOT:
        table = {
            "SYSID_THISMAV": (1, _INT32),
            "SYSID_MYGCS": (255, _INT32),
            "GUID_TIMEOUT": (3.0, r),
            "FS_GCS_ENABLE": (5, _INT32),
            "FS_GCS_TIMEOUT": (5.0, r),
            "LAND_SPEED": (50, _INT32),
            "RTL_ALT": (300, _INT32),
            "DISARM_DELAY": (10, _INT32),
            "ANGLE_MAX": (4500, _INT32),
            "RCMAP_ROLL": (1, _INT32),
            "RCMAP_PITCH": (2, _INT32),
            "RCMAP_THROTTLE": (3, _INT32),
            "RCMAP_YAW": (4, _INT32),
        }
    else:
        table = {
            "MAV_SYS_ID": (1, _INT32),
            "COM_OF_LOSS_T": (1.0, r),
            "COM_OBL_RC_ACT": (0, _INT32),
            "NAV_DLL_ACT": (3, _INT32),
            "COM_DL_LOSS_T": (10, _INT32),
            "MPC_LAND_SPEED": (0.7, r),
            "RTL_RETURN_ALT": (3.0, r),
            "MIS_TAKEOFF_ALT": (2.5, r),
            "COM_DISARM_LAND": (2.0, r),
            "COM_DISARM_PRFLT": (10.0, r),
        }
    table.update({k: (v, r) for k, v in rc.items()})
    return table


@dataclass(frozen=True)
class SimVehicleParams:
    """Constants of the simulated vehicle (SI units, simulated seconds).

    Attributes:
        physics_dt_s: one loop of the simulation (the X8 integrates at its own 200 Hz
            inside it).
        heartbeat_period_s: the vehicle's heartbeat, 1 Hz.
        takeoff_speed: m/s, top climb rate of a takeoff.
        takeoff_gain: 1/s, takeoff climb rate = gain x altitude error (up to the top).
        takeoff_tolerance_m: m, a takeoff ends within this of its altitude.
        hold_gain: 1/s, position-hold gain of the hold modes (velocity = gain x error).
        hold_speed_max: m/s, top speed of a position hold.
        land_detect_s: s on the floor at rest before landed counts (then disarm).
        land_detect_speed: m/s, "at rest" for the land detector (vertical speed).
        floor_tolerance_m: m, "on the floor" for the land detector.
        airborne_altitude_m: m, above this a disarm request is refused (flying).
        liftoff_climb: m/s, a PX4 offboard climb setpoint above this lifts off.
        offboard_min_rate_hz: Hz, PX4's setpoint stream must be faster than this
            (docs/mavlink.md, "Velocity control in guided flight": more than 2 Hz) to
            enter or arm in OFFBOARD, counted over the last second, the newest no older
            than ``offboard_stream_max_gap_s``.
        battery_drain_pct_per_s: %/s while armed.
        battery_full_mv, battery_empty_mv: mV of the 4-cell pack at 100% and 0%.
        home_lat_deg, home_lon_deg, home_alt_m: the local origin as a GLOBAL_POSITION_INT
            position (a flat-earth offset).
        message_interval_supported: answer SET_MESSAGE_INTERVAL (else UNSUPPORTED, to
            exercise the REQUEST_DATA_STREAM fallback; ArduCopter only).
        system_id, component_id: the vehicle's MAVLink ids.
    """

    physics_dt_s: float = 0.02
    heartbeat_period_s: float = 1.0
    takeoff_speed: float = 1.0
    takeoff_gain: float = 1.5
    takeoff_tolerance_m: float = 0.03
    hold_gain: float = 1.5
    hold_speed_max: float = 1.0
    rtl_home_radius_m: float = 0.3
    """RTL lands once this close to home horizontally, m."""
    land_detect_s: float = 0.5
    land_detect_speed: float = 0.1
    floor_tolerance_m: float = 1e-3
    airborne_altitude_m: float = 0.05
    liftoff_climb: float = 0.05
    offboard_min_rate_hz: float = 2.0
    offboard_stream_max_gap_s: float = 0.5
    battery_drain_pct_per_s: float = 0.05
    battery_full_mv: float = 16800.0
    battery_empty_mv: float = 14000.0
    home_lat_deg: float = 31.5497
    home_lon_deg: float = -97.1143
    home_alt_m: float = 0.0
    message_interval_supported: bool = True
    system_id: int = 1
    component_id: int = 1

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "message_interval_supported":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"SimVehicleParams.{f.name} must be a finite number, got {v!r}")
        if self.physics_dt_s <= 0 or self.heartbeat_period_s <= 0:
            raise ValueError("SimVehicleParams: physics_dt_s and heartbeat_period_s must be > 0")


class SimVehicle:
    """A simulated X8 autopilot on a pymavlink link (module docstring).

    Args:
        url: its own link; ``"udpin:127.0.0.1:0"`` (default) listens on a free loopback
            port (see :attr:`port`); ``"udpout:127.0.0.1:14550"`` sends to a ground
            station listening there, as ArduPilot's SITL does.
        personality: ``"arducopter"`` or ``"px4"``.
        time_scale: simulated seconds per wall-clock second.
        params: :class:`SimVehicleParams`.
        x8: the X8's :class:`~iarc_gym.vehicle.X8Params`.
        start: begin running now (else call :meth:`start`).

    Test hooks: :attr:`position_valid`, :attr:`battery_percent`, :attr:`link_up` (False:
    drop every message both ways), :meth:`pilot_set_mode`, :meth:`send_raw`; records:
    :attr:`commands` (COMMAND_LONG id and params), :attr:`setpoints_received`,
    :attr:`last_setpoint_enu`, :attr:`rc_channels`, :attr:`statustext`.
    """

    def __init__(
        self,
        url: str = "udpin:127.0.0.1:0",
        personality: str = "arducopter",
        time_scale: float = 1.0,
        params: SimVehicleParams | None = None,
        x8: X8Params | None = None,
        start: bool = True,
    ) -> None:
        try:
            self.personality = Autopilot(personality)
        except ValueError:
            raise ValueError(
                f"personality must be 'arducopter' or 'px4', got {personality!r}"
            ) from None
        k = float(time_scale)
        if not (math.isfinite(k) and k > 0):
            raise ValueError(f"time_scale must be a positive number, got {time_scale!r}")
        self.time_scale = k
        self.p = params or SimVehicleParams()
        self.url = url
        self.model = X8Model(x8)
        self.param_table = default_parameters(self.personality.value)
        self._param_names = list(self.param_table)
        # flight state, ENU local frame (origin at the start point)
        self.t = 0.0  # s, simulated time since boot
        self._pos = np.zeros((1, 1, 3))  # m
        self._vel = np.zeros((1, 1, 3))  # m/s
        self._extra = np.zeros((1, 1, self.model.extra_size))
        self.model.reset(np.ones(1, np.bool_), self._pos, self._vel, self._extra)
        self._cmd = np.zeros((1, 1, 4))
        self._floor = np.zeros((1, 1))
        self._active = np.ones(1, np.bool_)
        self._warm_up()
        self.armed = False
        self.mode = "STABILIZE" if self.personality is Autopilot.ARDUPILOT else "POSCTL"
        self.flying = False
        self.position_valid = True
        self.battery_percent = 100.0
        self.link_up = True
        self._hold = np.zeros(3)
        self._rtl_phase, self._rtl_descending = 0, False
        self._takeoff_alt: float | None = None
        self._armed_since = 0.0
        self._landed_since: float | None = None
        self._sp: np.ndarray | None = None  # (4,) ENU velocity + yaw rate setpoint
        self._sp_time = -math.inf
        self._sp_times: deque[float] = deque()  # s, setpoint arrivals of the last 1 s
        self._gcs_hb = -math.inf
        self._gcs_seen = False
        self._gcs_failsafe = False
        self._intervals = self._default_intervals()
        self._next_due = {name: 0.0 for name in _MSG}
        self._next_hb = 0.0
        self.commands: list[tuple[int, tuple[float, ...]]] = []
        self.setpoints_received = 0
        self.last_setpoint_enu = np.zeros(4)
        self.rc_channels: list[int] | None = None
        self.statustext: list[str] = []
        self.received_types: dict[str, int] = {}
        self._param_queue: list[int] = []
        self.rejected = 0
        """Messages a handler could not act on (each answered with a STATUSTEXT)."""
        self._parser_reset = 0
        self.conn = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        if start:
            self.start()

    def _warm_up(self) -> None:
        """Load the X8's compiled kernel now, not in the middle of a flight."""
        self.model.step(
            self._pos.copy(),
            self._vel.copy(),
            self._extra.copy(),
            np.zeros((1, 1, 4)),
            self._floor,
            np.zeros(1, np.bool_),
            self.p.physics_dt_s,
        )

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> SimVehicle:
        """Open the link and run the simulation thread."""
        mu = mavutil()
        self.conn = mu.mavlink_connection(
            self.url,
            source_system=int(self.p.system_id),
            source_component=int(self.p.component_id),
        )
        self.conn.mav.robust_parsing = True
        self._parser_reset = self.conn.mav.expected_length
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sim-vehicle", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the link."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None
        if self.conn is not None:
            self.conn.close()
            self.conn = None

    close = stop

    def __enter__(self) -> SimVehicle:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def port(self) -> int:
        """The UDP port of the vehicle's own socket."""
        return int(self.conn.port.getsockname()[1])

    @property
    def position_enu(self) -> np.ndarray:
        """(3,) m, local ENU position of the underside (a copy)."""
        return self._pos[0, 0].copy()

    @property
    def velocity_enu(self) -> np.ndarray:
        """(3,) m/s, local ENU velocity (a copy)."""
        return self._vel[0, 0].copy()

    def param(self, name: str) -> float:
        """A parameter's current value."""
        return float(self.param_table[name][0])

    # ------------------------------------------------------------------ hooks
    def pilot_set_mode(self, name: str) -> None:
        """Change the mode as a pilot with a radio would (no ground station involved)."""
        mode_number(self.personality, name)
        with self._lock:
            self._enter_mode(name)

    def send_raw(self, data: bytes) -> None:
        """Write raw bytes on the link (garbage, for robustness tests)."""
        with self._lock:
            self.conn.write(data)

    # ------------------------------------------------------------------ main loop
    def _run(self) -> None:
        dt = self.p.physics_dt_s
        period = dt / self.time_scale
        next_wall = time.monotonic()
        try:
            while not self._stop.is_set():
                with self._lock:
                    self._receive()
                    self._update(dt)
                    self._fly(dt)
                    self.t += dt
                    self._telemetry()
                next_wall += period
                delay = next_wall - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -10 * period:
                    next_wall = time.monotonic()  # far behind: do not burst
        except BaseException as e:  # kept for the tests to see
            self.error = e

    def _messages(self) -> list | None:
        """The messages of the next datagram (UDP: a datagram never continues in the next,
        so a truncated frame is dropped with it instead of swallowing the frames that
        follow), or of the next frame on other links; None when nothing is waiting."""
        conn = self.conn
        mav = conn.mav
        if not hasattr(conn, "udp_server"):  # a stream link: frame by frame
            try:
                m = conn.recv_msg()
            except Exception:
                return []  # a frame pymavlink could not decode: dropped
            return None if m is None else [m]
        data = conn.recv()
        if not data:
            return None
        if conn.first_byte:
            conn.auto_mavlink_version(data)
        try:
            msgs = mav.parse_buffer(data) or []
        except Exception:
            msgs = []
        mav.buf, mav.buf_index = bytearray(), 0  # nothing of this datagram carries on
        mav.expected_length, mav.have_prefix_error = self._parser_reset, False
        for m in msgs:
            conn.post_message(m)
        return msgs

    def _receive(self) -> None:
        misses = 0
        until = time.monotonic() + RECEIVE_BUDGET_S
        for _ in range(500):
            if time.monotonic() > until:
                return  # the rest waits for the next tick: the physics keeps its pace
            msgs = self._messages()
            if msgs is None:
                misses += 1
                if misses >= 2:
                    return
                continue
            misses = 0
            if not self.link_up:
                continue
            for m in msgs:
                t = m.get_type()
                if t == "BAD_DATA" or t.startswith("UNKNOWN"):
                    continue
                self.received_types[t] = self.received_types.get(t, 0) + 1
                handler = getattr(self, "_on_" + t, None)
                if handler is None:
                    continue
                try:
                    handler(m)
                except Exception as e:  # noqa: BLE001 - no packet may stop the vehicle
                    self.rejected += 1
                    self._text(f"{t} rejected: {type(e).__name__}")

    def _send(self, name: str, *args) -> None:
        if self.link_up:
            getattr(self.conn.mav, name + "_send")(*args)

    # ------------------------------------------------------------------ handlers
    def _on_HEARTBEAT(self, m) -> None:
        if m.type != _MAV_TYPE_GCS:
            return
        if self.personality is Autopilot.ARDUPILOT and m.get_srcSystem() != int(
            self.param("SYSID_MYGCS")
        ):
            return
        self._gcs_hb = self.t
        self._gcs_seen = True
        self._gcs_failsafe = False

    def _ack(self, command: int, result: int, m=None) -> None:
        ts = m.get_srcSystem() if m is not None else 0
        tc = m.get_srcComponent() if m is not None else 0
        self._send("command_ack", command, result, 0, 0, ts, tc)

    def _text(self, text: str, severity: int = 4) -> None:
        self.statustext.append(text)
        del self.statustext[:-200]  # the latest only: a flood of bad packets is bounded
        self._send("statustext", severity, text.encode()[:50])

    def _for_me(self, m) -> bool:
        """The message is for this vehicle: its system and component, or a broadcast (0)."""
        return m.target_system in (0, self.p.system_id) and getattr(m, "target_component", 0) in (
            0,
            self.p.component_id,
        )

    def _on_COMMAND_LONG(self, m) -> None:
        if not self._for_me(m):
            return
        params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self.commands.append((int(m.command), params))
        del self.commands[:-1000]  # the latest only
        c = int(m.command)
        try:
            result = self._command(c, m)
        except (ValueError, OverflowError) as e:
            self._text(f"command {c} denied: {e}")
            result = _DENIED
        self._ack(c, result, m)

    def _command(self, c: int, m) -> int:
        """The result of COMMAND_LONG ``c``; ``ValueError`` for a parameter that must be a
        finite number and is not (NaN is "unused" only where MAVLink says so)."""
        if c == _CMD["DO_SET_MODE"]:
            result = self._cmd_set_mode(
                _whole(m.param2, "custom mode"), _whole(m.param3, "sub mode", 0)
            )
        elif c == _CMD["ARM_DISARM"]:
            result = self._cmd_arm(_number(m.param1, "arm"), _number(m.param2, "force", 0.0))
        elif c == _CMD["NAV_TAKEOFF"]:
            result = self._cmd_takeoff(m.param7)
        elif c == _CMD["NAV_LAND"]:
            self._enter_mode(land_mode(self.personality))
            result = _ACCEPTED
        elif c == _CMD["SET_MESSAGE_INTERVAL"]:
            result = self._cmd_interval(_whole(m.param1, "message id"),
                                        _number(m.param2, "interval"))  # fmt: skip
        elif c in (_CMD["REQUEST_MESSAGE"], _CMD["REQUEST_AUTOPILOT_CAPABILITIES"]):
            result = self._cmd_request_message(148 if c == 520 else _whole(m.param1, "message id"))
        else:
            result = _UNSUPPORTED
        return result

    def _on_COMMAND_INT(self, m) -> None:
        """The commands without a position as COMMAND_LONG (param1-4, then x, y as plain
        numbers and z); NAV_TAKEOFF takes its altitude from z. The rest: UNSUPPORTED."""
        if not self._for_me(m):
            return
        c = int(m.command)
        if c not in _INT_COMMANDS:
            self._ack(c, _UNSUPPORTED, m)
            return

        class _Long:  # COMMAND_LONG's fields for the shared dispatch
            param1, param2, param3, param4 = m.param1, m.param2, m.param3, m.param4
            param5, param6, param7 = float(m.x), float(m.y), m.z

        self.commands.append((c, (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z)))
        try:
            result = self._command(c, _Long)
        except (ValueError, OverflowError) as e:
            self._text(f"command {c} denied: {e}")
            result = _DENIED
        self._ack(c, result, m)

    def _on_SET_MODE(self, m) -> None:
        if not self._for_me(m):
            return
        cm = int(m.custom_mode)
        if self.personality is Autopilot.PX4:
            r = self._cmd_set_mode((cm >> 16) & 0xFF, (cm >> 24) & 0xFF)
        else:
            r = self._cmd_set_mode(cm, 0)
        self._ack(11, r, m)

    def _cmd_set_mode(self, p2: float, p3: float) -> int:
        if self.personality is Autopilot.PX4:
            main, sub = int(p2), int(p3)
            names = [n for n, (a, b) in PX4_MODES.items() if a == main and (b == sub or a != 4)]
            if not names:
                return _FAILED
            name = names[0]
        else:
            name = mode_name(self.personality, int(p2))
            if name not in ARDUCOPTER_MODES:
                return _FAILED
        if name == control_mode(self.personality):
            if not self.position_valid:
                self._text("Mode change failed: requires position")
                return _FAILED
            if self.personality is Autopilot.PX4 and not self._stream_alive():
                self._text("Switching to Offboard rejected: no setpoints")
                return _TEMP_REJECTED
        self._enter_mode(name)
        return _ACCEPTED

    def _cmd_arm(self, p1: float, p2: float) -> int:
        force = int(round(p2)) == FORCE_ARM_MAGIC
        if p1 >= 0.5:
            if self.armed:
                return _ACCEPTED
            if not force:
                if self.personality is Autopilot.ARDUPILOT and self.mode in ("LAND", "RTL"):
                    self._text("Arm: Mode not armable")
                    return _FAILED
                if not self.position_valid:
                    self._text("PreArm: Need Position Estimate")
                    return _FAILED
                if self.mode == "OFFBOARD" and not self._stream_alive():
                    self._text("Arming denied: offboard setpoints not streaming")
                    return _DENIED
            self.armed = True
            self._armed_since = self.t
            self._hold = self.position_enu
            return _ACCEPTED
        if not self.armed:
            return _ACCEPTED
        if self._pos[0, 0, 2] > self.p.airborne_altitude_m and not force:
            self._text("Disarm refused: flying")
            return _FAILED
        self._disarm()
        return _ACCEPTED

    def _cmd_takeoff(self, p7: float) -> int:
        if not self.armed or not self.position_valid:
            return _FAILED
        if self.personality is Autopilot.ARDUPILOT:
            if self.mode != "GUIDED" or not (math.isfinite(p7) and p7 > 0):
                return _FAILED
            alt = float(p7)
        else:
            alt = float(p7) - self.p.home_alt_m if math.isfinite(p7) else None
            if alt is None or alt <= 0:
                alt = self.param("MIS_TAKEOFF_ALT")
            self._enter_mode("AUTO.TAKEOFF")
        self._takeoff_alt = alt
        self.flying = True
        self._hold = self.position_enu
        return _ACCEPTED

    def _cmd_interval(self, msg_id: int, interval_us: float) -> int:
        if not self.p.message_interval_supported and self.personality is Autopilot.ARDUPILOT:
            return _UNSUPPORTED
        names = [n for n, i in _MSG.items() if i == msg_id]
        if not names:
            return _FAILED
        if interval_us < 0:
            self._intervals[names[0]] = None
        elif interval_us == 0:
            self._intervals[names[0]] = self._default_intervals()[names[0]]
        else:
            self._intervals[names[0]] = interval_us * 1e-6
        self._next_due[names[0]] = self.t
        return _ACCEPTED

    def _cmd_request_message(self, msg_id: int) -> int:
        if msg_id == 148:
            caps = 4 | 128 | 8192  # PARAM_FLOAT, SET_POSITION_TARGET_LOCAL_NED, MAVLINK2: what
            # it honours (not SET_POSITION_TARGET_GLOBAL_INT)
            major, minor, patch = _SW_VERSION[self.personality]
            sw = (major << 24) | (minor << 16) | (patch << 8) | 255  # an official release
            self._send("autopilot_version", caps, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
                       int(self.p.system_id))  # fmt: skip
            return _ACCEPTED
        names = [n for n, i in _MSG.items() if i == msg_id]
        if not names:
            return _FAILED
        self._emit(names[0])
        return _ACCEPTED

    def _on_REQUEST_DATA_STREAM(self, m) -> None:
        if self.personality is not Autopilot.ARDUPILOT:
            return  # PX4 does not implement it
        names = _STREAMS.get(int(m.req_stream_id), ())
        for n in names:
            on = m.start_stop and 0 < m.req_message_rate
            self._intervals[n] = 1.0 / m.req_message_rate if on else None
            self._next_due[n] = self.t

    def _on_SET_POSITION_TARGET_LOCAL_NED(self, m) -> None:
        if not self._for_me(m) or m.coordinate_frame != 1:
            return
        self._sp_times.append(self.t)
        while self.t - self._sp_times[0] > 1.0:
            self._sp_times.popleft()
        if m.type_mask & 0b111000:
            return  # not a velocity setpoint: counted for PX4's stream only
        rate_used = not m.type_mask & (1 << 11)
        vals = (m.vx, m.vy, m.vz) + ((m.yaw_rate,) if rate_used else ())
        if not all(math.isfinite(v) for v in vals):
            self._text("setpoint dropped: NaN or inf velocity")
            return
        v_enu, _, rate = ned_to_enu([m.vx, m.vy, m.vz], yaw=0.0,
                                    yaw_rate=m.yaw_rate if rate_used else 0.0)  # fmt: skip
        if not rate_used:
            rate = 0.0
        self._sp = np.array([v_enu[0], v_enu[1], v_enu[2], rate])
        self._sp_time = self.t
        self.setpoints_received += 1
        self.last_setpoint_enu = self._sp.copy()

    def _on_RC_CHANNELS_OVERRIDE(self, m) -> None:
        self.rc_channels = [getattr(m, f"chan{i}_raw") for i in range(1, 9)]

    def _on_PARAM_REQUEST_LIST(self, m) -> None:
        # sent from the telemetry loop, a few a tick, as autopilots do; a new request
        # starts the list again (so a flood of requests costs no more than one)
        self._param_queue = list(range(len(self._param_names)))

    def _on_PARAM_REQUEST_READ(self, m) -> None:
        pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
        pid = pid.rstrip("\0")
        if m.param_index >= 0:
            if m.param_index < len(self._param_names):
                self._send_param(int(m.param_index))
        elif pid in self.param_table:
            self._send_param(self._param_names.index(pid))

    def _on_PARAM_SET(self, m) -> None:
        pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
        pid = pid.rstrip("\0")
        if pid not in self.param_table:
            return
        ptype = self.param_table[pid][1]
        value = param_from_wire(m.param_value, ptype, self.personality)
        if not math.isfinite(value):
            return
        self.param_table[pid] = (value, ptype)
        self._send_param(self._param_names.index(pid))

    def _on_MISSION_REQUEST_LIST(self, m) -> None:
        self._send("mission_count", m.get_srcSystem(), m.get_srcComponent(), 0, m.mission_type)

    def _send_param(self, index: int) -> None:
        name = self._param_names[index]
        value, ptype = self.param_table[name]
        wire = param_to_wire(value, ptype, self.personality)
        self._send("param_value", name.encode(), wire, ptype, len(self._param_names), index)

    # ------------------------------------------------------------------ behaviour
    def _stream_alive(self) -> bool:
        recent = [t for t in self._sp_times if self.t - t <= 1.0]
        fresh = bool(recent) and self.t - recent[-1] <= self.p.offboard_stream_max_gap_s
        return len(recent) > self.p.offboard_min_rate_hz and fresh

    def _enter_mode(self, name: str) -> None:
        if name != self.mode:
            self._hold = self.position_enu
            self._rtl_phase, self._rtl_descending = 0, False
        self.mode = name
        self._landed_since = None

    def _disarm(self) -> None:
        self.armed = False
        self.flying = False
        self._takeoff_alt = None
        self._sp = None

    def _update(self, dt: float) -> None:
        """Timeouts and failsafes (module docstring), in simulated time."""
        t = self.t
        ardu = self.personality is Autopilot.ARDUPILOT
        if self.armed:
            self.battery_percent = max(
                0.0, self.battery_percent - self.p.battery_drain_pct_per_s * dt
            )
        # ground-station loss
        if self.armed and self._gcs_seen and not self._gcs_failsafe:
            if ardu:
                on, limit = self.param("FS_GCS_ENABLE") != 0, self.param("FS_GCS_TIMEOUT")
            else:
                on, limit = self.param("NAV_DLL_ACT") != 0, self.param("COM_DL_LOSS_T")
            if on and t - self._gcs_hb > limit:
                self._gcs_failsafe = True
                self._text("GCS Failsafe" if ardu else "Data link lost", 2)
                if ardu:
                    self._enter_mode("LAND")
                else:
                    self._enter_mode(_PX4_DLL_ACT.get(int(self.param("NAV_DLL_ACT")), "AUTO.LAND"))
        # PX4 offboard loss
        if not ardu and self.mode == "OFFBOARD":
            last = self._sp_times[-1] if self._sp_times else -math.inf
            if t - last > self.param("COM_OF_LOSS_T"):
                self._text("Offboard setpoints lost: failsafe", 2)
                self._enter_mode(_PX4_OBL_ACT.get(int(self.param("COM_OBL_RC_ACT")), "POSCTL"))
        # an armed vehicle that never took off disarms itself
        if self.armed and not self.flying:
            limit = self.param("DISARM_DELAY") if ardu else self.param("COM_DISARM_PRFLT")
            if limit > 0 and t - self._armed_since > limit:
                self._text("Disarming: no takeoff")
                self._disarm()

    def _velocity_command(self) -> np.ndarray:
        """(4,) ENU velocity and yaw rate the X8 controller gets in the current mode."""
        pos = self.position_enu
        out = np.zeros(4)
        hold = self.p.hold_gain * (self._hold - pos)
        n = float(np.linalg.norm(hold))
        if n > self.p.hold_speed_max:
            hold *= self.p.hold_speed_max / n
        out[:3] = hold
        mode = self.mode
        if self._takeoff_alt is not None and mode in ("GUIDED", "AUTO.TAKEOFF"):
            err = self._takeoff_alt - pos[2]
            top = self.p.takeoff_speed
            out[2] = np.clip(self.p.takeoff_gain * err, -top, top)
            if abs(err) < self.p.takeoff_tolerance_m:
                self._takeoff_alt = None
                self._hold = np.array([self._hold[0], self._hold[1], pos[2]])
                if mode == "AUTO.TAKEOFF":
                    self._enter_mode("AUTO.LOITER")
            return out
        if mode == control_mode(self.personality) and self._sp is not None:
            limit = self.param("GUID_TIMEOUT") if mode == "GUIDED" else self.param("COM_OF_LOSS_T")
            if self.t - self._sp_time <= limit:
                self._hold = pos
                return self._sp.copy()
            self._sp = None  # timed out: stop and hold here
            self._hold = pos
            return np.zeros(4)
        if mode in _RTL_MODES and not self._rtl_descending:
            return self._return_home(pos, out)
        if mode in _LAND_MODES:
            if self.personality is Autopilot.ARDUPILOT:
                speed = self.param("LAND_SPEED") / 100.0
            else:
                speed = self.param("MPC_LAND_SPEED")
            out[2] = -speed
        return out

    def _return_home(self, pos: np.ndarray, out: np.ndarray) -> np.ndarray:
        """RTL as the autopilots fly it: climb to the return altitude (``RTL_ALT`` cm,
        ``RTL_RETURN_ALT`` m) where it is, fly home at it, then land there."""
        ardu = self.personality is Autopilot.ARDUPILOT
        alt = self.param("RTL_ALT") / 100.0 if ardu else self.param("RTL_RETURN_ALT")
        alt = max(alt, pos[2])  # never down before home
        home = np.zeros(2)
        out[:] = 0.0
        if pos[2] < alt - self.p.takeoff_tolerance_m and self._rtl_phase == 0:
            out[2] = min(self.p.takeoff_gain * (alt - pos[2]), self.p.takeoff_speed)
            self._hold = np.array([pos[0], pos[1], alt])
            return out
        self._rtl_phase = 1
        off = home - pos[:2]
        d = float(np.linalg.norm(off))
        if d > self.p.rtl_home_radius_m:
            out[:2] = off / d * min(self.p.hold_speed_max, self.p.hold_gain * d)
            out[2] = self.p.hold_gain * (self._hold[2] - pos[2])
            return out
        self._rtl_descending = True  # home: land
        self._hold = np.array([home[0], home[1], pos[2]])
        return out

    def _fly(self, dt: float) -> None:
        if not self.armed:
            return
        cmd = self._velocity_command()
        if not self.flying:
            if cmd[2] > self.p.liftoff_climb and self.mode == "OFFBOARD":
                self.flying = True
            else:
                return
        self._cmd[0, 0] = cmd
        self.model.step(self._pos, self._vel, self._extra, self._cmd, self._floor, self._active, dt)
        on_floor = (
            self._pos[0, 0, 2] <= self.p.floor_tolerance_m
            and abs(self._vel[0, 0, 2]) < self.p.land_detect_speed
        )
        if on_floor and self.mode in _LAND_MODES:
            if self._landed_since is None:
                self._landed_since = self.t
            wait = (
                self.p.land_detect_s
                if self.personality is Autopilot.ARDUPILOT
                else self.p.land_detect_s + self.param("COM_DISARM_LAND")
            )
            if self.t - self._landed_since >= wait:
                self._text("Landed: disarming")
                self._disarm()
                self._vel[:] = 0.0
        else:
            self._landed_since = None

    # ------------------------------------------------------------------ telemetry
    def _default_intervals(self) -> dict[str, float | None]:
        if self.personality is Autopilot.PX4:
            return {
                "SYS_STATUS": 1.0,
                "ATTITUDE": 0.1,
                "LOCAL_POSITION_NED": 0.1,
                "GLOBAL_POSITION_INT": 0.2,
            }
        return {name: None for name in _MSG}

    def _telemetry(self) -> None:
        if self._param_queue:
            for i in self._param_queue[:PARAMS_PER_TICK]:
                self._send_param(i)
            del self._param_queue[:PARAMS_PER_TICK]
        if self.t >= self._next_hb:
            self._next_hb = self.t + self.p.heartbeat_period_s
            self._heartbeat()
        for name, interval in self._intervals.items():
            if interval is not None and self.t >= self._next_due[name]:
                self._next_due[name] = max(self._next_due[name] + interval, self.t - interval)
                self._emit(name)

    def _heartbeat(self) -> None:
        base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.mode in ("GUIDED", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND"):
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

    def _emit(self, name: str) -> None:
        ms = int(self.t * 1000) & 0xFFFFFFFF
        pos_ned = enu_to_ned(self._pos[0, 0])
        vel_ned = enu_to_ned(self._vel[0, 0])
        ex = self._extra[0, 0]
        if name == "LOCAL_POSITION_NED":
            if self.position_valid:
                self._send("local_position_ned", ms, *map(float, pos_ned), *map(float, vel_ned))
        elif name == "ATTITUDE":
            _, yaw, rate = enu_to_ned(np.zeros(3), yaw=ex[X8State.PSI], yaw_rate=ex[X8State.R])
            self._send(
                "attitude",
                ms,
                float(ex[X8State.PHI]),
                -float(ex[X8State.THETA]),
                float(yaw),
                float(ex[X8State.P]),
                -float(ex[X8State.Q]),
                float(rate),
            )
        elif name == "SYS_STATUS":
            health = _SENSORS if self.position_valid else _SENSORS & ~(32 | 16384)
            self._send(
                "sys_status",
                _SENSORS,
                _SENSORS,
                health,
                200,
                int(
                    self.p.battery_empty_mv
                    + (self.p.battery_full_mv - self.p.battery_empty_mv)
                    * self.battery_percent
                    / 100.0
                ),
                -1,
                int(self.battery_percent),
                0,
                0,
                0,
                0,
                0,
                0,
            )
        elif name == "GLOBAL_POSITION_INT" and self.position_valid:
            lat = self.p.home_lat_deg + pos_ned[0] / 111_320.0
            lon = self.p.home_lon_deg + pos_ned[1] / (
                111_320.0 * math.cos(math.radians(self.p.home_lat_deg))
            )
            _, yaw = enu_to_ned(np.zeros(3), yaw=ex[X8State.PSI])
            self._send(
                "global_position_int",
                ms,
                int(lat * 1e7),
                int(lon * 1e7),
                int((self.p.home_alt_m - pos_ned[2]) * 1000),
                int(-pos_ned[2] * 1000),
                int(vel_ned[0] * 100),
                int(vel_ned[1] * 100),
                int(vel_ned[2] * 100),
                int(math.degrees(yaw) % 360.0 * 100),
            )
