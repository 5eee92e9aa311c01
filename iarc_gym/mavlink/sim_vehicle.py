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
  OFFBOARD (6) and arming in it need a setpoint that arrived within COM_OF_LOSS_T
  (PX4's offboard check); after COM_OF_LOSS_T without one it falls back to
  COM_OBL_RC_ACT (0: Position); data-link loss (COM_DL_LOSS_T) runs NAV_DLL_ACT
  (3: Land); integer parameters travel bytewise; SET_MESSAGE_INTERVAL only, with
  default streams.

Both follow position, velocity, acceleration and yaw setpoints
(SET_POSITION_TARGET_LOCAL_NED and _GLOBAL_INT), attitude targets (SET_ATTITUDE_TARGET,
through the X8's attitude loop), DO_REPOSITION and NAV_TAKEOFF over COMMAND_INT, read as
their autopilot reads them (:mod:`.setpoints`; what it cannot read is dropped with a
STATUSTEXT); send HOME_POSITION, EXTENDED_SYS_STATE, GPS_RAW_INT, BATTERY_STATUS
(:mod:`.battery`), ATTITUDE_QUATERNION, SYSTEM_TIME, VFR_HUD and SYS_STATUS with pre-arm
bits (ArduCopter's SR0_ streams, PX4's default rates); answer TIMESYNC, MAVFTP (a NAK) and
the mission protocol (:mod:`.mission`), fly missions in AUTO / AUTO.MISSION and enforce an
uploaded fence (:func:`.safety.fence_zones_breach`); and are not ready for
``not_ready_s`` after boot (docs/mavlink.md, "Setpoints the simulated vehicle follows",
"Telemetry the simulated vehicle sends", "Missions and fences"). Every altitude, position
and speed it is sent is checked against its envelope, and a last-line guard keeps it
inside whatever target it flies (:mod:`.limits`; docs/mavlink.md, "Limits of the
simulated vehicle").

The failsafe parameters default to landing (FS_GCS_ENABLE 5, NAV_DLL_ACT 3), the values
docs/mavlink.md recommends, not the autopilots' factory defaults (both off). RTL climbs
to RTL_ALT (cm; 300 here, 1500 from the factory) or RTL_RETURN_ALT (m; 3 here, 60 from
the factory), flies home (where it armed) and lands there. RC_CHANNELS_OVERRIDE is recorded in
:attr:`SimVehicle.rc_channels` but does not fly the vehicle (no pilot modes are
simulated). Every duration is in simulated seconds; ``time_scale`` runs the simulation
that many times faster than the wall clock.

The vehicle's local frame: ENU inside (the X8 model's frame), NED on the link, converted
by :mod:`.frames` only; the local origin is where the vehicle starts.

Its parts, one module each, are mixed into :class:`SimVehicle`, which keeps the plant's
clock and thread: the link and its parsing (:mod:`.sim_link`), the two personalities' data
(:mod:`.sim_personality`), parameters (:mod:`.sim_params`), modes and arming
(:mod:`.sim_modes`), what each mode flies (:mod:`.sim_flight`), setpoints
(:mod:`.sim_setpoints`), commands (:mod:`.sim_commands`), missions and fences
(:mod:`.sim_missions`) and telemetry (:mod:`.sim_telemetry`). Every part owns the state
its ``_init_<part>`` sets and reads the rest on the vehicle.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, fields

import numpy as np

from ..vehicle import X8Model, X8Params
from ._deps import mavutil
from .battery import BatteryParams
from .frames import GeoOrigin
from .limits import VehicleLimits
from .modes import Autopilot, mode_number
from .sim_commands import CommandsMixin
from .sim_flight import FlightMixin
from .sim_link import RECEIVE_BUDGET_S, LinkMixin
from .sim_missions import MissionsMixin
from .sim_modes import ModesMixin
from .sim_params import PARAMS_PER_TICK, ParamsMixin
from .sim_personality import default_parameters
from .sim_setpoints import SetpointsMixin
from .sim_telemetry import TelemetryMixin

__all__ = [
    "SimVehicle",
    "SimVehicleParams",
    "default_parameters",
    "RECEIVE_BUDGET_S",
    "PARAMS_PER_TICK",
]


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
        home_lat_deg, home_lon_deg, home_alt_m: the geodetic position of the local
            origin (degrees, m AMSL): GLOBAL_POSITION_INT, HOME_POSITION, GPS_RAW_INT and
            the global setpoints and mission items are flat-earth offsets from it.
        yaw_gain: 1/s, yaw rate per radian of heading error (yaw setpoints).
        not_ready_s: s after boot before the simulated EKF and GPS are ready: until then
            no position estimate, SYS_STATUS not healthy and arming DENIED.
        gps_satellites, gps_hdop: what GPS_RAW_INT reports with a fix.
        message_interval_supported: answer SET_MESSAGE_INTERVAL (else UNSUPPORTED, to
            exercise the REQUEST_DATA_STREAM fallback; ArduCopter only).
        takeoff_in_progress: answer an accepted NAV_TAKEOFF with COMMAND_ACK
            MAV_RESULT_IN_PROGRESS at once and the final result (ACCEPTED; FAILED if the
            takeoff is abandoned) when the climb ends, as MAVLink's command protocol lets
            a long-running command do; a resend meanwhile gets IN_PROGRESS again.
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
    home_lat_deg: float = 31.5497
    home_lon_deg: float = -97.1143
    home_alt_m: float = 0.0
    yaw_gain: float = 2.0
    not_ready_s: float = 0.05
    gps_satellites: int = 12
    gps_hdop: float = 0.8
    message_interval_supported: bool = True
    takeoff_in_progress: bool = False
    system_id: int = 1
    component_id: int = 1

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("message_interval_supported", "takeoff_in_progress"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"SimVehicleParams.{f.name} must be a finite number, got {v!r}")
        if self.physics_dt_s <= 0 or self.heartbeat_period_s <= 0:
            raise ValueError("SimVehicleParams: physics_dt_s and heartbeat_period_s must be > 0")


class SimVehicle(
    LinkMixin,
    ParamsMixin,
    ModesMixin,
    FlightMixin,
    SetpointsMixin,
    CommandsMixin,
    MissionsMixin,
    TelemetryMixin,
):
    """A simulated X8 autopilot on a pymavlink link (module docstring).

    Args:
        url: its own link; ``"udpin:127.0.0.1:0"`` (default) listens on a free loopback
            port (see :attr:`port`); ``"udpout:127.0.0.1:14550"`` sends to a ground
            station listening there, as ArduPilot's SITL does.
        personality: ``"arducopter"`` or ``"px4"``.
        time_scale: simulated seconds per wall-clock second.
        params: :class:`SimVehicleParams`.
        x8: the X8's :class:`~iarc_gym.vehicle.X8Params`.
        battery: its pack, :class:`~iarc_gym.mavlink.battery.BatteryParams`.
        limits: its flight envelope and top speeds,
            :class:`~iarc_gym.mavlink.limits.VehicleLimits` (docs/mavlink.md, "Limits of
            the simulated vehicle").
        start: begin running now (else call :meth:`start`, or drive it in the caller's
            thread with :meth:`step` and :meth:`handle`).

    Test hooks: :attr:`position_valid`, :attr:`battery_percent`, :attr:`link_up` (False:
    drop every message both ways), :meth:`pilot_set_mode`, :meth:`send_raw`, and
    :meth:`step` / :meth:`handle` to run it in simulated time without a thread; records:
    :attr:`commands` (COMMAND_LONG id and params), :attr:`setpoints_received`,
    :attr:`last_setpoint_enu`, :attr:`setpoint_frames`, :attr:`target` (the guided target
    being flown), :attr:`rc_channels`, :attr:`statustext`, :attr:`missions` (the uploaded plans).
    """

    def __init__(
        self,
        url: str = "udpin:127.0.0.1:0",
        personality: str = "arducopter",
        time_scale: float = 1.0,
        params: SimVehicleParams | None = None,
        x8: X8Params | None = None,
        battery: BatteryParams | None = None,
        limits: VehicleLimits | None = None,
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
        self.battery = battery or BatteryParams()
        self.limits = limits or VehicleLimits()
        """The flight envelope and top speeds (:class:`~.limits.VehicleLimits`)."""
        self.origin = GeoOrigin(self.p.home_lat_deg, self.p.home_lon_deg, self.p.home_alt_m)
        """The local origin's geodetic position (:class:`~.frames.GeoOrigin`)."""
        self.url = url
        self.model = X8Model(x8)
        self.t = 0.0  # s, simulated time since boot
        self._init_params()
        self._init_link()
        self._init_flight()
        self._init_modes()
        self._init_setpoints()
        self._init_commands()
        self._init_missions()
        self._init_telemetry()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        if start:
            self.start()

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
                    self._tick(dt)
                next_wall += period
                delay = next_wall - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -10 * period:
                    next_wall = time.monotonic()  # far behind: do not burst
        except BaseException as e:  # kept for the tests to see
            self.error = e

    def _tick(self, dt: float) -> None:
        self._update(dt)
        self._fly(dt)
        self.t += dt
        self._telemetry()

    def _update(self, dt: float) -> None:
        """Timeouts, failsafes, the battery and the fence (module docstring), in
        simulated time."""
        self._takeoff_ack_due()
        self._announce_home()
        self._drain_battery(dt)
        self._send_all(self.missions.poll(self.t))
        self._link_failsafes()
        self._check_fence()
        self._disarm_unflown()

    def step(self, n: int = 1) -> None:
        """Run ``n`` ticks (``physics_dt_s`` of simulated time each) now, in the
        caller's thread, without the wall clock: the link is read only if it is open.
        For a vehicle made with ``start=False`` (a test drives it in simulated time,
        feeding messages with :meth:`handle`); ``RuntimeError`` while its thread runs."""
        if self._thread is not None:
            raise RuntimeError("SimVehicle.step: the simulation thread is running")
        for _ in range(int(n)):
            with self._lock:
                if self.conn is not None:
                    self._receive()
                self._tick(self.p.physics_dt_s)

    def handle(self, msg) -> None:
        """Act on the pymavlink message ``msg`` now, as if it had arrived on the link
        (with its source system and component); replies go out only on an open link."""
        with self._lock:
            self._dispatch(msg)
