"""Commands the simulated vehicle answers: COMMAND_LONG, COMMAND_INT and SET_MODE
(:class:`CommandsMixin`, a part of :class:`~.sim_vehicle.SimVehicle`).

Each command's parameters are checked (a parameter that must be a finite number and is
not: DENIED with a STATUSTEXT; NaN means "unused" only where MAVLink says so), then it is
handed to the part that owns it: modes and arming (:mod:`.sim_modes`), telemetry
(:mod:`.sim_telemetry`); takeoff, reposition and change of speed are here. A long-running
NAV_TAKEOFF may be answered IN_PROGRESS, then with its final result
(``SimVehicleParams.takeoff_in_progress``).
"""

from __future__ import annotations

import math

import numpy as np

from .frames import enu_to_ned, ned_to_enu
from .limits import altitude_problem, position_problem, speed_problem
from .modes import ARDUCOPTER_MODES, PX4_MODES, Autopilot, land_mode
from .safety import fence_zones_breach
from .setpoints import Target, position_target
from .sim_link import ACCEPTED, DENIED, FAILED, IN_PROGRESS, UNSUPPORTED

__all__ = ["CommandsMixin", "CMD"]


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


CMD = dict(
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
"""MAV_CMD numbers of the commands the vehicle answers (anything else: UNSUPPORTED)."""
_INT_COMMANDS = frozenset(CMD.values())
"""The commands COMMAND_INT carries here (NAV_TAKEOFF and DO_REPOSITION by its frame)."""


class CommandsMixin:
    """The command dispatch of :class:`~.sim_vehicle.SimVehicle`.

    State (:meth:`_init_commands`): the records ``commands`` (id and params of each
    COMMAND_LONG / COMMAND_INT) and ``confirmations``; ``_takeoff_ack`` (the ground
    station awaiting a takeoff's final COMMAND_ACK); ``_speed_cmd`` (DO_CHANGE_SPEED's
    speeds, m/s, by speed type, until the mode changes); ``_reposition`` (PX4: the
    DO_REPOSITION target that AUTO.LOITER flies).
    """

    def _init_commands(self) -> None:
        self.commands: list[tuple[int, tuple[float, ...]]] = []
        self.confirmations: list[int] = []
        """The confirmation field of each COMMAND_LONG (a resend counts up)."""
        self._takeoff_ack: tuple[int, int] | None = None  # (system, component) awaiting it
        self._speed_cmd: dict[int, float] = {}  # DO_CHANGE_SPEED's speeds (m/s) by type
        self._reposition: Target | None = None  # PX4: DO_REPOSITION's target in Hold

    def _ack(self, command: int, result: int, m=None) -> None:
        ts = m.get_srcSystem() if m is not None else 0
        tc = m.get_srcComponent() if m is not None else 0
        if command == CMD["NAV_TAKEOFF"] and self.p.takeoff_in_progress:
            if result == ACCEPTED or self._takeoff_ack is not None:
                self._takeoff_ack = (ts, tc)  # the final result when the climb ends
                result = IN_PROGRESS
        self._send("command_ack", command, result, 0, 0, ts, tc)

    def _takeoff_ack_due(self) -> None:
        """A NAV_TAKEOFF answered IN_PROGRESS has ended: its final COMMAND_ACK."""
        if self._takeoff_ack is None or self._takeoff_alt is not None:
            return
        ts, tc = self._takeoff_ack
        self._takeoff_ack = None
        result = ACCEPTED if self.armed and self.flying else FAILED
        self._send("command_ack", CMD["NAV_TAKEOFF"], result, 100, 0, ts, tc)

    def _on_COMMAND_LONG(self, m) -> None:
        if not self._for_me(m):
            return
        params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self.commands.append((int(m.command), params))
        del self.commands[:-1000]  # the latest only
        self.confirmations.append(int(m.confirmation))
        del self.confirmations[:-1000]
        c = int(m.command)
        if c == CMD["NAV_TAKEOFF"] and self._takeoff_ack is not None:
            self._ack(c, IN_PROGRESS, m)  # a resend of the running takeoff
            return
        try:
            result = self._command(c, m, None)
        except (ValueError, OverflowError) as e:
            self._text(f"command {c} denied: {e}")
            result = DENIED
        self._ack(c, result, m)

    def _command(self, c: int, m, frame: int | None) -> int:
        """The result of command ``c`` (COMMAND_LONG fields; ``frame`` is COMMAND_INT's,
        None for COMMAND_LONG); ``ValueError`` for a parameter that must be a finite
        number and is not (NaN is "unused" only where MAVLink says so)."""
        if c == CMD["DO_SET_MODE"]:
            result = self._cmd_set_mode(
                _whole(m.param2, "custom mode"), _whole(m.param3, "sub mode", 0)
            )
        elif c == CMD["ARM_DISARM"]:
            result = self._cmd_arm(_number(m.param1, "arm"), _number(m.param2, "force", 0.0))
        elif c == CMD["NAV_TAKEOFF"]:
            result = self._cmd_takeoff(m.param7, frame)
        elif c == CMD["NAV_LAND"]:
            self._enter_mode(land_mode(self.personality))
            result = ACCEPTED
        elif c == CMD["NAV_RTL"]:
            self._enter_mode("RTL" if self.personality is Autopilot.ARDUPILOT else "AUTO.RTL")
            result = ACCEPTED
        elif c == CMD["DO_REPOSITION"]:
            result = self._cmd_reposition(m, frame)
        elif c == CMD["DO_CHANGE_SPEED"]:
            result = self._cmd_change_speed(_number(m.param1, "speed type"), float(m.param2))
        elif c == CMD["MISSION_START"]:
            result = self._cmd_set_mode(*self._auto_mode_numbers())
        elif c == CMD["GET_HOME_POSITION"]:
            self._emit("HOME_POSITION")
            result = ACCEPTED
        elif c == CMD["SET_MESSAGE_INTERVAL"]:
            result = self._cmd_interval(
                _whole(m.param1, "message id"), _number(m.param2, "interval")
            )
        elif c in (CMD["REQUEST_MESSAGE"], CMD["REQUEST_AUTOPILOT_CAPABILITIES"]):
            result = self._cmd_request_message(148 if c == 520 else _whole(m.param1, "message id"))
        else:
            result = UNSUPPORTED
        return result

    def _on_COMMAND_INT(self, m) -> None:
        """COMMAND_INT: the commands of COMMAND_LONG (param1-4, then x, y and z as
        param5-7); NAV_TAKEOFF and DO_REPOSITION read x, y (1e-7 degrees) and z by the
        message's frame. Any other command: UNSUPPORTED."""
        if not self._for_me(m):
            return
        c = int(m.command)
        if c not in _INT_COMMANDS:
            self._ack(c, UNSUPPORTED, m)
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
            result = DENIED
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

    def _cmd_takeoff(self, p7: float, frame: int | None = None) -> int:
        """NAV_TAKEOFF: ArduCopter climbs to param7 m above home (COMMAND_INT: frame
        GLOBAL_RELATIVE_ALT only, else DENIED); PX4 to param7 m AMSL (or, with a relative
        frame, above home; NaN or not above home: MIS_TAKEOFF_ALT). An altitude that is
        inf, or above the ceiling (:attr:`limits`), is DENIED with a STATUSTEXT."""
        ardu = self.personality is Autopilot.ARDUPILOT
        if frame is not None and ardu and frame != 3:
            return DENIED
        if frame is not None and not ardu and frame not in (0, 3, 5, 6):
            return DENIED
        p7 = float(p7)
        if math.isinf(p7) or (ardu and math.isnan(p7)):
            self._text(f"Takeoff denied: altitude {p7}")
            return DENIED
        if not self.armed or not self._has_position():
            return FAILED
        home_amsl = self.p.home_alt_m + float(self._home_enu[2])
        if ardu:
            if self.mode != "GUIDED" or not p7 > 0:
                return FAILED
            alt = p7
        else:
            relative = frame in (3, 6)
            alt = p7 - (0.0 if relative else home_amsl) if math.isfinite(p7) else None
            if alt is None or alt <= 0:
                alt = self.param("MIS_TAKEOFF_ALT")
        why = altitude_problem(alt + float(self._home_enu[2]), self.limits)
        if why:
            self._text(f"Takeoff denied: {why}")
            return DENIED
        if not ardu:
            self._enter_mode("AUTO.TAKEOFF")
        self._takeoff_alt = alt + float(self._home_enu[2])
        self.flying = True
        self._hold = self.position_enu
        return ACCEPTED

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
            return DENIED if ardu else ACCEPTED
        is_int = frame is not None  # x, y in 1e-7 degrees, INT32_MAX for "where it is"
        if frame is None:
            frame = 3 if ardu else 0
        if frame not in (0, 3, 5, 6):
            return UNSUPPORTED
        if not self._has_position():
            return FAILED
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
            return DENIED
        why = fence_zones_breach(goal, self._fence_zones())
        if why:
            self._text(f"Reposition outside fence: {why}"[:50])
            return FAILED
        if self.mode != mode:
            r = self._cmd_set_mode(*((ARDUCOPTER_MODES[mode], 0) if ardu else PX4_MODES[mode]))
            if r != ACCEPTED:
                return r
        if ardu:
            self._set_target(position_target(goal, psi))  # a guided destination
        else:
            self._reposition = position_target(goal, psi)  # Hold flies it
        return ACCEPTED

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
                return DENIED
            self._speed_cmd.pop(1 if k == 0 else k, None)
            return ACCEPTED
        why = speed_problem(k, speed, self.limits)
        if why:
            self._text(f"Change speed denied: {why}")
            return DENIED
        self._speed_cmd[1 if k == 0 else k] = float(speed)
        return ACCEPTED
