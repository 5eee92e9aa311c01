"""Guided flight through the adapter: modes, arming, takeoff, the velocity setpoints and
landing (:class:`GuidedFlightMixin`, a part of :class:`~.vehicle.MavlinkVehicle`).

GUIDED on ArduCopter, OFFBOARD on PX4, whose setpoint stream is kept alive while the
adapter waits; every setpoint is one SET_POSITION_TARGET_LOCAL_NED in velocity (and yaw
rate), converted to NED by :mod:`.frames` (docs/mavlink.md, "Velocity control in guided
flight").
"""

from __future__ import annotations

import math
import time

import numpy as np

from .frames import enu_to_ned
from .modes import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    PX4_MODES,
    Autopilot,
    control_mode,
    land_mode,
    mode_number,
)
from .safety import SafetyError, clamp_command
from .vehicle_link import RESULT_ACCEPTED, CommandError, Telemetry

__all__ = ["GuidedFlightMixin", "ArmingError", "VELOCITY_ONLY_MASK", "VELOCITY_YAW_RATE_MASK"]

VELOCITY_ONLY_MASK = 0b110111000111
"""SET_POSITION_TARGET_LOCAL_NED type_mask: ignore all but vx, vy, vz (3527)."""
VELOCITY_YAW_RATE_MASK = 1479
"""The same, also using yaw_rate (docs/mavlink.md, "Velocity control in guided flight")."""

_CMD_DO_SET_MODE = 176
_CMD_ARM_DISARM = 400
_CMD_NAV_TAKEOFF = 22
_MAV_FRAME_LOCAL_NED = 1


class ArmingError(SafetyError):
    """Arming refused: a pre-arm check of the adapter failed, or the autopilot said no."""


class GuidedFlightMixin:
    """Modes, arming and setpoints of :class:`~.vehicle.MavlinkVehicle`.

    State (set by its ``__init__``): ``_last_cmd`` ((4,) ENU m/s and rad/s, the last
    command sent) and ``_last_cmd_time`` (the watchdog's), ``_in_control``,
    ``_in_stream`` (PX4: ``_last_cmd`` keeps streaming while the adapter waits) with
    ``_last_stream``, ``setpoints_sent``.
    """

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
        if r != RESULT_ACCEPTED:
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
        if r != RESULT_ACCEPTED:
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
        if r != RESULT_ACCEPTED:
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
            if r != RESULT_ACCEPTED:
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
            if r != RESULT_ACCEPTED:
                raise CommandError(f"land refused (MAV_RESULT {r})")
        if wait:
            end = time.monotonic() + self.link.land_timeout_s
            while time.monotonic() < end:
                if not self.tick().armed:
                    return
                time.sleep(self.link.poll_s)
            raise TimeoutError("the vehicle did not land and disarm in time")
