"""``iarc_gym/X8Velocity-v0``: fly the nonlinear X8 to track random velocity setpoints."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..vehicle.x8 import X8Model, X8Params, X8State, hover_speed

__all__ = ["X8VelocityEnv", "ACTION_MODES"]

ACTION_MODES = ("attitude", "rotor_speeds")
_OBS_SIZE = 19
_OBS_BOUND = 10.0
"""Every observation value is clipped to +-this (only body rates or speeds far beyond
the task reach it)."""


class X8VelocityEnv(gym.Env):
    """Track random world-frame velocity setpoints with the X8 plant, without crashing.

    ## Description
    One X8 (:mod:`iarc_gym.vehicle.x8`: rigid body, X mixing, motor lag, 200 Hz
    integration) starts hovering ``start_altitude`` m above a flat floor (z = 0, ENU,
    z up). Every ``setpoint_period`` s a new velocity setpoint ``v_ref`` is drawn: a
    horizontal velocity uniform in the disc of radius ``max_setpoint_xy`` m/s and a
    vertical one uniform in [-``max_setpoint_z``, ``max_setpoint_z``] m/s. The agent
    replaces the velocity loop of the stock controller (thesis eq. 2.28): it commands
    attitude and thrust (the attitude PD loop, eq. 2.21, and the mixer, eq. 2.17, stay
    in place), or, with ``action_mode="rotor_speeds"``, the four rotor speeds directly.

    ## Action Space
    ``Box(-1, 1, (4,), float32)``. Finite values outside [-1, 1] are clipped; NaN or
    inf, or an action that cannot be read as shape (4,), raises ``ValueError`` and leaves
    the state unchanged.

    | mode | a0 | a1 | a2 | a3 |
    | --- | --- | --- | --- | --- |
    | `attitude` | roll x pi/8 rad | pitch x pi/8 rad | yaw rate x `max_yaw_rate` | thrust |
    | `rotor_speeds` | rotor 1 | rotor 2 | rotor 3 | rotor 4 |

    In `attitude` mode the thrust is (a3 + 1) / 2 of full thrust, 4 K_F w_max^2 (N), and
    the roll and pitch commands feed the attitude loop's references; in `rotor_speeds`
    mode each rotor's speed reference is (a + 1) / 2 of w_max (rad/s).

    Hover is a3 = -0.1 in `attitude` mode (thrust 45% of full) and a = 2 sqrt(0.45) - 1
    = 0.342 on every rotor in `rotor_speeds` mode. Rotors: 1 front right, 2 front left,
    3 rear left, 4 rear right.

    ## Observation Space
    ``Box(-10, 10, (19,), float32)``, each value clipped to that range:

    | index | meaning |
    | --- | --- |
    | 0-2 | velocity, world, over ``max_setpoint_xy`` |
    | 3-5 | the setpoint ``v_ref``, same scale |
    | 6-7 | roll, pitch, rad |
    | 8-9 | cos, sin of yaw |
    | 10-12 | body rates p, q, r over pi rad/s |
    | 13-16 | rotor speeds, 2 w / w_max - 1 |
    | 17 | altitude over ``start_altitude`` |
    | 18 | time to the next setpoint over ``setpoint_period`` |

    ## Rewards
    Per step, each term also in ``info``:

    - ``reward_alive``: ``+alive_bonus`` (default 1);
    - ``reward_tracking``: ``-tracking_weight * |v - v_ref|`` (Euclidean, m/s; weight 1 s/m);
    - ``reward_control``: ``-control_weight * mean((a - a_hover)^2)`` (weight 0.1);
    - ``reward_crash``: ``-crash_penalty`` (default 100) on the step that terminates.

    ## Starting State
    Position (0, 0, ``start_altitude``), velocity uniform in [-0.5, 0.5] m/s per axis,
    roll and pitch uniform in [-0.1, 0.1] rad, yaw uniform in [-pi, pi), body rates 0,
    rotors at the hover speed; the first setpoint is drawn at once.

    ## Episode End
    - Termination: |roll| or |pitch| beyond ``tilt_limit`` rad (default 1.0).
    - Termination: the floor is reached while descending faster than ``crash_speed``
      m/s (default 1.0).
    - Termination: leaving the box |x|, |y| <= ``box_half_size`` m, z <= ``ceiling`` m.
    - Truncation: ``episode_seconds`` s (default 20, 400 steps of 0.05 s) elapsed.

    ## Arguments
    | argument | default | meaning |
    | --- | --- | --- |
    | `action_mode` | `"attitude"` | `"attitude"` or `"rotor_speeds"` |
    | `dt` | 0.05 | s per env step (10 plant substeps at 200 Hz) |
    | `episode_seconds` | 20.0 | s before truncation |
    | `setpoint_period` | 4.0 | s between setpoints |
    | `max_setpoint_xy` | 3.0 | m/s, horizontal setpoint radius |
    | `max_setpoint_z` | 0.5 | m/s, vertical setpoint bound |
    | `max_yaw_rate` | pi/2 | rad/s at a2 = 1 |
    | `start_altitude` | 10.0 | m |
    | `box_half_size` | 100.0 | m |
    | `ceiling` | 20.0 | m |
    | `tilt_limit` | 1.0 | rad |
    | `crash_speed` | 1.0 | m/s |
    | `alive_bonus` | 1.0 | reward per step alive |
    | `tracking_weight` | 1.0 | s/m, weight of the speed error |
    | `control_weight` | 0.1 | weight of the control cost |
    | `crash_penalty` | 100.0 | reward lost on termination |
    | `params` | `X8Params()` | the vehicle |

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        action_mode: str = "attitude",
        dt: float = 0.05,
        episode_seconds: float = 20.0,
        setpoint_period: float = 4.0,
        max_setpoint_xy: float = 3.0,
        max_setpoint_z: float = 0.5,
        max_yaw_rate: float = math.pi / 2,
        start_altitude: float = 10.0,
        box_half_size: float = 100.0,
        ceiling: float = 20.0,
        tilt_limit: float = 1.0,
        crash_speed: float = 1.0,
        alive_bonus: float = 1.0,
        tracking_weight: float = 1.0,
        control_weight: float = 0.1,
        crash_penalty: float = 100.0,
        params: X8Params | None = None,
        render_mode: str | None = None,
    ) -> None:
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        if render_mode is not None:
            raise ValueError("X8VelocityEnv has no render modes")
        numbers = dict(
            dt=dt,
            episode_seconds=episode_seconds,
            setpoint_period=setpoint_period,
            max_setpoint_xy=max_setpoint_xy,
            max_setpoint_z=max_setpoint_z,
            max_yaw_rate=max_yaw_rate,
            start_altitude=start_altitude,
            box_half_size=box_half_size,
            ceiling=ceiling,
            tilt_limit=tilt_limit,
            crash_speed=crash_speed,
            alive_bonus=alive_bonus,
            tracking_weight=tracking_weight,
            control_weight=control_weight,
            crash_penalty=crash_penalty,
        )
        for name, v in numbers.items():
            v = float(v)
            if not math.isfinite(v) or v < 0 or (v == 0 and name not in _MAY_BE_ZERO):
                raise ValueError(f"{name} must be a finite number > 0 (>= 0 for weights), got {v}")
            setattr(self, name, v)
        if self.start_altitude >= self.ceiling:
            raise ValueError("start_altitude must be below the ceiling")
        self.action_mode = action_mode
        self.render_mode = None
        self.model = X8Model(params)
        self.params = self.model.params
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.dt))
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Box(-_OBS_BOUND, _OBS_BOUND, (_OBS_SIZE,), np.float32)
        p = self.params
        self._thrust_max = 4.0 * p.k_f * p.rotor_speed_max**2
        w_frac = hover_speed(p) / p.rotor_speed_max
        if action_mode == "attitude":
            hover_thrust = p.mass * p.gravity / self._thrust_max
            self.hover_action = np.array([0.0, 0.0, 0.0, 2.0 * hover_thrust - 1.0])
        else:
            self.hover_action = np.full(4, 2.0 * w_frac - 1.0)
        self._pos = np.zeros((1, 3))
        self._vel = np.zeros((1, 3))
        self._extra = np.zeros((1, self.model.extra_size))
        self._floor = np.zeros(1)
        self._cmd = np.zeros((1, 4))
        self.v_ref = np.zeros(3)
        self.time = 0.0
        self._next_setpoint = 0.0
        self._terms: dict[str, float] = {}

    # ----------------------------------------------------------------- helpers
    def _draw_setpoint(self) -> None:
        rng = self.np_random
        r = self.max_setpoint_xy * math.sqrt(rng.random())
        a = rng.uniform(-math.pi, math.pi)
        vz = rng.uniform(-self.max_setpoint_z, self.max_setpoint_z)
        self.v_ref = np.array([r * math.cos(a), r * math.sin(a), vz])
        self._next_setpoint = self.time + self.setpoint_period

    def _observation(self) -> np.ndarray:
        e = self._extra[0]
        p = self.params
        s = self.max_setpoint_xy
        obs = np.empty(_OBS_SIZE, np.float32)
        obs[0:3] = self._vel[0] / s
        obs[3:6] = self.v_ref / s
        obs[6] = e[X8State.PHI]
        obs[7] = e[X8State.THETA]
        obs[8] = math.cos(e[X8State.PSI])
        obs[9] = math.sin(e[X8State.PSI])
        obs[10:13] = e[X8State.P : X8State.R + 1] / math.pi
        obs[13:17] = 2.0 * e[X8State.W1 : X8State.W1 + 4] / p.rotor_speed_max - 1.0
        obs[17] = self._pos[0, 2] / self.start_altitude
        obs[18] = (self._next_setpoint - self.time) / self.setpoint_period
        np.clip(obs, -_OBS_BOUND, _OBS_BOUND, out=obs)
        return obs

    def _info(self) -> dict[str, Any]:
        return {
            **self._terms,
            "v_ref": self.v_ref.copy(),
            "speed_error": float(np.linalg.norm(self._vel[0] - self.v_ref)),
            "time": self.time,
            "pos": self._pos[0].copy(),
        }

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        self._pos[:] = (0.0, 0.0, self.start_altitude)
        self.model.reset(np.ones(1, np.bool_), self._pos, self._vel, self._extra)
        self._vel[0] = rng.uniform(-0.5, 0.5, 3)
        self._extra[0, X8State.PHI : X8State.THETA + 1] = rng.uniform(-0.1, 0.1, 2)
        psi = rng.uniform(-math.pi, math.pi)
        self._extra[0, X8State.PSI] = psi
        self._extra[0, X8State.PSI_TARGET] = psi
        self.time = 0.0
        self._draw_setpoint()
        self._terms = {
            "reward_alive": 0.0,
            "reward_tracking": 0.0,
            "reward_control": 0.0,
            "reward_crash": 0.0,
        }
        return self._observation(), self._info()

    def step(self, action):
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"action cannot be read as 4 numbers: {e}") from None
        if a.size != 4:
            raise ValueError(f"action has shape {a.shape}; expected (4,)")
        a = a.reshape(4)
        if not np.isfinite(a).all():
            raise ValueError(f"action contains NaN or inf: {a}; the state was not changed")
        a = np.clip(a, -1.0, 1.0)
        p = self.params
        if self.action_mode == "attitude":
            self._cmd[0, 0] = a[0] * p.tilt_max
            self._cmd[0, 1] = a[1] * p.tilt_max
            self._cmd[0, 2] = a[2] * self.max_yaw_rate
            self._cmd[0, 3] = 0.5 * (a[3] + 1.0) * self._thrust_max
            step = self.model.step_attitude
        else:
            self._cmd[0] = 0.5 * (a + 1.0) * p.rotor_speed_max
            step = self.model.step_rotor_speeds
        vz_before = self._vel[0, 2]
        step(self._pos, self._vel, self._extra, self._cmd, self._floor, self.dt)
        self.time += self.dt
        if self.time >= self._next_setpoint - 1e-9:
            self._draw_setpoint()

        pos, e = self._pos[0], self._extra[0]
        tilted = max(abs(e[X8State.PHI]), abs(e[X8State.THETA])) > self.tilt_limit
        crashed = pos[2] <= self._floor[0] and vz_before < -self.crash_speed
        outside = max(abs(pos[0]), abs(pos[1])) > self.box_half_size or pos[2] > self.ceiling
        terminated = bool(tilted or crashed or outside)
        truncated = (not terminated) and self.time >= self.episode_seconds - 1e-9

        err = float(np.linalg.norm(self._vel[0] - self.v_ref))
        self._terms = {
            "reward_alive": self.alive_bonus,
            "reward_tracking": -self.tracking_weight * err,
            "reward_control": -self.control_weight * float(np.mean((a - self.hover_action) ** 2)),
            "reward_crash": -self.crash_penalty if terminated else 0.0,
        }
        reward = float(sum(self._terms.values()))
        info = self._info()
        info.update(tilted=bool(tilted), crashed=bool(crashed), outside=bool(outside))
        return self._observation(), reward, terminated, bool(truncated), info

    def render(self):
        return None


_MAY_BE_ZERO = {
    "alive_bonus",
    "tracking_weight",
    "control_weight",
    "crash_penalty",
    "max_setpoint_z",
}
