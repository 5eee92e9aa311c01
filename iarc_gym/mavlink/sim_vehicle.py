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
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, fields

import numpy as np

from ..vehicle import X8Model, X8Params, X8State
from ._deps import mavutil
from .battery import BatteryParams, battery_current, battery_voltage, drain
from .frames import (
    GeoOrigin,
    enu_to_ned,
    ned_attitude_from_x8,
    ned_to_enu,
    quaternion_from_euler,
)
from .limits import (
    VehicleLimits,
    altitude_problem,
    attitude_headed_out,
    guard_velocity,
    mission_item_problem,
    param_problem,
    position_problem,
    speed_problem,
)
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
from .safety import fence_zones_breach
from .setpoints import (
    GuidanceLimits,
    SetpointError,
    Target,
    attitude_target,
    global_int_target,
    guidance_velocity,
    local_ned_target,
    position_target,
)

__all__ = ["SimVehicle", "SimVehicleParams", "default_parameters"]

_INT32 = 6
_MAV_TYPE_OCTOROTOR = 14
_MAV_TYPE_GCS = 6
_MAV_STATE_STANDBY, _MAV_STATE_ACTIVE = 3, 4
_ACCEPTED, _TEMP_REJECTED, _DENIED, _UNSUPPORTED, _FAILED = 0, 1, 2, 3, 4
_IN_PROGRESS = 5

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
    NAV_RTL=20,
    NAV_LAND=21,
    NAV_TAKEOFF=22,
    DO_SET_MODE=176,
    DO_CHANGE_SPEED=178,
    DO_REPOSITION=192,
    MISSION_START=300,
    ARM_DISARM=400,
    GET_HOME_POSITION=410,
    SET_MESSAGE_INTERVAL=511,
    REQUEST_MESSAGE=512,
    REQUEST_AUTOPILOT_CAPABILITIES=520,
)
_SW_VERSION = {Autopilot.ARDUPILOT: (4, 5, 7), Autopilot.PX4: (1, 15, 4)}
"""The flight software versions AUTOPILOT_VERSION reports (the releases whose behaviour
each personality follows)."""

_INT_COMMANDS = frozenset({20, 21, 22, 176, 178, 192, 300, 400, 410, 511, 512, 520})
"""The commands COMMAND_INT carries here (NAV_TAKEOFF and DO_REPOSITION by its frame)."""
_MSG = dict(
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
_STREAMS = {
    2: ("SR0_EXT_STAT", ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT")),
    6: ("SR0_POSITION", ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")),
    10: ("SR0_EXTRA1", ("ATTITUDE",)),
    11: ("SR0_EXTRA2", ("VFR_HUD",)),
    12: ("SR0_EXTRA3", ("SYSTEM_TIME", "BATTERY_STATUS")),
}
"""ArduCopter's streams (REQUEST_DATA_STREAM id -> its SR0_ rate parameter, Hz, and its
messages, as GCS_MAVLink_Parameters.cpp groups them; stream 0 is all of them)."""
_PX4_STREAMS = {
    "SYS_STATUS": 1.0,
    "ATTITUDE": 15.0,
    "ATTITUDE_QUATERNION": 10.0,
    "LOCAL_POSITION_NED": 1.0,
    "GLOBAL_POSITION_INT": 5.0,
    "GPS_RAW_INT": 1.0,
    "VFR_HUD": 4.0,
    "BATTERY_STATUS": 0.5,
    "HOME_POSITION": 0.5,
    "EXTENDED_SYS_STATE": 1.0,
}
"""Hz: PX4's default streams on a ground-station link (its "normal" MAVLink mode)."""
_SENSORS = 1 | 2 | 4 | 8 | 32 | 1024 | 2048 | 4096 | 8192 | 16384 | 32768 | 2097152 | 33554432
"""SYS_STATUS sensor bits: gyro, accel, mag, baro, GPS, angle rate, attitude, yaw, altitude
and xy control, motor outputs, AHRS, battery."""
_PREARM = 268435456
_GEOFENCE = 1048576
"""SYS_STATUS bit MAV_SYS_STATUS_GEOFENCE (2^20)."""
"""SYS_STATUS bit MAV_SYS_STATUS_PREARM_CHECK: healthy when the pre-arm checks pass."""
_NEEDS_POSITION = 32 | 16384 | 2097152
"""Health bits lost without a position estimate: GPS, xy control, AHRS."""
_HOLD_MODES = {"STABILIZE", "ALT_HOLD", "LOITER", "BRAKE", "POSCTL", "ALTCTL", "AUTO.LOITER"}
_HOLD_MODES |= {"MANUAL", "STABILIZED", "ACRO", "POSHOLD"}
_GUIDED_FLAG_MODES = {"GUIDED", "OFFBOARD", "AUTO", "RTL", "LOITER", "POSHOLD", "BRAKE"}
_GUIDED_FLAG_MODES |= {"CIRCLE"}
_GUIDED_FLAG_MODES |= {"SMART_RTL", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND", "AUTO.MISSION"}
_GUIDED_FLAG_MODES |= {"AUTO.RTL"}
"""Modes whose heartbeat carries MAV_MODE_FLAG_GUIDED_ENABLED."""
_LAND_MODES = {"LAND", "RTL", "SMART_RTL", "AUTO.LAND", "AUTO.RTL"}
"""Modes that end on the floor and disarm there."""
_RTL_MODES = {"RTL", "SMART_RTL", "AUTO.RTL"}
_AUTO_MODES = {"AUTO", "AUTO.MISSION"}
"""Modes that fly the uploaded mission."""
_LANDED, _IN_AIR, _TAKING_OFF, _LANDING = 1, 2, 3, 4
"""EXTENDED_SYS_STATE.landed_state (MAV_LANDED_STATE)."""
"""Modes that climb, fly home and land (:meth:`SimVehicle._return_home`)."""
_PX4_OBL_ACT = {0: "POSCTL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO.RTL", 4: "AUTO.LAND"}
_PX4_OBL_ACT[5] = "AUTO.LOITER"
_PX4_DLL_ACT = {1: "AUTO.LOITER", 2: "AUTO.RTL", 3: "AUTO.LAND"}


def default_parameters(personality: str) -> dict[str, tuple[float, int]]:
    """The simulated vehicle's parameter table: name -> (value, MAV_PARAM_TYPE). Units as
    the autopilots define them (ArduCopter LAND_SPEED and WPNAV_* cm/s, WPNAV_RADIUS cm,
    ANGLE_MAX cdeg, SR0_* Hz; PX4 s, m/s, deg/s). Values that differ from the factory's
    are for an indoor arena and a listening ground station (docs/mavlink.md, "Testing
    without hardware")."""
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
            "WPNAV_SPEED": (500.0, r),  # cm/s, 1000 from the factory
            "WPNAV_SPEED_UP": (250.0, r),
            "WPNAV_SPEED_DN": (150.0, r),
            "WPNAV_RADIUS": (50.0, r),  # cm, 200 from the factory
            "CIRCLE_RADIUS": (200.0, r),  # cm, 1000 from the factory
            "CIRCLE_RATE": (20.0, r),  # deg/s, positive clockwise
            "GUID_OPTIONS": (0, _INT32),  # bit 3: SET_ATTITUDE_TARGET thrust is thrust
            "AUTO_OPTIONS": (0, _INT32),  # bit 0: arming in AUTO allowed
            "FENCE_ENABLE": (1, _INT32),  # 0 from the factory
            "FENCE_ACTION": (1, _INT32),  # 1: RTL (or land), 2: land
            "ARMING_CHECK": (1, _INT32),
            "BATT_CAPACITY": (10000, _INT32),  # mAh
            "SR0_EXT_STAT": (2, _INT32),  # Hz; every SR0_ stream is 0 from the factory
            "SR0_POSITION": (2, _INT32),
            "SR0_EXTRA1": (4, _INT32),
            "SR0_EXTRA2": (2, _INT32),
            "SR0_EXTRA3": (1, _INT32),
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
            "MPC_XY_CRUISE": (5.0, r),
            "MPC_Z_VEL_MAX_UP": (3.0, r),
            "MPC_Z_VEL_MAX_DN": (1.5, r),
            "MPC_YAWRAUTO_MAX": (45.0, r),  # deg/s
            "NAV_ACC_RAD": (0.5, r),  # m, 10 from the factory
            "NAV_MC_ALT_RAD": (0.8, r),
            "GF_ACTION": (2, _INT32),  # 2: Hold, 3: Return, 5: Land
            "COM_ARM_WO_GPS": (0, _INT32),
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
        xp = self.model.params
        self._lag = np.array([1.0 / xp.kp_vel_xy, 1.0 / xp.kp_vel_xy, 1.0 / xp.kp_vel_z])
        """s, the X8 velocity loop's time constant per axis (the guard's lag)."""
        self._guard_text_t = -math.inf  # s, the guard's last STATUSTEXT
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
        self.target: Target | None = None  # the guided target being flown (ENU)
        self._sp_time = -math.inf  # s, when the target last came
        self._stream_time = -math.inf  # s, the last setpoint of any kind (PX4's stream)
        self._att = None  # AttitudeTarget of SET_ATTITUDE_TARGET, or None
        self._reposition: Target | None = None  # PX4: DO_REPOSITION's target in Hold
        self._circle_centre = np.zeros(3)  # m, CIRCLE's centre (ENU)
        self._circle_angle = 0.0  # rad, the circling point's bearing from it (ENU)
        self._home_enu = np.zeros(3)  # m, home (set at arming)
        self._home_known = False  # HOME_POSITION announced once the position is known
        self._current_a = self.battery.avionics_current_a  # A
        self._consumed_mah = 0.0
        self._unix_boot_us = int(time.time() * 1e6)  # SYSTEM_TIME's clock at boot
        self.missions = MissionStore(home_is_item0=self.personality is Autopilot.ARDUPILOT)
        self.missions.item_check = self._mission_item_problem
        self._fence = []  # FenceZone list of the uploaded fence
        self._fence_breached = False
        self._mis_reached_at: float | None = None  # s, the current item was reached
        self._mis_climb = False  # climbing straight up before the first waypoint
        self._mis_speed: float | None = None  # m/s, a DO_CHANGE_SPEED item's speed
        self._speed_cmd: dict[int, float] = {}  # DO_CHANGE_SPEED's speeds (m/s) by type
        self._auto_landing = False  # a NAV_LAND item descends
        self._gcs_hb = -math.inf
        self._gcs_seen = False
        self._gcs_failsafe = False
        self._intervals = self._default_intervals()
        self._next_due = {name: 0.0 for name in _MSG}
        self._next_hb = 0.0
        self.commands: list[tuple[int, tuple[float, ...]]] = []
        self.setpoints_received = 0
        self.setpoint_frames: dict[int, int] = {}
        """MAV_FRAME -> SET_POSITION_TARGET_LOCAL_NED setpoints taken in it."""
        self.last_setpoint_enu = np.zeros(4)
        self.rc_channels: list[int] | None = None
        self.statustext: list[str] = []
        self.received_types: dict[str, int] = {}
        self._param_queue: list[int] = []
        self.rejected = 0
        """Messages a handler could not act on (each answered with a STATUSTEXT)."""
        self._parser_reset = 0
        self._takeoff_ack: tuple[int, int] | None = None  # (system, component) awaiting it
        self.confirmations: list[int] = []
        """The confirmation field of each COMMAND_LONG (a resend counts up)."""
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
                self._dispatch(m)

    def _dispatch(self, m) -> None:
        t = m.get_type()
        if t == "BAD_DATA" or t.startswith("UNKNOWN"):
            return
        self.received_types[t] = self.received_types.get(t, 0) + 1
        handler = getattr(self, "_on_" + t, None)
        if handler is None:
            return
        try:
            handler(m)
        except Exception as e:  # noqa: BLE001 - no packet may stop the vehicle
            self.rejected += 1
            self._text(f"{t} rejected: {type(e).__name__}")

    def _send(self, name: str, *args) -> None:
        if self.link_up and self.conn is not None:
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
        if command == _CMD["NAV_TAKEOFF"] and self.p.takeoff_in_progress:
            if result == _ACCEPTED or self._takeoff_ack is not None:
                self._takeoff_ack = (ts, tc)  # the final result when the climb ends
                result = _IN_PROGRESS
        self._send("command_ack", command, result, 0, 0, ts, tc)

    def _takeoff_ack_due(self) -> None:
        """A NAV_TAKEOFF answered IN_PROGRESS has ended: its final COMMAND_ACK."""
        if self._takeoff_ack is None or self._takeoff_alt is not None:
            return
        ts, tc = self._takeoff_ack
        self._takeoff_ack = None
        result = _ACCEPTED if self.armed and self.flying else _FAILED
        self._send("command_ack", _CMD["NAV_TAKEOFF"], result, 100, 0, ts, tc)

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
        self.confirmations.append(int(m.confirmation))
        del self.confirmations[:-1000]
        c = int(m.command)
        if c == _CMD["NAV_TAKEOFF"] and self._takeoff_ack is not None:
            self._ack(c, _IN_PROGRESS, m)  # a resend of the running takeoff
            return
        try:
            result = self._command(c, m, None)
        except (ValueError, OverflowError) as e:
            self._text(f"command {c} denied: {e}")
            result = _DENIED
        self._ack(c, result, m)

    def _command(self, c: int, m, frame: int | None) -> int:
        """The result of command ``c`` (COMMAND_LONG fields; ``frame`` is COMMAND_INT's,
        None for COMMAND_LONG); ``ValueError`` for a parameter that must be a finite
        number and is not (NaN is "unused" only where MAVLink says so)."""
        if c == _CMD["DO_SET_MODE"]:
            result = self._cmd_set_mode(
                _whole(m.param2, "custom mode"), _whole(m.param3, "sub mode", 0)
            )
        elif c == _CMD["ARM_DISARM"]:
            result = self._cmd_arm(_number(m.param1, "arm"), _number(m.param2, "force", 0.0))
        elif c == _CMD["NAV_TAKEOFF"]:
            result = self._cmd_takeoff(m.param7, frame)
        elif c == _CMD["NAV_LAND"]:
            self._enter_mode(land_mode(self.personality))
            result = _ACCEPTED
        elif c == _CMD["NAV_RTL"]:
            self._enter_mode("RTL" if self.personality is Autopilot.ARDUPILOT else "AUTO.RTL")
            result = _ACCEPTED
        elif c == _CMD["DO_REPOSITION"]:
            result = self._cmd_reposition(m, frame)
        elif c == _CMD["DO_CHANGE_SPEED"]:
            result = self._cmd_change_speed(_number(m.param1, "speed type"), float(m.param2))
        elif c == _CMD["MISSION_START"]:
            result = self._cmd_set_mode(*self._auto_mode_numbers())
        elif c == _CMD["GET_HOME_POSITION"]:
            self._emit("HOME_POSITION")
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
        """COMMAND_INT: the commands of COMMAND_LONG (param1-4, then x, y and z as
        param5-7); NAV_TAKEOFF and DO_REPOSITION read x, y (1e-7 degrees) and z by the
        message's frame. Any other command: UNSUPPORTED."""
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
        del self.commands[:-1000]
        try:
            result = self._command(c, _Long, int(m.frame))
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

    def _auto_mode_numbers(self) -> tuple[int, int]:
        if self.personality is Autopilot.PX4:
            return PX4_MODES["AUTO.MISSION"]
        return ARDUCOPTER_MODES["AUTO"], 0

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
        if name == control_mode(self.personality) or name in _AUTO_MODES:
            if not self._has_position():
                self._text("Mode change failed: requires position")
                return _FAILED
            px4 = self.personality is Autopilot.PX4
            if px4 and name == "OFFBOARD" and not self._stream_alive():
                self._text("Switching to Offboard rejected: no setpoints")
                return _TEMP_REJECTED
        if name in _AUTO_MODES:
            why = self._mission_problem()
            if why:
                self._text(why)
                return _FAILED
            if name != self.mode:
                self._mission_restart()
        self._enter_mode(name)
        return _ACCEPTED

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

    def _cmd_arm(self, p1: float, p2: float) -> int:
        force = int(round(p2)) == FORCE_ARM_MAGIC
        if p1 >= 0.5:
            if self.armed:
                return _ACCEPTED
            if not force:
                ardu = self.personality is Autopilot.ARDUPILOT
                if ardu and self.mode in ("LAND", "RTL", "SMART_RTL"):
                    self._text("Arm: Mode not armable")
                    return _FAILED
                if ardu and self.mode == "AUTO" and not int(self.param("AUTO_OPTIONS")) & 1:
                    self._text("Arm: Mode not armable")
                    return _FAILED
                if not self.position_valid:
                    self._text("PreArm: Need Position Estimate")
                    return _FAILED
                if not self._ready():
                    self._text("PreArm: EKF not ready" if ardu else "Arming denied: GPS not ready")
                    return _DENIED
                if self.mode == "OFFBOARD" and not self._stream_alive():
                    self._text("Arming denied: offboard setpoints not streaming")
                    return _DENIED
            self.armed = True
            self._armed_since = self.t
            self._hold = self.position_enu
            self._home_enu = self.position_enu  # both autopilots set home where they arm
            self._emit("HOME_POSITION")
            return _ACCEPTED
        if not self.armed:
            return _ACCEPTED
        if self._pos[0, 0, 2] > self.p.airborne_altitude_m and not force:
            self._text("Disarm refused: flying")
            return _FAILED
        self._disarm()
        return _ACCEPTED

    def _cmd_takeoff(self, p7: float, frame: int | None = None) -> int:
        """NAV_TAKEOFF: ArduCopter climbs to param7 m above home (COMMAND_INT: frame
        GLOBAL_RELATIVE_ALT only, else DENIED); PX4 to param7 m AMSL (or, with a relative
        frame, above home; NaN or not above home: MIS_TAKEOFF_ALT). An altitude that is
        inf, or above the ceiling (:attr:`limits`), is DENIED with a STATUSTEXT."""
        ardu = self.personality is Autopilot.ARDUPILOT
        if frame is not None and ardu and frame != 3:
            return _DENIED
        if frame is not None and not ardu and frame not in (0, 3, 5, 6):
            return _DENIED
        p7 = float(p7)
        if math.isinf(p7) or (ardu and math.isnan(p7)):
            self._text(f"Takeoff denied: altitude {p7}")
            return _DENIED
        if not self.armed or not self._has_position():
            return _FAILED
        home_amsl = self.p.home_alt_m + float(self._home_enu[2])
        if ardu:
            if self.mode != "GUIDED" or not p7 > 0:
                return _FAILED
            alt = p7
        else:
            relative = frame in (3, 6)
            alt = p7 - (0.0 if relative else home_amsl) if math.isfinite(p7) else None
            if alt is None or alt <= 0:
                alt = self.param("MIS_TAKEOFF_ALT")
        why = altitude_problem(alt + float(self._home_enu[2]), self.limits)
        if why:
            self._text(f"Takeoff denied: {why}")
            return _DENIED
        if not ardu:
            self._enter_mode("AUTO.TAKEOFF")
        self._takeoff_alt = alt + float(self._home_enu[2])
        self.flying = True
        self._hold = self.position_enu
        return _ACCEPTED

    def _cmd_reposition(self, m, frame: int | None) -> int:
        """MAV_CMD_DO_REPOSITION: fly to latitude param5 / x, longitude param6 / y,
        altitude param7 / z (NaN, or INT32_MAX in x, y: where it is) with heading param4
        (deg; NaN: kept).
        ArduCopter: in GUIDED, or switching to it with param2 bit 0; PX4: switches to
        AUTO.LOITER with param2 bit 0 (else only in AUTO.LOITER). COMMAND_LONG's altitude
        is relative to home on ArduCopter, AMSL on PX4; COMMAND_INT's by its frame."""
        ardu = self.personality is Autopilot.ARDUPILOT
        change = int(_number(m.param2, "flags", 0.0)) & 1
        mode = "GUIDED" if ardu else "AUTO.LOITER"
        if self.mode != mode and not change:
            return _DENIED if ardu else _ACCEPTED
        is_int = frame is not None  # x, y in 1e-7 degrees, INT32_MAX for "where it is"
        if frame is None:
            frame = 3 if ardu else 0
        if frame not in (0, 3, 5, 6):
            return _UNSUPPORTED
        if not self._has_position():
            return _FAILED
        here = enu_to_ned(self.position_enu)
        lat_here, lon_here, alt_here = self.origin.to_geodetic(here)

        def coord(v: float, current: float, what: str) -> float:
            if is_int:
                return current if int(v) == 2**31 - 1 else int(v) * 1e-7
            return current if math.isnan(v) else _number(v, what)

        lat = coord(m.param5, lat_here, "latitude")
        lon = coord(m.param6, lon_here, "longitude")
        if not (abs(lat) <= 90.0 and abs(lon) <= 180.0):
            raise ValueError(f"latitude/longitude {lat}, {lon} out of range")
        home_amsl = self.p.home_alt_m + float(self._home_enu[2])
        if math.isnan(m.param7):
            alt = alt_here
        else:
            alt = _number(m.param7, "altitude") + (home_amsl if frame in (3, 6) else 0.0)
        goal = ned_to_enu(self.origin.to_local_ned(lat, lon, alt))
        _, psi = ned_to_enu(np.zeros(3), yaw=math.radians(_number(m.param4, "yaw", math.nan)))
        why = position_problem(goal, self.limits)
        if why:
            self._text(f"Reposition denied: {why}")
            return _DENIED
        why = fence_zones_breach(goal, self._fence_zones())
        if why:
            self._text(f"Reposition outside fence: {why}"[:50])
            return _FAILED
        if self.mode != mode:
            r = self._cmd_set_mode(*(
                (ARDUCOPTER_MODES[mode], 0) if ardu else PX4_MODES[mode]))  # fmt: skip
            if r != _ACCEPTED:
                return r
        if ardu:
            self._set_target(position_target(goal, psi))  # a guided destination
        else:
            self._reposition = position_target(goal, psi)  # Hold flies it
        return _ACCEPTED

    def _cmd_change_speed(self, kind: float, speed: float) -> int:
        """MAV_CMD_DO_CHANGE_SPEED: param1 the speed type (0 airspeed, read as ground
        speed, 1 ground speed, 2 climb, 3 descent), param2 the speed (m/s) the guided
        and mission flight of this mode use. ArduCopter denies a speed that is not above
        0; PX4 takes one (-1) as "back to the parameter's". Beyond the top speeds
        (:attr:`limits`), NaN or inf, or another type: DENIED with a STATUSTEXT."""
        k = int(kind) if kind == int(kind) else -1
        ardu = self.personality is Autopilot.ARDUPILOT
        if not math.isnan(speed) and speed <= 0 and k in (0, 1, 2, 3):
            if ardu:
                self._text("Change speed denied: not above 0")
                return _DENIED
            self._speed_cmd.pop(1 if k == 0 else k, None)
            return _ACCEPTED
        why = speed_problem(k, speed, self.limits)
        if why:
            self._text(f"Change speed denied: {why}")
            return _DENIED
        self._speed_cmd[1 if k == 0 else k] = float(speed)
        return _ACCEPTED

    def _set_target(self, target: Target | None) -> None:
        self.target = target
        self._att = None
        self._sp_time = self.t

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
            # PARAM_FLOAT, MISSION_INT, COMMAND_INT, SET_ATTITUDE_TARGET,
            # SET_POSITION_TARGET_LOCAL_NED and _GLOBAL_INT, MAVLINK2, MISSION_FENCE (not
            # FTP: MAVFTP is answered with a NAK); PX4 also PARAM_ENCODE_BYTEWISE
            caps = 2 | 4 | 8 | 64 | 128 | 256 | 8192 | 16384
            if self.personality is Autopilot.PX4:
                caps |= 16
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
        """ArduCopter's deprecated stream request: sets the stream's SR0_ rate (0 or
        start_stop 0: off), as ArduPilot does. PX4 does not implement it."""
        if self.personality is not Autopilot.ARDUPILOT:
            return
        sid = int(m.req_stream_id)
        ids = list(_STREAMS) if sid == 0 else [sid] if sid in _STREAMS else []
        rate = int(m.req_message_rate) if m.start_stop else 0
        for i in ids:
            name = _STREAMS[i][0]
            self.param_table[name] = (max(0, min(rate, 50)), self.param_table[name][1])
            self._apply_stream(i)

    def _apply_stream(self, stream_id: int) -> None:
        """Set the intervals of a stream's messages from its SR0_ parameter (Hz)."""
        name, msgs = _STREAMS[stream_id]
        hz = self.param(name)
        for n in msgs:
            self._intervals[n] = 1.0 / hz if hz > 0 else None
            self._next_due[n] = self.t

    def _on_SET_POSITION_TARGET_LOCAL_NED(self, m) -> None:
        """SET_POSITION_TARGET_LOCAL_NED: a position, velocity and/or acceleration target
        in the frames and type masks the autopilot reads (:mod:`.setpoints`); anything it
        cannot read is dropped with a STATUSTEXT (ArduCopter then stops and holds)."""
        if not self._for_me(m):
            return
        yaw = self._extra[0, 0, X8State.PSI]
        try:
            target = local_ned_target(
                self.personality, m.coordinate_frame, m.type_mask, (m.x, m.y, m.z),
                (m.vx, m.vy, m.vz), (m.afx, m.afy, m.afz), m.yaw, m.yaw_rate,
                self.position_enu, yaw,
            )  # fmt: skip
        except SetpointError as e:
            self._drop_setpoint(str(e))
            return
        if self._accept_target(target):
            frame = int(m.coordinate_frame)
            self.setpoint_frames[frame] = self.setpoint_frames.get(frame, 0) + 1

    def _on_SET_POSITION_TARGET_GLOBAL_INT(self, m) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT: as the local setpoint, the position geodetic
        (from the local origin, altitudes by the frame; :mod:`.setpoints`)."""
        if not self._for_me(m):
            return
        try:
            target = global_int_target(
                self.personality, m.coordinate_frame, m.type_mask, m.lat_int, m.lon_int,
                m.alt, (m.vx, m.vy, m.vz), (m.afx, m.afy, m.afz), m.yaw, m.yaw_rate,
                self.origin, self.p.home_alt_m + float(self._home_enu[2]),
            )  # fmt: skip
        except SetpointError as e:
            self._drop_setpoint(str(e))
            return
        self._accept_target(target)

    def _drop_setpoint(self, why: str) -> None:
        self._text(why)
        if self.personality is Autopilot.ARDUPILOT and self.mode == "GUIDED":
            self.target, self._att = None, None  # ArduCopter stops: hold here
            self._hold = self.position_enu

    def _accept_target(self, target: Target) -> bool:
        """Fly ``target`` unless its position lies outside the envelope
        (:attr:`limits`: the arena fence, the ceiling, the floor) or the uploaded
        fence; whether it was taken."""
        if target.has_position:
            why = position_problem(target.pos, self.limits)
            if why:
                self._drop_setpoint(f"setpoint dropped: {why}")
                return False
            pos = np.where(np.isfinite(target.pos), target.pos, self.position_enu)
            why = fence_zones_breach(pos, self._fence_zones())
            if why:
                self._drop_setpoint("setpoint dropped: outside the fence")
                return False
        self._count_setpoint()
        self._set_target(target)
        self.setpoints_received += 1
        vel = np.nan_to_num(np.asarray(target.vel, dtype=np.float64))
        rate = target.yaw_rate if math.isfinite(target.yaw_rate) else 0.0
        self.last_setpoint_enu = np.array([vel[0], vel[1], vel[2], rate])
        return True

    def _count_setpoint(self) -> None:
        """A setpoint arrived: PX4 counts the stream in any mode (for OFFBOARD)."""
        self._stream_time = self.t

    def _on_SET_ATTITUDE_TARGET(self, m) -> None:
        """SET_ATTITUDE_TARGET: attitude and thrust (ArduCopter: climb rate unless
        GUID_OPTIONS bit 3) for the X8's attitude loop (:func:`.setpoints.attitude_target`)."""
        if not self._for_me(m):
            return
        ardu = self.personality is Autopilot.ARDUPILOT
        if ardu:
            up, dn = self.param("WPNAV_SPEED_UP") / 100.0, self.param("WPNAV_SPEED_DN") / 100.0
        else:
            up, dn = self.param("MPC_Z_VEL_MAX_UP"), self.param("MPC_Z_VEL_MAX_DN")
        try:
            att = attitude_target(
                self.personality, m.type_mask, m.q,
                (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate), m.thrust,
                bool(int(self.param("GUID_OPTIONS")) & 8) if ardu else True, up, dn,
            )  # fmt: skip
        except SetpointError as e:
            self._drop_setpoint(str(e))
            return
        self._count_setpoint()
        self.target = None
        self._att = att
        self._sp_time = self.t
        self.setpoints_received += 1

    def _on_TIMESYNC(self, m) -> None:
        """TIMESYNC: a request (tc1 = 0) is answered with tc1 = the vehicle's time since
        boot (ns) and ts1 echoed; answers to the vehicle's own requests are not sent."""
        if int(m.tc1) != 0:
            return
        self._send("timesync", int(self.t * 1e9), int(m.ts1))

    def _on_FILE_TRANSFER_PROTOCOL(self, m) -> None:
        """MAVFTP: every request is answered with a NAK (error 10 FileNotFound for
        opening or listing, else 7 UnknownCommand), so a ground station falls back to
        the parameter and mission protocols at once."""
        if m.target_system not in (0, self.p.system_id):
            return
        payload = bytes(bytearray(m.payload))
        if len(payload) < 12:
            return
        seq = payload[0] | (payload[1] << 8)
        session, opcode = payload[2], payload[3]
        error = 10 if opcode in (3, 4, 6, 7) else 7  # ListDirectory, OpenFile*, Create*
        reply = bytearray(251)
        reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
        reply[2], reply[3], reply[4], reply[5] = session, 129, 1, opcode  # NAK, size 1
        reply[12] = error
        self._send("file_transfer_protocol", 0, m.get_srcSystem(), m.get_srcComponent(),
                   list(reply))  # fmt: skip

    # ------------------------------------------------------------------ missions
    def _peer(self, m) -> tuple[int, int]:
        return m.get_srcSystem(), m.get_srcComponent()

    def _send_all(self, out) -> None:
        for name, args in out:
            self._send(name, *args)

    def _home_item(self) -> MissionItem:
        lat, lon, alt = self.origin.to_geodetic(enu_to_ned(self._home_enu))
        return MissionItem(0, 0, NAV_WAYPOINT, 0, 1, (0.0, 0.0, 0.0, 0.0),
                           int(round(lat * 1e7)), int(round(lon * 1e7)), alt)  # fmt: skip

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
        return MissionItem(int(m.seq), int(m.frame), int(m.command), int(m.current),
                           int(m.autocontinue), params, lat, lon, float(m.z),
                           self._mission_type(m))  # fmt: skip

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
            out = self.missions.on_request_list(self._peer(m), self._mission_type(m),
                                                self._home_item())  # fmt: skip
            self._send_all(out)

    def _on_MISSION_REQUEST_INT(self, m) -> None:
        if self._for_me(m):
            self._send_all(self.missions.on_request(
                self._peer(m), int(m.seq), self._mission_type(m), self._home_item()))  # fmt: skip

    def _on_MISSION_REQUEST(self, m) -> None:
        if self._for_me(m):
            self._send_all(self.missions.on_request(
                self._peer(m), int(m.seq), self._mission_type(m), self._home_item(),
                as_int=False))  # fmt: skip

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
        """PARAM_SET: the value is taken and echoed, unless it is NaN or inf, not whole
        for an integer parameter or outside the parameter's range
        (:func:`~.limits.param_range`): then it is refused with a STATUSTEXT and the
        value kept is echoed. Unknown names are ignored."""
        pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
        pid = pid.rstrip("\0")
        if pid not in self.param_table:
            return
        ptype = self.param_table[pid][1]
        value = param_from_wire(m.param_value, ptype, self.personality)
        integer = ptype != MAV_PARAM_TYPE_REAL32
        why = param_problem(self.personality, pid, value, integer, self.limits)
        if why:
            self._text(why)
            self._send_param(self._param_names.index(pid))
            return
        self.param_table[pid] = (value, ptype)
        for sid, (name, _) in _STREAMS.items():
            if name == pid and self.personality is Autopilot.ARDUPILOT:
                self._apply_stream(sid)
        self._send_param(self._param_names.index(pid))

    def _send_param(self, index: int) -> None:
        name = self._param_names[index]
        value, ptype = self.param_table[name]
        wire = param_to_wire(value, ptype, self.personality)
        self._send("param_value", name.encode(), wire, ptype, len(self._param_names), index)

    # ------------------------------------------------------------------ behaviour
    def _ready(self) -> bool:
        """The simulated EKF and GPS are ready (``not_ready_s`` after boot)."""
        return self.t >= self.p.not_ready_s

    def _has_position(self) -> bool:
        """A position estimate: the test hook :attr:`position_valid` and readiness."""
        return self.position_valid and self._ready()

    def _stream_alive(self) -> bool:
        """PX4's offboard signal: a setpoint arrived within COM_OF_LOSS_T (its
        OffboardChecks); OFFBOARD and arming in it need it, its loss is the failsafe."""
        return self.t - self._stream_time <= self.param("COM_OF_LOSS_T")

    def _enter_mode(self, name: str) -> None:
        if name != self.mode:
            self._hold = self.position_enu
            self._rtl_phase, self._rtl_descending = 0, False
            if self.personality is Autopilot.ARDUPILOT or name != "OFFBOARD":
                self.target, self._att = None, None  # a new mode starts from a stop
            self._reposition = None
            self._speed_cmd.clear()  # a command's speeds last until the mode changes
            if name == "CIRCLE":
                self._start_circle()
        self.mode = name
        self._landed_since = None

    def _start_circle(self) -> None:
        """ArduCopter's CIRCLE: the centre lies CIRCLE_RADIUS (cm) ahead of the vehicle."""
        psi = float(self._extra[0, 0, X8State.PSI])
        r = max(self.param("CIRCLE_RADIUS"), 0.0) / 100.0
        pos = self.position_enu
        self._circle_centre = pos + r * np.array([math.cos(psi), math.sin(psi), 0.0])
        self._circle_angle = psi + math.pi  # the vehicle's bearing from the centre

    def _circle_command(self, pos: np.ndarray, dt: float) -> np.ndarray:
        """CIRCLE: a point that goes round the centre at CIRCLE_RATE (deg/s, positive
        clockwise from above), flown as a position target with its velocity as
        feed-forward, the nose to the centre; the altitude held."""
        r = max(self.param("CIRCLE_RADIUS"), 0.0) / 100.0
        w = -math.radians(self.param("CIRCLE_RATE"))  # ENU angles turn counter-clockwise
        self._circle_angle += w * dt
        a, c = self._circle_angle, self._circle_centre
        goal = (c[0] + r * math.cos(a), c[1] + r * math.sin(a), self._hold[2])
        vel = (-r * w * math.sin(a), r * w * math.cos(a), 0.0)
        face = math.atan2(c[1] - pos[1], c[0] - pos[0]) if r > 0 else math.nan
        return self._guide(Target(pos=goal, vel=vel, yaw=face), pos)

    def _disarm(self) -> None:
        self.armed = False
        self.flying = False
        self._takeoff_alt = None
        self.target, self._att, self._reposition = None, None, None

    def _guidance_limits(self) -> GuidanceLimits:
        """The position loop's limits from the autopilot's speed parameters (or a
        DO_CHANGE_SPEED command's speeds)."""
        xp = self.model.params
        if self.personality is Autopilot.ARDUPILOT:
            xy = self.param("WPNAV_SPEED") / 100.0
            up, dn = self.param("WPNAV_SPEED_UP") / 100.0, self.param("WPNAV_SPEED_DN") / 100.0
            yaw_max = math.pi / 2
        else:
            xy, up = self.param("MPC_XY_CRUISE"), self.param("MPC_Z_VEL_MAX_UP")
            dn = self.param("MPC_Z_VEL_MAX_DN")
            yaw_max = math.radians(self.param("MPC_YAWRAUTO_MAX"))
        if self._mis_speed is not None and self.mode in _AUTO_MODES:
            xy = self._mis_speed  # DO_CHANGE_SPEED replaces the cruise speed in a mission
        xy = self._speed_cmd.get(1, xy)  # a DO_CHANGE_SPEED command, for this mode
        up, dn = self._speed_cmd.get(2, up), self._speed_cmd.get(3, dn)
        return GuidanceLimits(xy, up, dn, self.p.hold_gain, xp.kp_vel_xy, xp.kp_vel_z,
                              self.p.yaw_gain, yaw_max)  # fmt: skip

    def _thrust_ratio(self) -> float:
        """Thrust as a fraction of hover thrust (from the rotor speeds), 0 on the floor."""
        if not (self.armed and self.flying):
            return 0.0
        w = self._extra[0, 0, X8State.W1 : X8State.W1 + 4]
        return float(np.sum(w * w) / (4.0 * self.model.params.hover_speed**2))

    def _update(self, dt: float) -> None:
        """Timeouts, failsafes, the battery and the fence (module docstring), in
        simulated time."""
        t = self.t
        ardu = self.personality is Autopilot.ARDUPILOT
        self._takeoff_ack_due()
        if not self._home_known and self._has_position():
            self._home_known = True  # home is set once there is a position: announced,
            self._emit("HOME_POSITION")  # as both autopilots announce a new home
        self._current_a = battery_current(self.battery, self.armed, self._thrust_ratio())
        self.battery_percent = drain(self.battery, self.battery_percent, self._current_a, dt)
        self._consumed_mah += self._current_a * dt / 3.6
        self._send_all(self.missions.poll(t))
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
            if not self._stream_alive():
                self._text("Offboard setpoints lost: failsafe", 2)
                self._enter_mode(_PX4_OBL_ACT.get(int(self.param("COM_OBL_RC_ACT")), "POSCTL"))
        # the uploaded fence (safety.fence_zones_breach)
        if self._fence and self.armed and self.flying:
            why = fence_zones_breach(self.position_enu, self._fence_zones())
            if why and not self._fence_breached:
                self._fence_breached = True
                self._fence_action(why)
            elif not why:
                self._fence_breached = False
        # an armed vehicle that never took off disarms itself
        if self.armed and not self.flying:
            limit = self.param("DISARM_DELAY") if ardu else self.param("COM_DISARM_PRFLT")
            if limit > 0 and t - self._armed_since > limit:
                self._text("Disarming: no takeoff")
                self._disarm()

    def _fence_zones(self) -> list:
        """The uploaded fence's zones in force: on ArduCopter only with FENCE_ENABLE."""
        if self.personality is Autopilot.ARDUPILOT and self.param("FENCE_ENABLE") == 0:
            return []
        return self._fence

    def _fence_action(self, why: str) -> None:
        """A fence breach: ArduCopter FENCE_ACTION (0 report, 1 RTL, 2 and others land),
        PX4 GF_ACTION (1 warn, 2 Hold, 3 Return, 5 Land)."""
        if self.personality is Autopilot.ARDUPILOT:
            self._text("Fence Breach", 2)
            action = int(self.param("FENCE_ACTION"))
            if action == 1 and self.mode not in _LAND_MODES:
                self._enter_mode("RTL")
            elif action >= 2 and self.mode != "LAND":
                self._enter_mode("LAND")
            return
        self._text("Geofence violated", 2)
        mode = {2: "AUTO.LOITER", 3: "AUTO.RTL", 5: "AUTO.LAND"}.get(int(self.param("GF_ACTION")))
        if mode is not None and self.mode != mode:
            self._enter_mode(mode)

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
            return self._climb(pos, out, "AUTO.LOITER" if mode == "AUTO.TAKEOFF" else None)
        if self._reposition is not None and mode == "AUTO.LOITER":
            self._hold = pos
            return self._guide(self._reposition, pos)
        if self.target is not None and mode == control_mode(self.personality):
            timeout = self.param("GUID_TIMEOUT") if mode == "GUIDED" else math.inf
            if self.target.has_position or self.t - self._sp_time <= timeout:
                self._hold = pos
                return self._guide(self.target, pos)
            self.target = None  # a velocity target timed out: stop and hold here
            self._hold = pos
            return np.zeros(4)
        if mode in _AUTO_MODES:
            return self._mission_command(pos, out)
        if mode == "CIRCLE" and self.flying:
            return self._circle_command(pos, self.p.physics_dt_s)
        if mode in _RTL_MODES and not self._rtl_descending:
            return self._return_home(pos, out)
        if mode in _LAND_MODES:
            out[2] = -self._land_speed()
        return out

    def _guide(self, target: Target, pos: np.ndarray) -> np.ndarray:
        return guidance_velocity(target, pos, self.velocity_enu,
                                 float(self._extra[0, 0, X8State.PSI]), self._hold,
                                 self._guidance_limits())  # fmt: skip

    def _climb(self, pos: np.ndarray, out: np.ndarray, then: str | None) -> np.ndarray:
        """A takeoff's climb to ``_takeoff_alt`` (at most the ceiling) where it is; then
        mode ``then``."""
        err = min(self._takeoff_alt, self.limits.ceiling_m) - pos[2]
        top = self.p.takeoff_speed
        out[2] = np.clip(self.p.takeoff_gain * err, -top, top)
        if abs(err) < self.p.takeoff_tolerance_m:
            self._takeoff_alt = None
            self._hold = np.array([self._hold[0], self._hold[1], pos[2]])
            if then is not None:
                self._enter_mode(then)
        return out

    def _land_speed(self) -> float:
        if self.personality is Autopilot.ARDUPILOT:
            return self.param("LAND_SPEED") / 100.0
        return self.param("MPC_LAND_SPEED")

    # ------------------------------------------------------------------ missions flown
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

    def _return_home(self, pos: np.ndarray, out: np.ndarray) -> np.ndarray:
        """RTL as the autopilots fly it: climb to the return altitude (``RTL_ALT`` cm,
        ``RTL_RETURN_ALT`` m) where it is, fly home at it, then land there."""
        ardu = self.personality is Autopilot.ARDUPILOT
        alt = self.param("RTL_ALT") / 100.0 if ardu else self.param("RTL_RETURN_ALT")
        alt = max(alt + float(self._home_enu[2]), pos[2])  # never down before home
        alt = min(alt, self.limits.ceiling_m)
        home = self._home_enu[:2]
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

    def _attitude_command(self) -> np.ndarray | None:
        """(4,) roll, pitch (rad), yaw rate (rad/s), thrust (N) for the X8's attitude loop
        from a fresh SET_ATTITUDE_TARGET in the control mode, else None (timed out after
        GUID_TIMEOUT / COM_OF_LOSS_T: hold)."""
        if self._att is None or self.mode != control_mode(self.personality):
            return None
        limit = self.param("GUID_TIMEOUT") if self.mode == "GUIDED" else self.param("COM_OF_LOSS_T")
        if self.t - self._sp_time > limit:
            self._att = None
            self._hold = self.position_enu
            return None
        a, xp, ex = self._att, self.model.params, self._extra[0, 0]
        t_max = 4.0 * xp.k_f * xp.rotor_speed_max**2
        if math.isfinite(a.thrust):
            thrust = a.thrust * t_max
        else:  # ArduCopter: a climb rate, flown through the X8's vertical velocity gain
            tilt = max(math.cos(ex[X8State.PHI]) * math.cos(ex[X8State.THETA]), xp.cos_tilt_floor)
            acc = xp.kp_vel_z * (a.climb_rate - self._vel[0, 0, 2])
            thrust = min(max(xp.mass * (xp.gravity + acc) / tilt, 0.0), t_max)
        err = (a.yaw - ex[X8State.PSI] + math.pi) % (2 * math.pi) - math.pi
        rate = np.clip(a.yaw_rate + self.p.yaw_gain * err, -math.pi, math.pi)
        return np.array([a.roll, a.pitch, rate, thrust])

    def _attitude_guard(self, att: np.ndarray) -> bool:
        """Whether the attitude command ``att`` (roll, pitch, yaw rate, thrust N) heads
        out of the envelope (:func:`~.limits.attitude_headed_out`): then the attitude
        target is dropped (a STATUSTEXT, at most one a second) and the vehicle holds
        where it is, clamped into the envelope, through the velocity loop."""
        xp = self.model.params
        ex = self._extra[0, 0]
        roll, pitch = (float(np.clip(a, -xp.tilt_max, xp.tilt_max)) for a in att[:2])
        psi = float(ex[X8State.PSI])
        # the thrust's direction in ENU for the X8's roll (phi), pitch (theta), yaw (psi)
        up = np.array([
            math.cos(psi) * math.sin(pitch) * math.cos(roll) + math.sin(psi) * math.sin(roll),
            math.sin(psi) * math.sin(pitch) * math.cos(roll) - math.cos(psi) * math.sin(roll),
            math.cos(pitch) * math.cos(roll),
        ])  # fmt: skip
        acc = up * float(att[3]) / xp.mass - np.array([0.0, 0.0, xp.gravity])
        why = attitude_headed_out(self._pos[0, 0], self._vel[0, 0], acc, self._lag, self.limits)
        if why is None:
            return False
        self._att = None
        self._hold = np.clip(self.position_enu, self.limits.low, self.limits.high)
        if self.t - self._guard_text_t >= 1.0:
            self._guard_text_t = self.t
            self._text(why)
        return True

    def _landing_now(self) -> bool:
        return self.mode in _LAND_MODES or (self.mode in _AUTO_MODES and self._auto_landing)

    def _fly(self, dt: float) -> None:
        """One tick of flight: the attitude target (unless it heads out of the
        envelope: :meth:`_attitude_guard`) or the mode's velocity command through the
        last-line clamp (:func:`~.limits.guard_velocity`), then the land detector."""
        if not self.armed:
            return
        att = self._attitude_command()
        xp = self.model.params
        if att is not None and self.flying and self._attitude_guard(att):
            att = None
        if att is not None:
            if not self.flying:
                if att[3] > xp.mass * xp.gravity:
                    self.flying = True
                else:
                    return
            self._cmd[0, 0] = att
            self.model.step_attitude(self._pos, self._vel, self._extra, self._cmd, self._floor,
                                     dt, self._active)  # fmt: skip
            return
        cmd = self._velocity_command()
        if not self.flying:
            if cmd[2] > self.p.liftoff_climb and self.mode == "OFFBOARD":
                self.flying = True
            else:
                return
        cmd = guard_velocity(cmd, self._pos[0, 0], self._vel[0, 0], self._lag, self.limits)
        self._cmd[0, 0] = cmd
        self.model.step(self._pos, self._vel, self._extra, self._cmd, self._floor, self._active, dt)
        on_floor = (
            self._pos[0, 0, 2] <= self.p.floor_tolerance_m
            and abs(self._vel[0, 0, 2]) < self.p.land_detect_speed
        )
        if on_floor and self._landing_now():
            if self._landed_since is None:
                self._landed_since = self.t
            wait = (
                self.p.land_detect_s
                if self.personality is Autopilot.ARDUPILOT
                else self.p.land_detect_s + self.param("COM_DISARM_LAND")
            )
            if self.t - self._landed_since >= wait:
                self._text("Landed: disarming")
                if self.mode in _AUTO_MODES:
                    self._send("mission_item_reached", self.missions.current)
                    self.missions.current = len(self.missions.mission())
                self._disarm()
                self._vel[:] = 0.0
        else:
            self._landed_since = None

    # ------------------------------------------------------------------ telemetry
    def _default_intervals(self) -> dict[str, float | None]:
        """s between two messages of each kind: PX4's default streams; ArduCopter's from
        its SR0_ stream rates (others only on request)."""
        out: dict[str, float | None] = {name: None for name in _MSG}
        if self.personality is Autopilot.PX4:
            out.update({n: 1.0 / hz for n, hz in _PX4_STREAMS.items()})
            return out
        for name, msgs in _STREAMS.values():
            hz = self.param(name)
            for n in msgs:
                out[n] = 1.0 / hz if hz > 0 else None
        return out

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
        if self.mode in _GUIDED_FLAG_MODES:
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
        if self._landing_now() and (self.mode not in _RTL_MODES or self._rtl_descending):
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
        ms = int(self.t * 1000) & 0xFFFFFFFF
        pos_ned = enu_to_ned(self._pos[0, 0])
        vel_ned = enu_to_ned(self._vel[0, 0])
        ex = self._extra[0, 0]
        roll, pitch, yaw = ned_attitude_from_x8(ex[X8State.PHI], ex[X8State.THETA], ex[X8State.PSI])
        rates = (float(ex[X8State.P]), -float(ex[X8State.Q]), -float(ex[X8State.R]))
        has_pos = self._has_position()
        lat, lon, amsl = self.origin.to_geodetic(pos_ned)
        home_z = float(self._home_enu[2])
        if name == "LOCAL_POSITION_NED":
            if has_pos:
                self._send("local_position_ned", ms, *map(float, pos_ned), *map(float, vel_ned))
        elif name == "ATTITUDE":
            self._send("attitude", ms, roll, pitch, yaw, *rates)
        elif name == "ATTITUDE_QUATERNION":
            q = quaternion_from_euler(roll, pitch, yaw)
            self._send("attitude_quaternion", ms, *map(float, q), *rates, [0.0] * 4)
        elif name == "SYS_STATUS":
            present, enabled, health = self._sys_status_bits()
            volt = battery_voltage(self.battery, self.battery_percent, self._current_a)
            self._send("sys_status", present, enabled, health, 200, int(round(volt * 1000)),
                       int(self._current_a * 100), int(round(self.battery_percent)), 0, 0, 0, 0, 0,
                       0)  # fmt: skip
        elif name == "BATTERY_STATUS":
            self._battery_status()
        elif name == "GLOBAL_POSITION_INT" and has_pos:
            self._send(
                "global_position_int",
                ms,
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(amsl * 1000),
                int((-pos_ned[2] - home_z) * 1000),
                int(vel_ned[0] * 100),
                int(vel_ned[1] * 100),
                int(vel_ned[2] * 100),
                int(math.degrees(yaw) % 360.0 * 100),
            )
        elif name == "GPS_RAW_INT":
            fix = 3 if has_pos else 1  # 3D fix, or no fix
            speed = math.hypot(vel_ned[0], vel_ned[1])
            cog = math.degrees(math.atan2(vel_ned[1], vel_ned[0])) % 360.0 if speed > 0.1 else 0
            n_sat = int(self.p.gps_satellites) if has_pos else 0
            eph = int(self.p.gps_hdop * 100) if has_pos else 65535
            self._send("gps_raw_int", int(self.t * 1e6), fix, int(round(lat * 1e7)),
                       int(round(lon * 1e7)), int(amsl * 1000), eph, eph, int(speed * 100),
                       int(cog * 100) % 36000, n_sat)  # fmt: skip
        elif name == "VFR_HUD":
            speed = float(math.hypot(vel_ned[0], vel_ned[1]))
            xp = self.model.params
            w = ex[X8State.W1 : X8State.W1 + 4] if self.armed else np.zeros(4)
            throttle = int(round(100.0 * float(np.sum(w * w)) / (4.0 * xp.rotor_speed_max**2)))
            heading = int(round(math.degrees(yaw))) % 360
            self._send("vfr_hud", speed, speed, heading, throttle, float(amsl),
                       float(-vel_ned[2]))  # fmt: skip
        elif name == "SYSTEM_TIME":
            self._send("system_time", self._unix_boot_us + int(self.t * 1e6), ms)
        elif name == "HOME_POSITION":
            h_ned = enu_to_ned(self._home_enu)
            hlat, hlon, halt = self.origin.to_geodetic(h_ned)
            self._send("home_position", int(round(hlat * 1e7)), int(round(hlon * 1e7)),
                       int(halt * 1000), *map(float, h_ned), [1.0, 0.0, 0.0, 0.0], 0.0,
                       0.0, 0.0)  # fmt: skip
        elif name == "EXTENDED_SYS_STATE":
            self._send("extended_sys_state", 0, self.landed_state())
        elif name == "MISSION_CURRENT":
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
        self._send("battery_status", 0, 0, 1, 32767, cells, int(self._current_a * 100),
                   int(self._consumed_mah), -1, int(round(pct)), time_left, state, [0] * 4, 0,
                   0)  # fmt: skip
