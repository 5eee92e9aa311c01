"""Flying a real vehicle over MAVLink, and a simulated one to prove it against.

- :class:`MavlinkVehicle` (:mod:`.vehicle`): the adapter, with the safety layer of
  :mod:`.safety` on by default.
- :class:`RealVehicleEnv` (:mod:`.real_env`): Mission 7a with the vehicle as the UAV.
- :class:`SimVehicle` (:mod:`.sim_vehicle`): the suite's X8 behind an ArduCopter- or
  PX4-like MAVLink interface, on UDP, with its setpoint readers (:mod:`.setpoints`), its
  mission protocol (:mod:`.mission`) and battery (:class:`BatteryParams`,
  :mod:`.battery`).

Each vehicle is a class of small parts, one module each. The adapter: its link and
reader (:mod:`.vehicle_link`), safety supervisor (:mod:`.vehicle_supervisor`), guided
flight (:mod:`.vehicle_flight`), parameters and RC (:mod:`.vehicle_params`). The
simulated vehicle: its link (:mod:`.sim_link`), the personalities' data
(:mod:`.sim_personality`), parameters (:mod:`.sim_params`), modes and arming
(:mod:`.sim_modes`), flight (:mod:`.sim_flight`), setpoints (:mod:`.sim_setpoints`),
commands (:mod:`.sim_commands`), missions and fences (:mod:`.sim_missions`), telemetry
(:mod:`.sim_telemetry`). Pure helpers shared by both: :mod:`.frames`, :mod:`.modes`,
:mod:`.limits`, :mod:`.safety`.

pymavlink comes with the ``mavlink`` extra (``pip install 'iarc-gym[mavlink]'``); the
names here import without it and raise an ``ImportError`` naming the extra when used.
"""

from __future__ import annotations

from importlib import import_module

from ._deps import MAVLINK_EXTRA_HINT
from .battery import BatteryParams
from .frames import enu_to_ned, ned_to_enu
from .safety import ActuationDisabled, SafetyError, SafetyEvent, SafetyParams

__all__ = [
    "MavlinkVehicle",
    "LinkParams",
    "Telemetry",
    "ArmingError",
    "CommandError",
    "RealVehicleEnv",
    "SimVehicle",
    "SimVehicleParams",
    "BatteryParams",
    "SafetyParams",
    "SafetyEvent",
    "SafetyError",
    "ActuationDisabled",
    "enu_to_ned",
    "ned_to_enu",
    "MAVLINK_EXTRA_HINT",
]

_LAZY = {
    "MavlinkVehicle": ".vehicle",
    "LinkParams": ".vehicle",
    "Telemetry": ".vehicle",
    "ArmingError": ".vehicle",
    "CommandError": ".vehicle",
    "RealVehicleEnv": ".real_env",
    "SimVehicle": ".sim_vehicle",
    "SimVehicleParams": ".sim_vehicle",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
