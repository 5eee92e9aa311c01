"""``iarc_gym/X8Velocity-v0``: fly the nonlinear X8 to track random velocity setpoints.

:class:`X8VelocityBatch` is the task (N X8 plants in one batched model), with its named
observation layout; :class:`X8VelocityEnv` and :class:`X8VelocityVectorEnv` are its faces.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from ..checks import check_dt, check_int, check_number
from ..layout import ObsField, ObsLayout
from ..vehicle.x8 import X8Model, X8Params, X8State, hover_speed
from .faces import TaskEnv, TaskVectorEnv
from .task import SeededWorlds, Task

__all__ = [
    "X8VelocityEnv",
    "X8VelocityVectorEnv",
    "X8VelocityBatch",
    "ACTION_MODES",
    "x8_velocity_layout",
]

ACTION_MODES = ("attitude", "rotor_speeds")
OBS_BOUND = 10.0
"""Every observation value is clipped to +-this (only body rates or speeds far beyond
the task reach it)."""

_TERMS = ("reward_alive", "reward_tracking", "reward_control", "reward_crash")

# option: (low, high, low_open); the bounds keep a step's time bounded
_BOUNDS = dict(
    episode_seconds=(0.0, 3600.0, True),
    setpoint_period=(0.0, 3600.0, True),
    max_setpoint_xy=(0.0, 20.0, True),
    max_setpoint_z=(0.0, 10.0, False),
    hold_fraction=(0.0, 1.0, False),
    max_yaw_rate=(0.0, 10.0, True),
    start_altitude=(0.0, 1000.0, True),
    box_half_size=(0.0, 1e4, True),
    ceiling=(0.0, 1e4, True),
    tilt_limit=(0.0, math.pi, True),
    crash_speed=(0.0, 100.0, True),
    alive_bonus=(0.0, 1e6, False),
    tracking_weight=(0.0, 1e6, False),
    tracking_scale=(0.0, 100.0, True),
    control_weight=(0.0, 1e6, False),
    crash_penalty=(0.0, 1e6, False),
)


def x8_velocity_layout(
    max_setpoint_xy: float = 3.0, start_altitude: float = 10.0, setpoint_period: float = 4.0
) -> ObsLayout:
    """The X8Velocity-v0 observation layout (the table of the env's docstring)."""
    b, v = OBS_BOUND, max_setpoint_xy
    return ObsLayout(
        [
            ObsField("vel", (3,), -b, b, "velocity, world, over max_setpoint_xy", v),
            ObsField("v_ref", (3,), -b, b, "the velocity setpoint, same scale", v),
            ObsField("roll_pitch", (2,), -b, b, "roll, pitch, rad"),
            ObsField("yaw", (2,), -b, b, "cos, sin of yaw"),
            ObsField("body_rates", (3,), -b, b, "body rates p, q, r over pi rad/s", math.pi),
            ObsField("rotor_speeds", (4,), -b, b, "rotor speeds, 2 w / w_max - 1"),
            ObsField("altitude", (1,), -b, b, "altitude over start_altitude", start_altitude),
            ObsField("setpoint_in", (1,), -b, b, "time to the next setpoint over setpoint_period",
                     setpoint_period),
        ]
    )  # fmt: skip


class X8VelocityBatch(SeededWorlds, Task):
    """N X8 velocity-tracking tasks stepped together (a :class:`~iarc_gym.envs.task.Task`
    over one batched X8 plant; arguments as the env's table). Per-world randomness comes
    from ``rngs[i]`` (starting state and setpoints)."""

    n_agents = 1
    render_modes = ("rgb_array",)

    def __init__(
        self,
        n_worlds: int,
        *,
        action_mode: str = "attitude",
        params: X8Params | None = None,
        dt: float = 0.05,
        episode_seconds: float = 20.0,
        setpoint_period: float = 4.0,
        max_setpoint_xy: float = 3.0,
        max_setpoint_z: float = 0.5,
        hold_fraction: float = 0.0,
        max_yaw_rate: float = math.pi / 2,
        start_altitude: float = 10.0,
        box_half_size: float = 100.0,
        ceiling: float = 20.0,
        tilt_limit: float = 1.0,
        crash_speed: float = 1.0,
        alive_bonus: float = 1.0,
        tracking_weight: float = 1.0,
        tracking_scale: float = 1.0,
        control_weight: float = 0.1,
        crash_penalty: float = 100.0,
    ) -> None:
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        if params is not None and not isinstance(params, X8Params):
            raise TypeError(f"params must be X8Params, got {type(params).__name__}")
        self.dt = check_dt(dt)
        given = dict(locals())
        for name, (lo, hi, lo_open) in _BOUNDS.items():
            setattr(self, name, check_number(name, given[name], lo, hi, low_open=lo_open))
        if self.start_altitude >= self.ceiling:
            raise ValueError("start_altitude must be below the ceiling")
        self.n = n = check_int("n_worlds", n_worlds, 1, 1 << 20)
        self.action_mode = action_mode
        self.model = X8Model(params)
        self.params = p = self.model.params
        self.thrust_max = 4.0 * p.k_f * p.rotor_speed_max**2
        if action_mode == "attitude":
            hover_thrust = p.mass * p.gravity / self.thrust_max
            self.hover_action = np.array([0.0, 0.0, 0.0, 2.0 * hover_thrust - 1.0])
        else:
            self.hover_action = np.full(4, 2.0 * hover_speed(p) / p.rotor_speed_max - 1.0)
        self.layout = x8_velocity_layout(
            self.max_setpoint_xy, self.start_altitude, self.setpoint_period
        )
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self._init_rngs(n)
        self.pos = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        self.extra = np.zeros((n, self.model.extra_size))
        self.floor = np.zeros(n)
        self.cmd = np.zeros((n, 4))
        self._a = np.zeros((n, 4))
        self.v_ref = np.zeros((n, 3))
        self.time = np.zeros(n)
        self.next_setpoint = np.zeros(n)
        self.terms = {k: np.zeros(n) for k in _TERMS}
        self.tilted = np.zeros(n, np.bool_)
        self.crashed = np.zeros(n, np.bool_)
        self.outside = np.zeros(n, np.bool_)
        self._terminated = np.zeros(n, np.bool_)
        self._truncated = np.zeros(n, np.bool_)

    @property
    def n_worlds(self) -> int:
        return self.n

    def _draw_setpoint(self, i: int) -> None:
        rng = self.rngs[i]
        self.next_setpoint[i] = self.time[i] + self.setpoint_period
        # drawn only when asked for, so that the default keeps every seed's setpoints
        if self.hold_fraction > 0.0 and rng.random() < self.hold_fraction:
            self.v_ref[i] = 0.0
            return
        r = self.max_setpoint_xy * math.sqrt(rng.random())
        a = rng.uniform(-math.pi, math.pi)
        vz = rng.uniform(-self.max_setpoint_z, self.max_setpoint_z)
        self.v_ref[i] = (r * math.cos(a), r * math.sin(a), vz)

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
        for flag in (self.tilted, self.crashed, self.outside, self._terminated, self._truncated):
            flag[mask] = False

    def set_actions(self, actions) -> None:
        """Keep ``actions`` (N, 4), as the face checked them, clipped to [-1, 1], for the
        next :meth:`step`."""
        self._a[:] = np.clip(actions, -1.0, 1.0)

    def step(self, active: np.ndarray | None = None) -> None:
        """Advance the worlds in ``active`` (all when None) by ``dt`` with the actions of
        the last :meth:`set_actions`; the others are left unchanged."""
        p, a = self.params, self._a
        active = np.ones(self.n, np.bool_) if active is None else active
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
        step(self.pos, self.vel, self.extra, self.cmd, floor=self.floor, dt=self.dt, active=active)
        self.time[active] += self.dt
        for i in np.flatnonzero(active & (self.time >= self.next_setpoint - 1e-9)):
            self._draw_setpoint(i)
        phi = self.extra[:, X8State.PHI]
        theta = self.extra[:, X8State.THETA]
        tilted = np.maximum(np.abs(phi), np.abs(theta)) > self.tilt_limit
        crashed = (self.pos[:, 2] <= self.floor) & (vz_before < -self.crash_speed)
        outside = (
            np.maximum(np.abs(self.pos[:, 0]), np.abs(self.pos[:, 1])) > self.box_half_size
        ) | (self.pos[:, 2] > self.ceiling)
        terminated = tilted | crashed | outside
        truncated = ~terminated & (self.time >= self.episode_seconds - 1e-9)
        err = np.linalg.norm(self.vel - self.v_ref, axis=1)
        terms = {
            "reward_alive": np.full(self.n, self.alive_bonus),
            "reward_tracking": -self.tracking_weight
            * (1.0 - np.exp(-((err / self.tracking_scale) ** 2))),
            "reward_control": -self.control_weight * np.mean((a - self.hover_action) ** 2, 1),
            "reward_crash": np.where(terminated, -self.crash_penalty, 0.0),
        }
        for k, v in terms.items():
            self.terms[k][active] = v[active]
        for dst, src in (
            (self.tilted, tilted),
            (self.crashed, crashed),
            (self.outside, outside),
            (self._terminated, terminated),
            (self._truncated, truncated),
        ):
            dst[active] = src[active]

    def rewards(self) -> np.ndarray:
        """(N,) the last step's reward: the sum of the terms."""
        return sum(self.terms[k] for k in _TERMS)

    def terminated(self) -> np.ndarray:
        return self._terminated

    def truncated(self) -> np.ndarray:
        return self._truncated

    def observe(self, out: np.ndarray | None = None) -> np.ndarray:
        """(N, 19) float32 observations (:func:`x8_velocity_layout`)."""
        out = np.empty((self.n, self.layout.size), np.float32) if out is None else out
        e, lay = self.extra, self.layout
        w1 = int(X8State.W1)
        fields = dict(
            vel=self.vel,
            v_ref=self.v_ref,
            roll_pitch=e[:, X8State.PHI : X8State.THETA + 1],
            yaw=np.stack([np.cos(e[:, X8State.PSI]), np.sin(e[:, X8State.PSI])], axis=1),
            body_rates=e[:, X8State.P : X8State.R + 1],
            rotor_speeds=2.0 * e[:, w1 : w1 + 4] / self.params.rotor_speed_max - 1.0,
            altitude=self.pos[:, 2:3],
            setpoint_in=(self.next_setpoint - self.time)[:, None],
        )
        for name, v in fields.items():
            lay.put(out, name, v)
        np.clip(out, -OBS_BOUND, OBS_BOUND, out=out)
        return out

    def info_arrays(self, agent: int = 0) -> dict[str, np.ndarray]:
        """Per-world info: the reward terms, ``v_ref``, ``speed_error``, ``time``, ``pos``
        and the termination flags ``tilted``, ``crashed``, ``outside``."""
        out: dict[str, np.ndarray] = {k: v.copy() for k, v in self.terms.items()}
        out.update(
            v_ref=self.v_ref.copy(),
            time=self.time.copy(),
            pos=self.pos.copy(),
            speed_error=np.linalg.norm(self.vel - self.v_ref, axis=1),
            tilted=self.tilted.copy(),
            crashed=self.crashed.copy(),
            outside=self.outside.copy(),
        )
        return out

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """World ``index``'s vehicle: ``pos`` (3,) m, ``vel`` (3,) m/s, ``extra`` (the X8's
        attitude, body rates and rotor speeds, :class:`~iarc_gym.vehicle.X8State`),
        ``v_ref`` (3,) m/s, ``time`` s."""
        i = int(index)
        return dict(
            pos=self.pos[i].copy(),
            vel=self.vel[i].copy(),
            extra=self.extra[i].copy(),
            v_ref=self.v_ref[i].copy(),
            time=float(self.time[i]),
        )

    def render(self, index: int, size: int) -> np.ndarray:
        """World ``index``'s velocity against its setpoint, with a legend, (size, size, 3)
        uint8 RGB (:func:`~iarc_gym.render.x8.render_x8_velocity`, docs/rendering.md)."""
        from ..render.x8 import render_x8_velocity

        return render_x8_velocity(
            self.world_state(index), self.max_setpoint_xy, self.max_setpoint_z, size
        )


class X8VelocityEnv(TaskEnv):
    """Track random world-frame velocity setpoints with the X8 plant, without crashing.

    ## Description
    One X8 (:mod:`iarc_gym.vehicle.x8`: rigid body, X mixing, motor lag, 200 Hz
    integration) starts hovering ``start_altitude`` m above a flat floor (z = 0, ENU,
    z up). Every ``setpoint_period`` s a new velocity setpoint ``v_ref`` is drawn: a
    horizontal velocity uniform in the disc of radius ``max_setpoint_xy`` m/s and a
    vertical one uniform in [-``max_setpoint_z``, ``max_setpoint_z``] m/s; with
    ``hold_fraction`` > 0 that share of the setpoints is zero instead (a hover hold, the
    command a velocity loop gets most in flight). The agent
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
    ``Box(-10, 10, (19,), float32)`` (or a ``Dict`` of the same fields with
    ``obs_format="dict"``), each value clipped to that range; read a field with
    ``env.unwrapped.layout.slice(obs, name)``:

    | field | shape | meaning |
    | --- | --- | --- |
    | `vel` | (3,) | velocity, world, over ``max_setpoint_xy`` |
    | `v_ref` | (3,) | the setpoint, same scale |
    | `roll_pitch` | (2,) | roll, pitch, rad |
    | `yaw` | (2,) | cos, sin of yaw |
    | `body_rates` | (3,) | body rates p, q, r over pi rad/s |
    | `rotor_speeds` | (4,) | rotor speeds, 2 w / w_max - 1 |
    | `altitude` | (1,) | altitude over ``start_altitude`` |
    | `setpoint_in` | (1,) | time to the next setpoint over ``setpoint_period`` |

    ## Rewards
    Per step, each term also in ``info``:

    - ``reward_alive``: ``+alive_bonus`` (default 1);
    - ``reward_tracking``: ``-tracking_weight * (1 - exp(-(|v - v_ref| / tracking_scale)^2))``
      (Euclidean error, m/s; weight 1, scale 1 m/s): bounded, so that with the default
      weights a step alive at the hover action is worth more than 0 however far off the
      setpoint, and staying up always beats crashing;
    - ``reward_control``: ``-control_weight * mean((a - a_hover)^2)`` (weight 0.1);
    - ``reward_crash``: ``-crash_penalty`` (default 100) on the step that terminates.

    Expected returns (mean over 32 development seeds, default arguments;
    ``python scripts/reward_returns.py``):

    | crash (no thrust) | hover action | random | velocity PD |
    | --- | --- | --- | --- |
    | -100.48 | 36.66 | -99.51 | 328.59 |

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
    | `dt` | 0.05 | s per env step, in (0, 1] (10 plant substeps at 200 Hz) |
    | `episode_seconds` | 20.0 | s before truncation |
    | `setpoint_period` | 4.0 | s between setpoints |
    | `max_setpoint_xy` | 3.0 | m/s, horizontal setpoint radius |
    | `max_setpoint_z` | 0.5 | m/s, vertical setpoint bound |
    | `hold_fraction` | 0.0 | share of the setpoints that are zero (hover holds), in [0, 1] |
    | `max_yaw_rate` | pi/2 | rad/s at a2 = 1 |
    | `start_altitude` | 10.0 | m |
    | `box_half_size` | 100.0 | m |
    | `ceiling` | 20.0 | m |
    | `tilt_limit` | 1.0 | rad |
    | `crash_speed` | 1.0 | m/s |
    | `alive_bonus` | 1.0 | reward per step alive |
    | `tracking_weight` | 1.0 | weight of the bounded tracking error |
    | `tracking_scale` | 1.0 | m/s, error at which the tracking term is 63% of its weight |
    | `control_weight` | 0.1 | weight of the control cost |
    | `crash_penalty` | 100.0 | reward lost on termination |
    | `params` | `X8Params()` | the vehicle |
    | `render_mode` | None | None or "rgb_array" (velocity and setpoint, docs/rendering.md) |
    | `render_size` | 512 | side of the rendered image, px |

    ## Vectorised
    ``gym.make_vec("iarc_gym/X8Velocity-v0", num_envs=N,
    vectorization_mode="vector_entry_point")`` gives :class:`X8VelocityVectorEnv`: N
    vehicles in one batched X8 plant, NEXT_STEP auto-reset, world i seeded with s_i
    running exactly as the single env seeded with s_i.

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    task_class = X8VelocityBatch

    @property
    def hover_action(self) -> np.ndarray:
        """The action that holds the X8 in hover (thrust equal to its weight), (4,)."""
        return self.task.hover_action.copy()

    @property
    def v_ref(self) -> np.ndarray:
        """The current velocity setpoint, world frame, m/s."""
        return self.task.v_ref[0].copy()

    @property
    def time(self) -> float:
        """Seconds since the reset."""
        return float(self.task.time[0])


class X8VelocityVectorEnv(TaskVectorEnv):
    """N X8VelocityEnv tasks in one batched X8 plant (arguments as :class:`X8VelocityEnv`;
    :mod:`iarc_gym.envs.faces` for ``num_envs``, ``max_episode_steps``, ``autoreset_mode``
    and ``reset_mask``); ``info`` holds (N,) arrays."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": TaskVectorEnv.metadata["autoreset_mode"],
    }
    task_class = X8VelocityBatch
