"""What the two autopilots the simulated vehicle imitates do differently, as data
(docs/mavlink.md, "Testing without hardware").

:func:`default_parameters` is each one's parameter table; the rest are the tables the
parts of :class:`~.sim_vehicle.SimVehicle` read where ArduCopter and PX4 part ways: the
flight software version each follows, their telemetry streams, the modes each failsafe
switches to, and which modes fly guided, land, return home or fly the mission.
"""

from __future__ import annotations

from .modes import MAV_PARAM_TYPE_REAL32, Autopilot

__all__ = [
    "default_parameters",
    "boot_mode",
    "SW_VERSION",
    "ARDUCOPTER_STREAMS",
    "PX4_STREAMS",
    "PX4_OFFBOARD_LOSS_MODE",
    "PX4_DATALINK_LOSS_MODE",
    "PX4_GEOFENCE_MODE",
    "GUIDED_FLAG_MODES",
    "LAND_MODES",
    "RTL_MODES",
    "AUTO_MODES",
]

_INT32 = 6
"""MAV_PARAM_TYPE_INT32."""

SW_VERSION = {Autopilot.ARDUPILOT: (4, 5, 7), Autopilot.PX4: (1, 15, 4)}
"""The flight software versions AUTOPILOT_VERSION reports (the releases whose behaviour
each personality follows)."""

ARDUCOPTER_STREAMS = {
    2: ("SR0_EXT_STAT", ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT")),
    6: ("SR0_POSITION", ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")),
    10: ("SR0_EXTRA1", ("ATTITUDE",)),
    11: ("SR0_EXTRA2", ("VFR_HUD",)),
    12: ("SR0_EXTRA3", ("SYSTEM_TIME", "BATTERY_STATUS")),
}
"""ArduCopter's streams (REQUEST_DATA_STREAM id -> its SR0_ rate parameter, Hz, and its
messages, as GCS_MAVLink_Parameters.cpp groups them; stream 0 is all of them)."""

PX4_STREAMS = {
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

PX4_OFFBOARD_LOSS_MODE = {
    0: "POSCTL",
    1: "ALTCTL",
    2: "POSCTL",
    3: "AUTO.RTL",
    4: "AUTO.LAND",
    5: "AUTO.LOITER",
}
"""COM_OBL_RC_ACT -> the mode PX4 falls back to when the offboard setpoints stop."""
PX4_DATALINK_LOSS_MODE = {1: "AUTO.LOITER", 2: "AUTO.RTL", 3: "AUTO.LAND"}
"""NAV_DLL_ACT -> the mode PX4 switches to when the ground station's heartbeat stops."""
PX4_GEOFENCE_MODE = {2: "AUTO.LOITER", 3: "AUTO.RTL", 5: "AUTO.LAND"}
"""GF_ACTION -> the mode PX4 switches to on a fence breach (1: a warning only)."""

GUIDED_FLAG_MODES = {"GUIDED", "OFFBOARD", "AUTO", "RTL", "LOITER", "POSHOLD", "BRAKE"}
GUIDED_FLAG_MODES |= {"CIRCLE"}
GUIDED_FLAG_MODES |= {"SMART_RTL", "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND", "AUTO.MISSION"}
GUIDED_FLAG_MODES |= {"AUTO.RTL"}
"""Modes whose heartbeat carries MAV_MODE_FLAG_GUIDED_ENABLED."""
LAND_MODES = {"LAND", "RTL", "SMART_RTL", "AUTO.LAND", "AUTO.RTL"}
"""Modes that end on the floor and disarm there."""
RTL_MODES = {"RTL", "SMART_RTL", "AUTO.RTL"}
"""Modes that climb, fly home and land (:meth:`~.sim_flight.FlightMixin._return_home`)."""
AUTO_MODES = {"AUTO", "AUTO.MISSION"}
"""Modes that fly the uploaded mission."""


def boot_mode(personality: Autopilot) -> str:
    """The mode the vehicle boots in: ArduCopter STABILIZE, PX4 POSCTL."""
    return "STABILIZE" if personality is Autopilot.ARDUPILOT else "POSCTL"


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
