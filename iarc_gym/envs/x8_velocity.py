"""``iarc_gym/X8Velocity-v0``: fly the nonlinear X8 to track random velocity setpoints."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..vehicle.x8 import X8Model, X8Params, X8State, hover_speed

__all__ = ["X8VelocityEnv", "X8VelocityVectorEnv", "X8VelocityBatch", "ACTION_MODES"]

ACTION_MODES = ("attitude", "rotor_speeds")
_OBS_SIZE = 19
_OBS_BOUND = 10.0
"""Every observation value is clipped to +-this (only body rates or speeds far beyond
the task reach it)."""


_MAY_BE_ZERO = {
    "alive_bonus",
    "tracking_weight",
    "control_weight",
    "crash_penalty",
    "max_setpoint_z",
}

_OPTIONS = dict(
    dt=0.05,
    episode_seconds=20.0,
    setpoint_period=4.0,
    max_setpoint_xy=3.0,
    max_setpoint_z=0.5,
    max_yaw_rate=math.pi / 2,
    start_altitude=10.0,
    box_half_size=100.0,
    ceiling=20.0,
    tilt_limit=1.0,
    crash_speed=1.0,
    alive_bonus=1.0,
    tracking_weight=1.0,
    control_weight=0.1,
    crash_penalty=100.0,
)
"""The numeric options of the task and their defaults (see the env's Arguments table)."""

_TERMS = ("reward_alive", "reward_tracking", "reward_control", "reward_crash")


class X8VelocityBatch:
    """N X8 velocity-tracking tasks stepped together (one batched X8 plant).

    The single env is a batch of one and the vector env a batch of N, so the task's
    reward, termination and setpoint logic exist once. Per-world randomness comes from
    ``rngs[i]`` (starting state and setpoints).
    """

    def __init__(self, n: int, action_mode: str = "attitude", params: X8Params | None = None,
                 **options: float) -> None:  # fmt: skip
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        unknown = [k for k in options if k not in _OPTIONS]
        if unknown:
            raise TypeError(f"unknown argument(s) {unknown}; valid: action_mode, params, "
                            f"{', '.join(_OPTIONS)}")  # fmt: skip
        for name, default in _OPTIONS.items():
            v = float(options.get(name, default))
            if not math.isfinite(v) or v < 0 or (v == 0 and name not in _MAY_BE_ZERO):
                raise ValueError(f"{name} must be a finite number > 0 (>= 0 for weights), got {v}")
            setattr(self, name, v)
        if self.start_altitude >= self.ceiling:
            raise ValueError("start_altitude must be below the ceiling")
        self.n = int(n)
        self.action_mode = action_mode
        self.model = X8Model(params)
        self.params = p = self.model.params
        self.thrust_max = 4.0 * p.k_f * p.rotor_speed_max**2
        if action_mode == "attitude":
            hover_thrust = p.mass * p.gravity / self.thrust_max
            self.hover_action = np.array([0.0, 0.0, 0.0, 2.0 * hover_thrust - 1.0])
        else:
            self.hover_action = np.full(4, 2.0 * hover_speed(p) / p.rotor_speed_max - 1.0)
        n = self.n
        self.rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self.pos = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        self.extra = np.zeros((n, self.model.extra_size))
        self.floor = np.zeros(n)
        self.cmd = np.zeros((n, 4))
        self.v_ref = np.zeros((n, 3))
        self.time = np.zeros(n)
        self.next_setpoint = np.zeros(n)
        self.terms = {k: np.zeros(n) for k in _TERMS}
        self.tilted = np.zeros(n, np.bool_)
        self.crashed = np.zeros(n, np.bool_)
        self.outside = np.zeros(n, np.bool_)
        self.terminated = np.zeros(n, np.bool_)
        self.truncated = np.zeros(n, np.bool_)

    def _draw_setpoint(self, i: int) -> None:
        rng = self.rngs[i]
        r = self.max_setpoint_xy * math.sqrt(rng.random())
        a = rng.uniform(-math.pi, math.pi)
        vz = rng.uniform(-self.max_setpoint_z, self.max_setpoint_z)
        self.v_ref[i] = (r * math.cos(a), r * math.sin(a), vz)
        self.next_setpoint[i] = self.time[i] + self.setpoint_period

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Put the worlds in ``mask`` (all when ``None``) at a random starting state."""
        mask = np.ones(self.n, np.bool_) if mask is None else np.asarray(mask, np.bool_)
        self.pos[mask] = (0.0, 0.0, self.start_altitude)
        self.model.reset(mask, self.pos, self.vel, self.extra)
        for i in np.flatnonzero(mask):
            rng = self.rngs[i]
            self.vel[i] = rng.uniform(-0.5, 0.5, 3)
            self.extra[i, X8State.PHI : X8State.THETA + 1] = rng.uniform(-0.1, 0.1, 2)
            psi = rng.uniform(-math.pi, math.pi)
            self.extra[i, X8State.PSI] = psi
            self.extra[i, X8State.PSI_TARGET] = psi
            self.time[i] = 0.0
            self._draw_setpoint(i)
        for t in self.terms.values():
            t[mask] = 0.0
        for flag in (self.tilted, self.crashed, self.outside, self.terminated, self.truncated):
            flag[mask] = False

    def check_actions(self, actions) -> np.ndarray:
        """Actions (N, 4) read, checked and clipped; ``ValueError`` (nothing changed) when
        they cannot be read as N x 4 numbers or hold NaN or inf."""
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"action cannot be read as {self.n} x 4 numbers: {e}") from None
        if a.size != 4 * self.n:
            raise ValueError(
                f"action has shape {a.shape}; expected ({self.n}, 4)"
                if self.n > 1
                else f"action has shape {a.shape}; expected (4,)"
            )
        a = a.reshape(self.n, 4)
        if not np.isfinite(a).all():
            raise ValueError(f"action contains NaN or inf: {a}; the state was not changed")
        return np.clip(a, -1.0, 1.0)

    def step(self, a: np.ndarray, active: np.ndarray) -> None:
        """Advance the worlds in ``active`` by ``dt`` with checked actions ``a`` (N, 4)."""
        p = self.params
        if self.action_mode == "attitude":
            self.cmd[:, 0] = a[:, 0] * p.tilt_max
            self.cmd[:, 1] = a[:, 1] * p.tilt_max
            self.cmd[:, 2] = a[:, 2] * self.max_yaw_rate
            self.cmd[:, 3] = 0.5 * (a[:, 3] + 1.0) * self.thrust_max
            step = self.model.step_attitude
        else:
            self.cmd[:] = 0.5 * (a + 1.0) * p.rotor_speed_max
            step = self.model.step_rotor_speeds
        vz_before = self.vel[:, 2].copy()
        step(self.pos, self.vel, self.extra, self.cmd, self.floor, self.dt, active)
        self.time[active] += self.dt
        for i in np.flatnonzero(active & (self.time >= self.next_setpoint - 1e-9)):
            self._draw_setpoint(i)
        phi = self.extra[:, X8State.PHI]
        theta = self.extra[:, X8State.THETA]
        tilted = np.maximum(np.abs(phi), np.abs(theta)) > self.tilt_limit
        crashed = (self.pos[:, 2] <= self.floor) & (vz_before < -self.crash_speed)
        outside = (np.maximum(np.abs(self.pos[:, 0]), np.abs(self.pos[:, 1]))
                   > self.box_half_size) | (self.pos[:, 2] > self.ceiling)  # fmt: skip
        terminated = tilted | crashed | outside
        truncated = ~terminated & (self.time >= self.episode_seconds - 1e-9)
        err = np.linalg.norm(self.vel - self.v_ref, axis=1)
        terms = {
            "reward_alive": np.full(self.n, self.alive_bonus),
            "reward_tracking": -self.tracking_weight * err,
            "reward_control": -self.control_weight * np.mean((a - self.hover_action) ** 2, 1),
            "reward_crash": np.where(terminated, -self.crash_penalty, 0.0),
        }
        for k, v in terms.items():
            self.terms[k][active] = v[active]
        for dst, src in ((self.tilted, tilted), (self.crashed, crashed),
                         (self.outside, outside), (self.terminated, terminated),
                         (self.truncated, truncated)):  # fmt: skip
            dst[active] = src[active]

    def reward(self) -> np.ndarray:
        """(N,) the last step's reward: the sum of the terms."""
        return sum(self.terms[k] for k in _TERMS)

    def observe(self, out: np.ndarray | None = None) -> np.ndarray:
        """(N, 19) float32 observations (the table of the env's docstring)."""
        out = np.empty((self.n, _OBS_SIZE), np.float32) if out is None else out
        e = self.extra
        s = self.max_setpoint_xy
        out[:, 0:3] = self.vel / s
        out[:, 3:6] = self.v_ref / s
        out[:, 6] = e[:, X8State.PHI]
        out[:, 7] = e[:, X8State.THETA]
        out[:, 8] = np.cos(e[:, X8State.PSI])
        out[:, 9] = np.sin(e[:, X8State.PSI])
        out[:, 10:13] = e[:, X8State.P : X8State.R + 1] / math.pi
        out[:, 13:17] = 2.0 * e[:, X8State.W1 : X8State.W1 + 4] / self.params.rotor_speed_max - 1
        out[:, 17] = self.pos[:, 2] / self.start_altitude
        out[:, 18] = (self.next_setpoint - self.time) / self.setpoint_period
        np.clip(out, -_OBS_BOUND, _OBS_BOUND, out=out)
        return out

    def info(self, i: int) -> dict[str, Any]:
        """World i's info: the reward terms, ``v_ref``, ``speed_error``, ``time``, ``pos``
        and the termination flags."""
        return {
            **{k: float(v[i]) for k, v in self.terms.items()},
            "v_ref": self.v_ref[i].copy(),
            "speed_error": float(np.linalg.norm(self.vel[i] - self.v_ref[i])),
            "time": float(self.time[i]),
            "pos": self.pos[i].copy(),
            "tilted": bool(self.tilted[i]),
            "crashed": bool(self.crashed[i]),
            "outside": bool(self.outside[i]),
        }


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

    ## Vectorised
    ``gym.make_vec("iarc_gym/X8Velocity-v0", num_envs=N,
    vectorization_mode="vector_entry_point")`` gives :class:`X8VelocityVectorEnv`: N
    vehicles in one batched X8 plant, NEXT_STEP auto-reset, world i seeded with s_i
    running exactly as the single env seeded with s_i.

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": []}

    def __init__(self, action_mode: str = "attitude", params: X8Params | None = None,
                 render_mode: str | None = None, **options: float) -> None:  # fmt: skip
        if render_mode is not None:
            raise ValueError("X8VelocityEnv has no render modes")
        self.batch = X8VelocityBatch(1, action_mode, params, **options)
        self.render_mode = None
        self.action_mode = action_mode
        self.model = self.batch.model
        self.params = self.batch.params
        self.hover_action = self.batch.hover_action
        for name in _OPTIONS:
            setattr(self, name, getattr(self.batch, name))
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.dt))
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Box(-_OBS_BOUND, _OBS_BOUND, (_OBS_SIZE,), np.float32)
        self._vel = self.batch.vel
        self._extra = self.batch.extra
        self._pos = self.batch.pos
        self._active = np.ones(1, np.bool_)

    @property
    def v_ref(self) -> np.ndarray:
        """The current velocity setpoint, world frame, m/s."""
        return self.batch.v_ref[0]

    @property
    def time(self) -> float:
        """Seconds since the reset."""
        return float(self.batch.time[0])

    def _observation(self) -> np.ndarray:
        return self.batch.observe()[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.batch.rngs[0] = self.np_random
        self.batch.reset()
        info = self.batch.info(0)
        for k in ("tilted", "crashed", "outside"):
            info.pop(k)
        return self._observation(), info

    def step(self, action):
        a = self.batch.check_actions(action)
        self.batch.step(a, self._active)
        b = self.batch
        return (self._observation(), float(b.reward()[0]), bool(b.terminated[0]),
                bool(b.truncated[0]), b.info(0))  # fmt: skip

    def render(self):
        return None


class X8VelocityVectorEnv(VectorEnv):
    """N X8VelocityEnv tasks in one batched X8 plant (NEXT_STEP auto-reset: the step after
    a world's episode ends resets it, with reward 0 and its action ignored). Arguments are
    those of :class:`X8VelocityEnv` plus ``num_envs``; ``info`` holds (N,) arrays."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, action_mode: str = "attitude",
                 params: X8Params | None = None, render_mode: str | None = None,
                 **options: float) -> None:  # fmt: skip
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None:
            raise ValueError("X8VelocityVectorEnv has no render modes")
        self.num_envs = int(num_envs)
        self.batch = X8VelocityBatch(self.num_envs, action_mode, params, **options)
        self.render_mode = None
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.batch.dt))
        self.single_action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.single_observation_space = spaces.Box(-_OBS_BOUND, _OBS_BOUND, (_OBS_SIZE,),
                                                   np.float32)  # fmt: skip
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, np.bool_)
        self._started = False

    def reset(self, *, seed=None, options: dict | None = None):
        from .vector import resolve_seeds

        super().reset(seed=seed if isinstance(seed, (int, type(None))) else None)
        if seed is not None or not self._started:
            for i, s in enumerate(resolve_seeds(seed, self.num_envs)):
                self.batch.rngs[i] = seeding.np_random(s)[0]
        self.batch.reset()
        self._autoreset[:] = False
        self._started = True
        return self.batch.observe(), self._infos()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = self.batch.check_actions(actions)
        resetting = self._autoreset.copy()
        self.batch.step(a, ~resetting)
        rewards = self.batch.reward().copy()
        if resetting.any():
            self.batch.reset(resetting)
            rewards[resetting] = 0.0
        terminated = self.batch.terminated.copy()
        truncated = self.batch.truncated.copy()
        self._autoreset = terminated | truncated
        return self.batch.observe(), rewards, terminated, truncated, self._infos()

    def _infos(self) -> dict[str, np.ndarray]:
        b = self.batch
        out: dict[str, np.ndarray] = {k: v.copy() for k, v in b.terms.items()}
        out.update(v_ref=b.v_ref.copy(), time=b.time.copy(), pos=b.pos.copy(),
                   speed_error=np.linalg.norm(b.vel - b.v_ref, axis=1),
                   tilted=b.tilted.copy(), crashed=b.crashed.copy(),
                   outside=b.outside.copy())  # fmt: skip
        mask = np.ones(self.num_envs, np.bool_)
        out.update({"_" + k: mask for k in list(out)})
        return out
