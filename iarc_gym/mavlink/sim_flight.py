"""What the simulated vehicle flies in each mode, and the X8 plant it flies
(:class:`FlightMixin`, a part of :class:`~.sim_vehicle.SimVehicle`).

Each tick the mode gives a velocity and yaw-rate command (a takeoff's climb, a guided
target through :func:`~.setpoints.guidance_velocity`, the mission of :mod:`.sim_missions`,
CIRCLE, RTL's climb, return and landing, a hold), or a fresh attitude target goes to the
X8's attitude loop; the last-line guard of :mod:`.limits` keeps it inside the envelope;
the land detector disarms a vehicle that has landed in a landing mode (docs/mavlink.md,
"Testing without hardware", "Limits of the simulated vehicle"). Local frame ENU, origin
where the vehicle starts.
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle import X8State
from .limits import guard_velocity
from .modes import Autopilot, control_mode
from .setpoints import GuidanceLimits, Target, guidance_velocity
from .sim_personality import AUTO_MODES, LAND_MODES, RTL_MODES

__all__ = ["FlightMixin"]


class FlightMixin:
    """The flight of :class:`~.sim_vehicle.SimVehicle`.

    State (:meth:`_init_flight`): the X8's batch-of-one arrays ``_pos`` (1, 1, 3) m and
    ``_vel`` (1, 1, 3) m/s (ENU, the underside), ``_extra`` (1, 1, n: attitude, rates,
    rotor speeds; :class:`~iarc_gym.vehicle.X8State`), ``_cmd`` (1, 1, 4) the command;
    ``_hold`` (3,) m, the position a hold keeps; ``_takeoff_alt`` (m, the climb's goal, or
    None); RTL's phase; CIRCLE's centre and angle; ``_landed_since`` (s, the land
    detector).
    """

    def _init_flight(self) -> None:
        xp = self.model.params
        self._lag = np.array([1.0 / xp.kp_vel_xy, 1.0 / xp.kp_vel_xy, 1.0 / xp.kp_vel_z])
        """s, the X8 velocity loop's time constant per axis (the guard's lag)."""
        self._pos = np.zeros((1, 1, 3))  # m
        self._vel = np.zeros((1, 1, 3))  # m/s
        self._extra = np.zeros((1, 1, self.model.extra_size))
        self.model.reset(np.ones(1, np.bool_), self._pos, self._vel, self._extra)
        self._cmd = np.zeros((1, 1, 4))
        self._floor = np.zeros((1, 1))
        self._active = np.ones(1, np.bool_)
        self._warm_up()
        self._hold = np.zeros(3)
        self._rtl_phase, self._rtl_descending = 0, False
        self._takeoff_alt: float | None = None
        self._landed_since: float | None = None
        self._circle_centre = np.zeros(3)  # m, CIRCLE's centre (ENU)
        self._circle_angle = 0.0  # rad, the circling point's bearing from it (ENU)

    def _warm_up(self) -> None:
        """Load the X8's compiled kernel now, not in the middle of a flight."""
        self.model.step(
            self._pos.copy(),
            self._vel.copy(),
            self._extra.copy(),
            np.zeros((1, 1, 4)),
            floor=self._floor,
            active=np.zeros(1, np.bool_),
            dt=self.p.physics_dt_s,
        )

    def _thrust_ratio(self) -> float:
        """Thrust as a fraction of hover thrust (from the rotor speeds), 0 on the floor."""
        if not (self.armed and self.flying):
            return 0.0
        w = self._extra[0, 0, X8State.W1 : X8State.W1 + 4]
        return float(np.sum(w * w) / (4.0 * self.model.params.hover_speed**2))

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
        if self._mis_speed is not None and self.mode in AUTO_MODES:
            xy = self._mis_speed  # DO_CHANGE_SPEED replaces the cruise speed in a mission
        xy = self._speed_cmd.get(1, xy)  # a DO_CHANGE_SPEED command, for this mode
        up, dn = self._speed_cmd.get(2, up), self._speed_cmd.get(3, dn)
        return GuidanceLimits(
            xy, up, dn, self.p.hold_gain, xp.kp_vel_xy, xp.kp_vel_z, self.p.yaw_gain, yaw_max
        )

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
        if mode in AUTO_MODES:
            return self._mission_command(pos, out)
        if mode == "CIRCLE" and self.flying:
            return self._circle_command(pos, self.p.physics_dt_s)
        if mode in RTL_MODES and not self._rtl_descending:
            return self._return_home(pos, out)
        if mode in LAND_MODES:
            out[2] = -self._land_speed()
        return out

    def _guide(self, target: Target, pos: np.ndarray) -> np.ndarray:
        return guidance_velocity(
            target,
            pos,
            self.velocity_enu,
            float(self._extra[0, 0, X8State.PSI]),
            hold_enu=self._hold,
            lim=self._guidance_limits(),
        )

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

    def _landing_now(self) -> bool:
        return self.mode in LAND_MODES or (self.mode in AUTO_MODES and self._auto_landing)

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
            self.model.step_attitude(
                self._pos,
                self._vel,
                self._extra,
                self._cmd,
                floor=self._floor,
                dt=dt,
                active=self._active,
            )
            return
        cmd = self._velocity_command()
        if not self.flying:
            if cmd[2] > self.p.liftoff_climb and self.mode == "OFFBOARD":
                self.flying = True
            else:
                return
        cmd = guard_velocity(cmd, self._pos[0, 0], self._vel[0, 0], self._lag, limits=self.limits)
        self._cmd[0, 0] = cmd
        self.model.step(
            self._pos,
            self._vel,
            self._extra,
            self._cmd,
            floor=self._floor,
            active=self._active,
            dt=dt,
        )
        self._detect_landing()

    def _detect_landing(self) -> None:
        """The land detector: on the floor at rest in a landing mode for ``land_detect_s``
        (PX4: plus COM_DISARM_LAND), the vehicle disarms (a mission's last item reached)."""
        on_floor = (
            self._pos[0, 0, 2] <= self.p.floor_tolerance_m
            and abs(self._vel[0, 0, 2]) < self.p.land_detect_speed
        )
        if not (on_floor and self._landing_now()):
            self._landed_since = None
            return
        if self._landed_since is None:
            self._landed_since = self.t
        wait = (
            self.p.land_detect_s
            if self.personality is Autopilot.ARDUPILOT
            else self.p.land_detect_s + self.param("COM_DISARM_LAND")
        )
        if self.t - self._landed_since >= wait:
            self._text("Landed: disarming")
            if self.mode in AUTO_MODES:
                self._send("mission_item_reached", self.missions.current)
                self.missions.current = len(self.missions.mission())
            self._disarm()
            self._vel[:] = 0.0
