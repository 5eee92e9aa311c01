"""Setpoints the simulated vehicle takes: SET_POSITION_TARGET_LOCAL_NED and _GLOBAL_INT,
SET_ATTITUDE_TARGET (:class:`SetpointsMixin`, a part of :class:`~.sim_vehicle.SimVehicle`).

Each is read as its autopilot reads it (:mod:`.setpoints`); what it cannot read, or a
position outside the envelope (:mod:`.limits`) or the uploaded fence, is dropped with a
STATUSTEXT (ArduCopter then stops and holds). An attitude target is flown through the X8's
attitude loop while fresh (GUID_TIMEOUT, COM_OF_LOSS_T), unless it heads out of the
envelope (docs/mavlink.md, "Setpoints the simulated vehicle follows", "Limits of the
simulated vehicle").
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle import X8State
from .limits import attitude_headed_out, position_problem
from .modes import Autopilot, control_mode
from .safety import fence_zones_breach
from .setpoints import (
    SetpointError,
    Target,
    attitude_target,
    global_int_target,
    local_ned_target,
)

__all__ = ["SetpointsMixin"]


class SetpointsMixin:
    """The setpoint readers of :class:`~.sim_vehicle.SimVehicle`.

    State (:meth:`_init_setpoints`): ``target`` (the guided :class:`~.setpoints.Target`
    being flown, ENU), ``_att`` (the attitude target, or None), ``_sp_time`` (s, when
    either last came), ``_stream_time`` (s, the last setpoint of any kind: PX4's offboard
    signal) and the records ``setpoints_received``, ``setpoint_frames``,
    ``last_setpoint_enu``.
    """

    def _init_setpoints(self) -> None:
        self.target: Target | None = None  # the guided target being flown (ENU)
        self._sp_time = -math.inf  # s, when the target last came
        self._stream_time = -math.inf  # s, the last setpoint of any kind (PX4's stream)
        self._att = None  # AttitudeTarget of SET_ATTITUDE_TARGET, or None
        self._guard_text_t = -math.inf  # s, the guard's last STATUSTEXT
        self.setpoints_received = 0
        self.setpoint_frames: dict[int, int] = {}
        """MAV_FRAME -> SET_POSITION_TARGET_LOCAL_NED setpoints taken in it."""
        self.last_setpoint_enu = np.zeros(4)

    def _set_target(self, target: Target | None) -> None:
        self.target = target
        self._att = None
        self._sp_time = self.t

    def _on_SET_POSITION_TARGET_LOCAL_NED(self, m) -> None:
        """SET_POSITION_TARGET_LOCAL_NED: a position, velocity and/or acceleration target
        in the frames and type masks the autopilot reads (:mod:`.setpoints`); anything it
        cannot read is dropped with a STATUSTEXT (ArduCopter then stops and holds)."""
        if not self._for_me(m):
            return
        yaw = self._extra[0, 0, X8State.PSI]
        try:
            target = local_ned_target(
                self.personality,
                m.coordinate_frame,
                m.type_mask,
                xyz=(m.x, m.y, m.z),
                vxyz=(m.vx, m.vy, m.vz),
                axyz=(m.afx, m.afy, m.afz),
                yaw=m.yaw,
                yaw_rate=m.yaw_rate,
                pos_enu=self.position_enu,
                yaw_enu=yaw,
            )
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
                self.personality,
                m.coordinate_frame,
                m.type_mask,
                lat_int=m.lat_int,
                lon_int=m.lon_int,
                alt=m.alt,
                vxyz=(m.vx, m.vy, m.vz),
                axyz=(m.afx, m.afy, m.afz),
                yaw=m.yaw,
                yaw_rate=m.yaw_rate,
                origin=self.origin,
                home_alt_m=self.p.home_alt_m + float(self._home_enu[2]),
            )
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

    def _stream_alive(self) -> bool:
        """PX4's offboard signal: a setpoint arrived within COM_OF_LOSS_T (its
        OffboardChecks); OFFBOARD and arming in it need it, its loss is the failsafe."""
        return self.t - self._stream_time <= self.param("COM_OF_LOSS_T")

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
                self.personality,
                m.type_mask,
                q=m.q,
                body_rates=(m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate),
                thrust=m.thrust,
                use_thrust=bool(int(self.param("GUID_OPTIONS")) & 8) if ardu else True,
                speed_up=up,
                speed_down=dn,
            )
        except SetpointError as e:
            self._drop_setpoint(str(e))
            return
        self._count_setpoint()
        self.target = None
        self._att = att
        self._sp_time = self.t
        self.setpoints_received += 1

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
        up = np.array(
            [
                math.cos(psi) * math.sin(pitch) * math.cos(roll) + math.sin(psi) * math.sin(roll),
                math.sin(psi) * math.sin(pitch) * math.cos(roll) - math.cos(psi) * math.sin(roll),
                math.cos(pitch) * math.cos(roll),
            ]
        )
        acc = up * float(att[3]) / xp.mass - np.array([0.0, 0.0, xp.gravity])
        why = attitude_headed_out(
            self._pos[0, 0], self._vel[0, 0], acc, self._lag, limits=self.limits
        )
        if why is None:
            return False
        self._att = None
        self._hold = np.clip(self.position_enu, self.limits.low, self.limits.high)
        if self.t - self._guard_text_t >= 1.0:
            self._guard_text_t = self.t
            self._text(why)
        return True
