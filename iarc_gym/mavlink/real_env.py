"""``RealVehicleEnv``: Mission 7a with the real vehicle as the UAV.

The env is built on the same :class:`~iarc_gym.envs.core.Mission7Batch` as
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

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..envs.core import Mission7Batch
from ..envs.mission7a import OBS_FORMATS, world_state_dict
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

    def step(self, pos, vel, extra, cmd_vel, floor, active, dt) -> None:
        self.env._fly(cmd_vel[0, 0], pos, vel, floor)


class RealVehicleEnv(gym.Env):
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
        if obs_format not in OBS_FORMATS:
            raise ValueError(f"obs_format must be one of {OBS_FORMATS}, got {obs_format!r}")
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
        self.batch = Mission7Batch(1, 1, rules=rules, dt=dt, uav_model=self.uav)
        self.rules = self.batch.rules
        self.layout = self.batch.layout
        self.period_s = self.batch.dt / self.time_scale
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.batch.dt))
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.observation_space = (
            self.layout.box() if obs_format == "flat" else self.layout.dict_space()
        )
        self._obs = np.zeros((1, self.layout.size), np.float32)
        self._active = np.ones(1, np.bool_)
        self._deadline = 0.0
        self._overrun = 0.0
        self.overruns = 0
        self.last_command: np.ndarray | None = None
        self._flown = False
        self._started = False
        self._ended = False

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.batch.rngs[0] = self.np_random
        self.batch.reset()
        v = self.vehicle
        if not v.in_control:
            v.set_control_mode()
            v.arm()
            v.takeoff(self.takeoff_altitude)
            self._flown = True
        self._read_vehicle(self.batch.state.uav_pos, self.batch.state.uav_vel, None)
        self._apply_robot_source()
        self.overruns = 0
        self._overrun = 0.0
        self._deadline = time.monotonic() + self.period_s
        self._started, self._ended = True, False
        return self._observation(), self._info()

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended; call reset()")
        self.batch.set_actions(action, (3,))
        self.batch.step(self._active)
        self._apply_robot_source()
        s = self.batch.state
        halted = self.vehicle.halted is not None or not self.vehicle.in_control
        terminated = bool(s.terminated[0]) or halted
        truncated = bool(s.truncated[0]) and not terminated
        self._ended = terminated or truncated
        reward = float(self.batch.reward(0)[0])
        return self._observation(), reward, terminated, truncated, self._info()

    def close(self) -> None:
        """Land a vehicle the env has flown (``land_on_close``), unless a pilot took it
        over or the link is lost: then the pilot or the autopilot's failsafe has it."""
        v = self.vehicle
        if self.land_on_close and self._flown and v.conn is not None and v.telemetry.armed:
            if v.halted not in (SafetyEvent.MODE_CHANGED, SafetyEvent.LINK_LOST):
                v.land(wait=True)
        self._flown = False

    def world_state(self) -> dict[str, Any]:
        """The world's full state as named numpy arrays (see ``Mission7aEnv.world_state``)."""
        return world_state_dict(self.batch, 0)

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
        data = self.robots(float(self.batch.state.time[0]))
        s, n, m = self.batch.state, self.rules.n_targets, self.rules.n_obstacles
        tp = np.asarray(data["target_pos"], np.float64)
        th = np.asarray(data["target_heading"], np.float64)
        if tp.shape != (n, 2) or th.shape != (n,):
            raise ValueError(
                f"robots() must give target_pos ({n}, 2) and target_heading ({n},), got "
                f"{tp.shape} and {th.shape}"
            )
        for j in range(n):
            self.batch.world.place_target(0, j, tp[j, 0], tp[j, 1], th[j])
        if "target_in_play" in data:
            s.target_in_play[0] = np.asarray(data["target_in_play"], np.bool_).reshape(n)
        if "obstacle_pos" in data:
            op = np.asarray(data["obstacle_pos"], np.float64)
            if op.shape != (m, 2):
                raise ValueError(f"robots() obstacle_pos must have shape ({m}, 2)")
            s.obstacle_pos[0] = op

    # ------------------------------------------------------------------ helpers
    def _observation(self):
        self.batch.observe(0, out=self._obs)
        obs = self._obs[0].copy()
        if self.obs_format == "dict":
            return {k: v.copy() for k, v in self.layout.unpack(obs).items()}
        return obs

    def _info(self) -> dict[str, Any]:
        h = self.vehicle.halted
        return {
            **self.batch.info(0, 0),
            "overrun_s": self._overrun,
            "overruns": self.overruns,
            "safety_event": None if h is None else h.value,
            "vehicle_mode": self.vehicle.telemetry.mode,
        }
