"""``RealVehicleEnv``: Mission 7a with the real vehicle as the UAV.

The env is built on the same :class:`~iarc_gym.envs.mission7a.Mission7Batch` as
``Mission7a-v0``, with a UAV model whose step sends the command to a
:class:`~iarc_gym.mavlink.vehicle.MavlinkVehicle`, waits out the env's ``dt`` in real
time and reads back the vehicle's position: spaces, observations, rewards and info are
those of Mission7a-v0, so a policy built for it flies this env unchanged.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..envs.faces import TaskEnv
from ..envs.mission7a import Mission7Batch
from ..rules import MissionRules, get_rules
from ..vehicle import UAVModel, make_uav_model
from .safety import SafetyEvent
from .vehicle import MavlinkVehicle

__all__ = ["RealVehicleEnv", "arena_start"]

RobotSource = Callable[[float], Mapping[str, Any]]


def arena_start(rules: str | MissionRules | None = None) -> np.ndarray:
    """(3,) m: the UAV's start point of Mission 7a in the arena ENU frame (1 m inside
    the red edge), the ``origin_enu`` to give a vehicle that boots there."""
    r = get_rules(rules)
    return np.array([0.0, -(r.half_size - r.uav_start_inset), 0.0])


class _VehicleAsModel(UAVModel):
    """A UAVModel whose plant is the real vehicle (the batch is one world, one UAV)."""

    name = "mavlink"

    def __init__(self, env: RealVehicleEnv, scales: UAVModel) -> None:
        self.env = env
        self.scales = scales

    @property
    def max_speed_xy(self) -> float:
        return self.scales.max_speed_xy

    @property
    def max_speed_z(self) -> float:
        return self.scales.max_speed_z

    @property
    def body_radius(self) -> float:
        return self.scales.body_radius

    def reset(self, mask, pos, vel, extra) -> None:
        pass

    def step(self, pos, vel, extra, cmd_vel, *, floor, active, dt) -> None:
        self.env._fly(cmd_vel[0, 0], pos, vel, floor)


class RealVehicleEnv(TaskEnv):
    """IARC Mission 7a flown by a real vehicle over MAVLink, above real or virtual robots.

    ## Description
    Mission7a-v0's task and rules with the UAV replaced by the vehicle behind
    ``vehicle``. The ground robots come from the simulator (``robots="sim"``: hardware
    in the loop, a real UAV over virtual robots, the world advanced by ``dt`` per step in
    real time; a top touch counts when the vehicle's underside reaches a virtual
    target's plate height over it: over a target the world sees the vehicle's altitude
    no lower than the plate), or from a callback ``robots(time_s) -> mapping`` (the
    perception pipeline) returning ``target_pos`` (N, 2) m, ``target_heading`` (N,) rad,
    optionally ``target_in_play`` (N,) and ``obstacle_pos`` (M, 2) m, arena frame; its
    values replace the simulated robots after every step.

    ## Action Space
    As Mission7a-v0: ``Box(-1, 1, (3,), float32)``, a world-frame velocity command
    scaled by ``uav_model``'s top speeds (the X8's 6 m/s and 2 m/s by default); the
    vehicle's safety layer then clamps it (``vehicle.safety``).

    ## Observation Space
    As Mission7a-v0 (115 float32 values, or a Dict with ``obs_format="dict"``); the UAV
    fields are the vehicle's reported position and velocity.

    ## Rewards
    As Mission7a-v0.

    ## Starting State
    ``reset`` resets the world (the seed sets the pole heights and the noise turns) and,
    unless the vehicle is already under the env's control, enters GUIDED/OFFBOARD, arms
    and takes off to ``takeoff_altitude``.

    ## Episode End
    - Termination: as Mission7a-v0, or a safety event of the vehicle (geofence,
      watchdog, mode taken over, lost link: ``info["safety_event"]``).
    - Truncation: the rules' time limit.

    ## Info
    Mission7a-v0's keys, plus ``overrun_s`` (how late this step's period began, s of
    wall time; 0 when on time), ``overruns`` (steps late so far), ``safety_event``
    (``None`` or the event's name) and ``vehicle_mode``.

    ## Arguments
    | argument | default | meaning |
    | --- | --- | --- |
    | `vehicle` | (required) | a connected :class:`MavlinkVehicle` |
    | `robots` | "sim" | "sim" (hardware in the loop) or a callback |
    | `rules` | "firmware" | preset name or MissionRules |
    | `dt` | 0.1 | env step, s (the pacing period) |
    | `time_scale` | 1.0 | vehicle seconds per wall second (above 1 only for a simulated vehicle) |
    | `takeoff_altitude` | 1.5 | m |
    | `uav_model` | "x8" | the model whose top speeds scale the actions |
    | `obs_format` | "flat" | "flat" or "dict" |
    | `land_on_close` | True | ``close()`` lands a vehicle the env has flown (see close) |

    ## Version History
    - v0: first release.
    """

    metadata = {"render_modes": [], "render_fps": 10}
    task_class = Mission7Batch

    def __init__(
        self,
        vehicle: MavlinkVehicle,
        *,
        robots: str | RobotSource = "sim",
        rules: str | MissionRules | None = None,
        dt: float = 0.1,
        time_scale: float = 1.0,
        takeoff_altitude: float = 1.5,
        uav_model: str | UAVModel | None = "x8",
        obs_format: str = "flat",
        land_on_close: bool = True,
    ) -> None:
        if not isinstance(vehicle, MavlinkVehicle):
            raise TypeError(f"vehicle must be a MavlinkVehicle, got {type(vehicle).__name__}")
        if not (robots == "sim" or callable(robots)):
            raise ValueError(f"robots must be 'sim' or a callable, got {robots!r}")
        k = float(time_scale)
        if not (math.isfinite(k) and k > 0):
            raise ValueError(f"time_scale must be a positive number, got {time_scale!r}")
        self.vehicle = vehicle
        self.robots = robots
        self.time_scale = k
        self.takeoff_altitude = float(takeoff_altitude)
        self.obs_format = obs_format
        self.land_on_close = bool(land_on_close)
        self.uav = _VehicleAsModel(self, make_uav_model(uav_model))
        super().__init__(rules=rules, dt=dt, uav_model=self.uav, obs_format=obs_format)
        self.period_s = self.dt / self.time_scale
        self._warm_up()
        self._deadline = 0.0
        self._overrun = 0.0
        self.overruns = 0
        self.last_command: np.ndarray | None = None
        self._flown = False

    def _warm_up(self) -> None:
        """Compile (or load) the world's and the observation's kernels now, on a world of
        the same rules with a simulated UAV, so that the first paced step after takeoff
        does not stall the control loop (its watchdog would stop the vehicle)."""
        twin = Mission7Batch(1, rules=self.rules, dt=self.dt)
        twin.seed(0, 0)
        twin.reset()
        twin.set_actions(np.zeros((1, 3)))
        twin.step()
        twin.observe()

    # ------------------------------------------------------------------ hooks
    def _on_reset(self) -> None:
        v = self.vehicle
        if not v.in_control:
            v.set_control_mode()
            v.arm()
            v.takeoff(self.takeoff_altitude)
            self._flown = True
        self._read_vehicle(self.task.state.uav_pos, self.task.state.uav_vel, None)
        self._apply_robot_source()
        self.overruns = 0
        self._overrun = 0.0
        self._deadline = time.monotonic() + self.period_s

    def _on_step(self) -> None:
        self._apply_robot_source()

    def _halted(self) -> bool:
        return self.vehicle.halted is not None or not self.vehicle.in_control

    def close(self) -> None:
        """Land a vehicle the env has flown (``land_on_close``), unless a pilot took it
        over or the link is lost: then the pilot or the autopilot's failsafe has it."""
        v = self.vehicle
        if self.land_on_close and self._flown and v.conn is not None and v.telemetry.armed:
            if v.halted not in (SafetyEvent.MODE_CHANGED, SafetyEvent.LINK_LOST):
                v.land(wait=True)
        self._flown = False

    # ------------------------------------------------------------------ the vehicle
    def _fly(self, cmd_world: np.ndarray, pos, vel, floor) -> None:
        """One paced step: send ``cmd_world`` (m/s), wait for the period to end, read
        the vehicle back into ``pos``/``vel`` (B=1, K=1) over the surface ``floor``."""
        self.last_command = self.vehicle.command_velocity(np.asarray(cmd_world, np.float64))
        now = time.monotonic()
        if now > self._deadline:
            self._overrun = now - self._deadline
            self.overruns += 1
            self._deadline = now
        else:
            self._overrun = 0.0
            while True:
                left = self._deadline - time.monotonic()
                if left <= 0:
                    break
                time.sleep(min(left, 0.002))
        self._deadline += self.period_s
        self._read_vehicle(pos, vel, floor)

    def _read_vehicle(self, pos, vel, floor) -> None:
        tel = self.vehicle.tick()
        if tel.position_enu is None:
            return
        p = tel.position_enu.copy()
        if floor is not None:
            p[2] = max(p[2], float(floor[0, 0]))  # a virtual plate holds the world's UAV
        pos[0, 0] = p
        vel[0, 0] = tel.velocity_enu

    def _apply_robot_source(self) -> None:
        if self.robots == "sim":
            return
        data = self.robots(float(self.task.state.time[0]))
        s, n, m = self.task.state, self.rules.n_targets, self.rules.n_obstacles
        tp = np.asarray(data["target_pos"], np.float64)
        th = np.asarray(data["target_heading"], np.float64)
        if tp.shape != (n, 2) or th.shape != (n,):
            raise ValueError(
                f"robots() must give target_pos ({n}, 2) and target_heading ({n},), got "
                f"{tp.shape} and {th.shape}"
            )
        for j in range(n):
            self.task.world.place_target(0, j, tp[j, 0], tp[j, 1], heading=th[j])
        if "target_in_play" in data:
            s.target_in_play[0] = np.asarray(data["target_in_play"], np.bool_).reshape(n)
        if "obstacle_pos" in data:
            op = np.asarray(data["obstacle_pos"], np.float64)
            if op.shape != (m, 2):
                raise ValueError(f"robots() obstacle_pos must have shape ({m}, 2)")
            s.obstacle_pos[0] = op

    def _info(self) -> dict[str, Any]:
        h = self.vehicle.halted
        return {
            **super()._info(),
            "overrun_s": self._overrun,
            "overruns": self.overruns,
            "safety_event": None if h is None else h.value,
            "vehicle_mode": self.vehicle.telemetry.mode,
        }
