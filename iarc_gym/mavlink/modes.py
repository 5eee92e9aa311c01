"""Flight modes and heartbeat encodings of the two autopilots (docs/mavlink.md, "State
from the vehicle" and "Velocity control in guided flight").

ArduCopter puts its mode number in HEARTBEAT.custom_mode. PX4 packs a main mode into
bits 16-23 and a sub mode into bits 24-31 of custom_mode; DO_SET_MODE then takes the
main mode in param2 and the sub mode in param3.
"""

from __future__ import annotations

import struct
from enum import Enum

__all__ = [
    "Autopilot",
    "ARDUCOPTER_MODES",
    "PX4_MODES",
    "MAV_AUTOPILOT_ARDUPILOTMEGA",
    "MAV_AUTOPILOT_PX4",
    "MAV_MODE_FLAG_SAFETY_ARMED",
    "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED",
    "MAV_MODE_FLAG_GUIDED_ENABLED",
    "MAV_MODE_FLAG_STABILIZE_ENABLED",
    "FORCE_ARM_MAGIC",
    "control_mode",
    "land_mode",
    "mode_name",
    "mode_number",
    "px4_custom_mode",
    "param_to_wire",
    "param_from_wire",
    "MAV_PARAM_TYPE_REAL32",
]

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_SAFETY_ARMED = 128
FORCE_ARM_MAGIC = 21196
"""ARM_DISARM param2 that skips the pre-arm checks: never sent by the adapter."""


class Autopilot(str, Enum):
    """Autopilot families the adapter and the simulated vehicle know."""

    ARDUPILOT = "arducopter"
    PX4 = "px4"

    @classmethod
    def from_heartbeat(cls, autopilot: int) -> Autopilot:
        """The family of HEARTBEAT.autopilot; ``ValueError`` for any other autopilot."""
        if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
            return cls.ARDUPILOT
        if autopilot == MAV_AUTOPILOT_PX4:
            return cls.PX4
        raise ValueError(f"unsupported autopilot id {autopilot} (ArduPilot 3 or PX4 12)")


ARDUCOPTER_MODES = {
    "STABILIZE": 0,
    "ALT_HOLD": 2,
    "AUTO": 3,
    "GUIDED": 4,
    "LOITER": 5,
    "RTL": 6,
    "CIRCLE": 7,
    "LAND": 9,
    "POSHOLD": 16,
    "BRAKE": 17,
    "SMART_RTL": 21,
}
"""ArduCopter mode name -> custom_mode number (docs/mavlink.md, "State from the vehicle")."""

PX4_MODES = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "AUTO.TAKEOFF": (4, 2),
    "AUTO.LOITER": (4, 3),
    "AUTO.MISSION": (4, 4),
    "AUTO.RTL": (4, 5),
    "AUTO.LAND": (4, 6),
    "ACRO": (5, 0),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}
"""PX4 mode name -> (main mode, sub mode) (docs/mavlink.md, "State from the vehicle")."""

_CONTROL = {Autopilot.ARDUPILOT: "GUIDED", Autopilot.PX4: "OFFBOARD"}
_LAND = {Autopilot.ARDUPILOT: "LAND", Autopilot.PX4: "AUTO.LAND"}


def control_mode(autopilot: Autopilot) -> str:
    """The mode in which the vehicle follows velocity setpoints (GUIDED or OFFBOARD)."""
    return _CONTROL[Autopilot(autopilot)]


def land_mode(autopilot: Autopilot) -> str:
    """The autopilot's landing mode (LAND or AUTO.LAND)."""
    return _LAND[Autopilot(autopilot)]


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """HEARTBEAT.custom_mode of a PX4 (main, sub) mode: main in bits 16-23, sub 24-31."""
    return ((int(main) & 0xFF) << 16) | ((int(sub) & 0xFF) << 24)


def mode_number(autopilot: Autopilot, name: str) -> int:
    """The custom_mode that a heartbeat reports for mode ``name`` of ``autopilot``."""
    autopilot = Autopilot(autopilot)
    table = ARDUCOPTER_MODES if autopilot is Autopilot.ARDUPILOT else PX4_MODES
    if name not in table:
        raise ValueError(f"unknown {autopilot.value} mode {name!r}; known: {', '.join(table)}")
    if autopilot is Autopilot.ARDUPILOT:
        return ARDUCOPTER_MODES[name]
    return px4_custom_mode(*PX4_MODES[name])


def mode_name(autopilot: Autopilot, custom_mode: int) -> str:
    """The name of a heartbeat's custom_mode, or ``"MODE(n)"`` when unknown. PX4 sub
    modes count only under main mode AUTO (4)."""
    autopilot = Autopilot(autopilot)
    cm = int(custom_mode)
    if autopilot is Autopilot.ARDUPILOT:
        for name, n in ARDUCOPTER_MODES.items():
            if n == cm:
                return name
        return f"MODE({cm})"
    main, sub = (cm >> 16) & 0xFF, (cm >> 24) & 0xFF
    for name, (m, s) in PX4_MODES.items():
        if m == main and (s == sub or main != 4):
            return name
    return f"MODE({main}.{sub})"


_INT_TYPES = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
"""MAV_PARAM_TYPE (UINT8 .. INT32) -> struct format of the value's bytes."""
MAV_PARAM_TYPE_REAL32 = 9


def param_to_wire(value: float, param_type: int, autopilot: Autopilot) -> float:
    """The float that PARAM_VALUE/PARAM_SET carries for ``value``: ArduPilot casts
    integers to float; PX4 copies an integer's bytes into the float ("bytewise"). The
    integers whose bytes form a signalling NaN (-8388607 to -4194305 and 2139095041 to
    2143289343) do not survive a Python float; no parameter takes such values."""
    if Autopilot(autopilot) is Autopilot.PX4 and param_type in _INT_TYPES:
        raw = struct.pack(_INT_TYPES[param_type], int(value)).ljust(4, b"\0")
        return struct.unpack("<f", raw)[0]
    return float(value)


def param_from_wire(wire: float, param_type: int, autopilot: Autopilot) -> float:
    """The inverse of :func:`param_to_wire`: the parameter's value as a number."""
    if Autopilot(autopilot) is Autopilot.PX4 and param_type in _INT_TYPES:
        fmt = _INT_TYPES[param_type]
        raw = struct.pack("<f", wire)[: struct.calcsize(fmt)]
        return float(struct.unpack(fmt, raw)[0])
    return float(wire)
