"""Modes and arming of the simulated vehicle: DO_SET_MODE, ARM_DISARM, the pre-arm and
mode checks, and the failsafes that change the mode (:class:`ModesMixin`, a part of
:class:`~.sim_vehicle.SimVehicle`).

GUIDED / OFFBOARD and the mission need a position estimate (and OFFBOARD a setpoint
stream); arming needs a position estimate and readiness (``not_ready_s`` after boot), on
ArduCopter a mode that may be armed in; both set home where they arm. A ground station
that stops sending heartbeats triggers ArduCopter's FS_GCS_* or PX4's NAV_DLL_ACT; PX4
leaves OFFBOARD for COM_OBL_RC_ACT when its setpoints stop; an armed vehicle that never
takes off disarms after DISARM_DELAY / COM_DISARM_PRFLT (docs/mavlink.md, "Testing
without hardware"). What each mode flies is :mod:`.sim_flight`.
"""

from __future__ import annotations

import numpy as np

from .modes import ARDUCOPTER_MODES, FORCE_ARM_MAGIC, PX4_MODES, Autopilot, control_mode, mode_name
from .sim_link import ACCEPTED, DENIED, FAILED, TEMP_REJECTED
from .sim_personality import (
    AUTO_MODES,
    PX4_DATALINK_LOSS_MODE,
    PX4_OFFBOARD_LOSS_MODE,
    boot_mode,
)

__all__ = ["ModesMixin"]


class ModesMixin:
    """Modes and arming of :class:`~.sim_vehicle.SimVehicle`.

    State (:meth:`_init_modes`): ``mode`` (the autopilot's mode name, :mod:`.modes`),
    ``armed``, ``flying`` (taken off and not yet landed), ``position_valid`` (test hook:
    False withdraws the position estimate), ``_armed_since`` (s) and ``_home_enu`` (m,
    home: where it armed).
    """

    def _init_modes(self) -> None:
        self.armed = False
        self.mode = boot_mode(self.personality)
        self.flying = False
        self.position_valid = True
        self._armed_since = 0.0
        self._home_enu = np.zeros(3)  # m, home (set at arming)

    def _auto_mode_numbers(self) -> tuple[int, int]:
        if self.personality is Autopilot.PX4:
            return PX4_MODES["AUTO.MISSION"]
        return ARDUCOPTER_MODES["AUTO"], 0

    def _cmd_set_mode(self, p2: float, p3: float) -> int:
        if self.personality is Autopilot.PX4:
            main, sub = int(p2), int(p3)
            names = [n for n, (a, b) in PX4_MODES.items() if a == main and (b == sub or a != 4)]
            if not names:
                return FAILED
            name = names[0]
        else:
            name = mode_name(self.personality, int(p2))
            if name not in ARDUCOPTER_MODES:
                return FAILED
        if name == control_mode(self.personality) or name in AUTO_MODES:
            if not self._has_position():
                self._text("Mode change failed: requires position")
                return FAILED
            px4 = self.personality is Autopilot.PX4
            if px4 and name == "OFFBOARD" and not self._stream_alive():
                self._text("Switching to Offboard rejected: no setpoints")
                return TEMP_REJECTED
        if name in AUTO_MODES:
            why = self._mission_problem()
            if why:
                self._text(why)
                return FAILED
            if name != self.mode:
                self._mission_restart()
        self._enter_mode(name)
        return ACCEPTED

    def _cmd_arm(self, p1: float, p2: float) -> int:
        force = int(round(p2)) == FORCE_ARM_MAGIC
        if p1 >= 0.5:
            if self.armed:
                return ACCEPTED
            if not force:
                ardu = self.personality is Autopilot.ARDUPILOT
                if ardu and self.mode in ("LAND", "RTL", "SMART_RTL"):
                    self._text("Arm: Mode not armable")
                    return FAILED
                if ardu and self.mode == "AUTO" and not int(self.param("AUTO_OPTIONS")) & 1:
                    self._text("Arm: Mode not armable")
                    return FAILED
                if not self.position_valid:
                    self._text("PreArm: Need Position Estimate")
                    return FAILED
                if not self._ready():
                    self._text("PreArm: EKF not ready" if ardu else "Arming denied: GPS not ready")
                    return DENIED
                if self.mode == "OFFBOARD" and not self._stream_alive():
                    self._text("Arming denied: offboard setpoints not streaming")
                    return DENIED
            self.armed = True
            self._armed_since = self.t
            self._hold = self.position_enu
            self._home_enu = self.position_enu  # both autopilots set home where they arm
            self._emit("HOME_POSITION")
            return ACCEPTED
        if not self.armed:
            return ACCEPTED
        if self._pos[0, 0, 2] > self.p.airborne_altitude_m and not force:
            self._text("Disarm refused: flying")
            return FAILED
        self._disarm()
        return ACCEPTED

    def _ready(self) -> bool:
        """The simulated EKF and GPS are ready (``not_ready_s`` after boot)."""
        return self.t >= self.p.not_ready_s

    def _has_position(self) -> bool:
        """A position estimate: the test hook :attr:`position_valid` and readiness."""
        return self.position_valid and self._ready()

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

    def _disarm(self) -> None:
        self.armed = False
        self.flying = False
        self._takeoff_alt = None
        self.target, self._att, self._reposition = None, None, None

    def _link_failsafes(self) -> None:
        """The ground-station loss (ArduCopter FS_GCS_ENABLE after FS_GCS_TIMEOUT of
        heartbeats from SYSID_MYGCS: LAND; PX4 NAV_DLL_ACT after COM_DL_LOSS_T) and
        PX4's offboard loss (COM_OBL_RC_ACT after COM_OF_LOSS_T without a setpoint)."""
        t = self.t
        ardu = self.personality is Autopilot.ARDUPILOT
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
                    action = int(self.param("NAV_DLL_ACT"))
                    self._enter_mode(PX4_DATALINK_LOSS_MODE.get(action, "AUTO.LAND"))
        if not ardu and self.mode == "OFFBOARD":
            if not self._stream_alive():
                self._text("Offboard setpoints lost: failsafe", 2)
                action = int(self.param("COM_OBL_RC_ACT"))
                self._enter_mode(PX4_OFFBOARD_LOSS_MODE.get(action, "POSCTL"))

    def _disarm_unflown(self) -> None:
        """An armed vehicle that has not taken off disarms itself after DISARM_DELAY
        (ArduCopter) or COM_DISARM_PRFLT (PX4) s."""
        if self.armed and not self.flying:
            ardu = self.personality is Autopilot.ARDUPILOT
            limit = self.param("DISARM_DELAY") if ardu else self.param("COM_DISARM_PRFLT")
            if limit > 0 and self.t - self._armed_since > limit:
                self._text("Disarming: no takeoff")
                self._disarm()
