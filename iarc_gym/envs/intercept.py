"""``iarc_gym/Intercept-v0``: a UAV must rendezvous with a moving ground target among
stationary cylindrical obstacles (the thesis' chapter 6 experiment as an env).

:class:`InterceptBatch` holds B worlds and the task around them; :class:`InterceptEnv` is
a batch of one and :class:`InterceptVectorEnv` (the registry's vector entry point) a
batch of N, so both run the same kernels (:mod:`iarc_gym.sim.intercept`).

Quick example: in the default ``grid49`` layout the UAV starts 2 m above the origin and
the target 50 m away (positions in metres through the layout):

>>> import gymnasium as gym
>>> import iarc_gym
>>> env = gym.make("iarc_gym/Intercept-v0")
>>> obs, info = env.reset(seed=0)
>>> env.unwrapped.layout.value(obs, "uav_pos").round(3)
array([0., 0., 2.])
>>> env.unwrapped.layout.value(obs, "target_pos").round(3)
array([-30. ,  40. ,   0.1])
>>> obs, reward, terminated, truncated, info = env.step([0.0, 0.0, 0.0])
>>> terminated, info["is_success"], info["time"]
(False, False, 0.1)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from ..checks import check_dt, check_int, check_params
from ..sim.intercept import (
    FAILURE_SCENARIOS,
    LAYOUTS,
    InterceptParams,
    InterceptState,
    Outcome,
    Scenario,
    TargetMotion,
    advance,
    scenario,
)
from ..vehicle import UAVModel, make_uav_model
from .faces import TaskEnv, TaskVectorEnv
from .intercept_obs import (
    FLOOR_MARGIN,
    OBS_FIELDS,
    OBSTACLE_TOP_MARGIN,
    InterceptScene,
    InterceptTaskParams,
    _observe_parallel,
    _observe_serial,
    intercept_layout,
    intercept_scales,
)
from .task import SeededWorlds, Task

__all__ = [
    "FLOOR_MARGIN",
    "OBS_FIELDS",
    "OBSTACLE_TOP_MARGIN",
    "InterceptBatch",
    "InterceptEnv",
    "InterceptScene",
    "InterceptTaskParams",
    "InterceptVectorEnv",
    "LAYOUTS",
    "FAILURE_SCENARIOS",
    "Scenario",
    "intercept_layout",
    "intercept_scales",
    "scenario",
]


def _as_per_world(name, value, n, width=None):
    """``value`` broadcast to (n,) or (n, width) float64, checked finite."""
    try:
        a = np.asarray(value, np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numbers, got {type(value).__name__}") from None
    shape = (n,) if width is None else (n, width)
    try:
        a = np.broadcast_to(a, shape).copy()
    except ValueError:
        raise ValueError(f"{name} must have shape {shape[1:]} or {shape}, got {a.shape}") from None
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or inf")
    return a


MAX_DENSITY = 0.05
"""Largest obstacle density of the ``random`` layout, obstacles per m^2 (500 obstacles on
its 100 m x 100 m field; a bound so that a reset and a step take bounded time)."""


MAX_TARGET_SPEED = 100.0
"""Largest ``target_speed``, m/s."""


class InterceptBatch(SeededWorlds, Task):
    """B Intercept worlds and the task around them (a :class:`~iarc_gym.envs.task.Task`;
    see :class:`InterceptEnv`). ``task_params`` may be given as a dict of
    :class:`InterceptTaskParams` fields (as YAML and ``--env-kwargs`` write it).

    ``density`` (obstacles per m^2, ``random`` only), ``uav_start`` ((3,) m) and
    ``target_speed`` (m/s, along the layout's initial heading) may be given per world
    ((B,), (B, 3) and (B,)). ``target_velocity0`` (B, 2) m/s holds each world's initial
    target velocity.
    """

    n_agents = 1
    render_modes = ("rgb_array",)
    scene = InterceptScene  # each task builds its own (Task.scene)

    def __init__(
        self,
        n_worlds: int,
        *,
        layout="grid49",
        density=0.005,
        uav_model: str | UAVModel | None = None,
        dt: float = 0.1,
        params: InterceptParams | None = None,
        task_params: InterceptTaskParams | None = None,
        uav_start=None,
        target_speed: float | None = None,
        target_motion: str | None = None,
    ) -> None:
        b = check_int("n_worlds", n_worlds, 1, 1 << 20)
        self.params = InterceptParams() if params is None else params
        if not isinstance(self.params, InterceptParams):
            raise TypeError(f"params must be InterceptParams, got {type(params).__name__}")
        self.task_params = check_params("task_params", task_params, InterceptTaskParams)
        self.dt = check_dt(dt)
        self.uav = make_uav_model(uav_model)
        self.scenario = sc = scenario(layout)
        self.density = _as_per_world("density", density, b)
        if ((self.density < 0) | (self.density > MAX_DENSITY)).any():
            raise ValueError(f"density must be in [0, {MAX_DENSITY}] obstacles per m^2")
        self.uav_start = _as_per_world(
            "uav_start", sc.uav_start if uav_start is None else uav_start, b, 3
        )
        if (self.uav_start[:, 2] < 0).any():
            raise ValueError("uav_start z must be >= 0 (the floor is at z = 0)")
        v0 = np.asarray(sc.target_velocity, np.float64)
        nv = float(np.linalg.norm(v0))
        if target_speed is None:
            self.target_velocity0 = np.tile(v0, (b, 1))
        else:
            ts = _as_per_world("target_speed", target_speed, b)
            if ((ts < 0) | (ts > MAX_TARGET_SPEED)).any():
                raise ValueError(f"target_speed must be in [0, {MAX_TARGET_SPEED}] m/s")
            heading = v0 / nv if nv > 0 else np.array([1.0, 0.0])
            self.target_velocity0 = ts[:, None] * heading
        motion = sc.target_motion if target_motion is None else target_motion
        if not isinstance(motion, str) or motion.upper() not in TargetMotion.__members__:
            raise ValueError(
                f"unknown target_motion {motion!r}; valid: "
                f"{', '.join(m.lower() for m in TargetMotion.__members__)}"
            )
        self.target_motion = TargetMotion[motion.upper()]
        self._fixed = np.asarray(sc.obstacles, np.float64).reshape(-1, 3)
        if sc.random_region is not None:
            x0, y0, x1, y1 = sc.random_region
            self._n_random = np.round(self.density * (x1 - x0) * (y1 - y0)).astype(np.int64)
        else:
            self._n_random = np.zeros(b, np.int64)
        m = len(self._fixed) + int(self._n_random.max(initial=0))
        self.state = InterceptState(b, m, self.uav.extra_size)
        self.layout = intercept_layout(self.task_params, self.params)
        self._offsets = self.layout.offsets(OBS_FIELDS)
        self._scales = intercept_scales(self.layout)
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.scene = InterceptScene(self)
        self._init_rngs(b)
        self._cmd = np.zeros((b, 1, 3))
        self._prev = np.zeros((b, 3))
        self.reward = np.zeros(b)
        self._d0 = np.ones(b)
        self._phi = np.zeros(b)

    def _distance(self) -> np.ndarray:
        s = self.state
        return np.linalg.norm(s.uav_pos[:, 0] - s.target_pos, axis=1)

    @property
    def n_worlds(self) -> int:
        return self.state.n_worlds

    @property
    def done(self) -> np.ndarray:
        return self.state.outcome != Outcome.RUNNING

    def _draw_obstacles(self, i: int) -> np.ndarray:
        sc, n = self.scenario, int(self._n_random[i])
        if n == 0:
            return np.zeros((0, 3))
        x0, y0, x1, y1 = sc.random_region
        rng = self.rngs[i]
        starts = np.array([self.uav_start[i, :2], sc.target_start])
        pts = np.empty((0, 2))
        for _ in range(1000):
            cand = rng.uniform((x0, y0), (x1, y1), size=(n, 2))
            d = np.linalg.norm(cand[:, None, :] - starts[None], axis=-1).min(axis=1)
            pts = np.concatenate([pts, cand[d >= sc.start_clearance + sc.radius]])
            if len(pts) >= n:
                return np.column_stack([pts[:n], np.full(n, sc.radius)])
        raise ValueError("the random layout's region leaves no room clear of the starts")

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Reset the worlds in ``mask`` (all when None) from their generators."""
        s, sc = self.state, self.scenario
        if mask is None:
            mask = np.ones(self.n_worlds, np.bool_)
        for i in np.flatnonzero(mask):
            obs = np.concatenate([self._fixed, self._draw_obstacles(i)])
            n = len(obs)
            s.obstacle_pos[i] = 0.0
            s.obstacle_radius[i] = 0.0
            s.obstacle_pos[i, :n] = obs[:, :2]
            s.obstacle_radius[i, :n] = obs[:, 2]
            s.n_obstacles[i] = n
            s.target_key[i] = np.uint64(self.rngs[i].integers(0, 2**63 - 1))
        s.uav_pos[mask, 0] = self.uav_start[mask]
        s.uav_vel[mask] = 0.0
        s.uav_floor[mask] = 0.0
        s.target_pos[mask, :2] = sc.target_start
        s.target_pos[mask, 2] = self.params.target_height
        s.target_vel[mask, :2] = self.target_velocity0[mask]
        s.target_vel[mask, 2] = 0.0
        s.target_acc[mask] = 0.0
        s.target_motion[mask] = int(self.target_motion)
        s.target_speed[mask] = np.linalg.norm(self.target_velocity0[mask], axis=1)
        s.field_lo[mask] = sc.field[:2]
        s.field_hi[mask] = sc.field[2:]
        s.time[mask] = 0.0
        s.steps[mask] = 0
        s.outcome[mask] = Outcome.RUNNING
        s.path_length[mask] = 0.0
        s.contact_speed[mask] = 0.0
        self.uav.reset(mask, s.uav_pos, s.uav_vel, s.uav_extra)
        r = self.uav.body_radius
        gap = np.linalg.norm(s.uav_pos[:, None, 0, :2] - s.obstacle_pos, axis=-1)
        gap = np.where(np.arange(s.obstacle_pos.shape[1]) < s.n_obstacles[:, None], gap, np.inf)
        gap = (gap - s.obstacle_radius - r).min(axis=1, initial=np.inf)
        s.min_clearance[mask] = gap[mask]
        self.reward[mask] = 0.0
        self._d0[mask] = np.maximum(self._distance()[mask], 1e-6)
        self._phi[mask] = -self.task_params.approach_weight

    def set_actions(self, actions) -> None:
        """Turn ``actions`` (B, 3), as the face checked them, into velocity commands (see
        :meth:`~iarc_gym.vehicle.UAVModel.command_from_action`)."""
        a = np.asarray(actions, np.float64)
        self.uav.command_from_action(a.reshape(self.n_worlds, 1, 3), out=self._cmd)

    def step(self, active: np.ndarray | None = None) -> None:
        """Advance the worlds in ``active`` (all running ones when None) by dt."""
        s, p, tp = self.state, self.params, self.task_params
        active = ~self.done if active is None else active & ~self.done
        np.copyto(self._prev, s.uav_pos[:, 0])
        self.uav.step(
            s.uav_pos,
            s.uav_vel,
            s.uav_extra,
            self._cmd,
            floor=s.uav_floor,
            active=active,
            dt=self.dt,
        )
        advance(s, self._prev, active, self.dt, p=p, uav_radius=self.uav.body_radius)
        out = s.outcome
        r = np.where(active, tp.time_penalty * self.dt, 0.0)
        r += np.where(active & (out == Outcome.RENDEZVOUS), tp.success_reward, 0.0)
        failed = (out == Outcome.CRASH) | (out == Outcome.OBSTACLE)
        r += np.where(active & failed, tp.failure_reward, 0.0)
        if tp.approach_weight:
            phi = np.where(
                out == Outcome.RUNNING, -tp.approach_weight * self._distance() / self._d0, 0.0
            )
            r += np.where(active, phi - self._phi, 0.0)
            self._phi = np.where(active, phi, self._phi)
        self.reward[:] = r

    def observe(
        self, out: np.ndarray | None = None, active: np.ndarray | None = None
    ) -> np.ndarray:
        """Fill ``out`` (B, layout.size) float32 with every world's observation, or only
        the rows of the worlds in ``active`` (B,) bool (the others keep their values)."""
        if out is None:
            out = np.empty((self.n_worlds, self.layout.size), np.float32)
        if active is None:
            active = np.ones(self.n_worlds, np.bool_)
        kernel = _observe_parallel if self.n_worlds >= 256 else _observe_serial
        s, tp = self.state, self.task_params
        kernel(
            self._offsets,
            out,
            s.uav_pos,
            s.uav_vel,
            s.target_pos,
            s.target_vel,
            s.obstacle_pos,
            s.obstacle_radius,
            s.n_obstacles,
            s.time,
            int(tp.n_observed),
            *self._scales,
            np.ascontiguousarray(active, np.bool_),
        )
        return out

    def rewards(self) -> np.ndarray:
        return self.reward

    def terminated(self) -> np.ndarray:
        out = self.state.outcome
        return (out == Outcome.RENDEZVOUS) | (out == Outcome.CRASH) | (out == Outcome.OBSTACLE)

    def truncated(self) -> np.ndarray:
        return self.state.outcome == Outcome.TIMEOUT

    def info_arrays(self, agent: int = 0) -> dict[str, np.ndarray]:
        """Per-world info as (B,) arrays (see :class:`InterceptEnv`)."""
        s = self.state
        out = s.outcome
        contact = (out == Outcome.RENDEZVOUS) | (out == Outcome.CRASH)
        return {
            "is_success": out == Outcome.RENDEZVOUS,
            "outcome": out.copy(),
            "time": s.time.copy(),
            "time_to_contact": np.where(contact, s.time, np.inf),
            "path_length": s.path_length.copy(),
            "min_clearance": s.min_clearance.copy(),
            "contact_speed": s.contact_speed.copy(),
        }

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """Copies of world ``index``'s state (see
        :class:`~iarc_gym.sim.intercept.InterceptState`) with the UAV axis dropped."""
        d = self.state.world(index)
        for k in ("uav_pos", "uav_vel", "uav_extra", "uav_floor"):
            d[k] = d[k][0]
        d["time"] = float(d["time"])
        return d

    def render(self, index: int, size: int) -> np.ndarray:
        """World ``index`` seen from above with its legend, (size, size, 3) uint8 RGB
        (:func:`~iarc_gym.render.intercept.render_intercept`, docs/rendering.md)."""
        from ..render.intercept import render_intercept

        return render_intercept(
            self.world_state(index), size, self.uav.body_radius, self.params.target_radius
        )


class InterceptEnv(TaskEnv):
    """Intercept: a UAV must rendezvous with (land on) a moving ground target among
    stationary cylindrical obstacles.

    ## Description
    The experiment of the thesis' chapter 6. The target is a cylinder of radius 0.17 m
    whose top plate is 0.1 m above the floor; it moves at constant velocity, by the
    chapter 4 random-acceleration model with bounded speed, or evasively (away from the
    UAV), and is kept inside its field rectangle by reflection. Obstacles are vertical
    cylinders (radius 1 m in the named layouts) taller than any flight altitude. The UAV
    flies in 3D (z up) above a floor at z = 0; there is no ceiling. Layouts
    (``layout=``): ``grid49`` (7 x 7 obstacles, 5 m spacing, the target west to east
    along the top), ``random`` (a 100 m x 100 m field at ``density`` obstacles per m^2),
    the named weaknesses of potential fields ``los_obstacle``, ``u_trap``, ``narrow_gap``,
    ``goal_near_obstacle``, ``fast_crossing``, ``grid_corridor``, or a user layout (an
    (M, 3) array of obstacle x, y, radius). See :data:`LAYOUTS`.

    ## Action Space
    ``Box(-1, 1, (3,), float32)``: a world-frame velocity command, as in Mission7a-v0:
    (a0, a1) times the top horizontal speed (6 m/s kinematic), shortened to it; a2 times
    the top climb rate (2 m/s). NaN or inf raises ``ValueError``.

    ## Observation Space
    With ``obs_mode="truth"`` (the default), a finite ``Box`` of 12 + 4 K + 1 float32
    (K = ``task_params.n_observed`` = 8: 45 values), read by name with
    ``env.unwrapped.layout.slice(obs, name)``:

    | field | shape | meaning |
    | --- | --- | --- |
    | `uav_pos` | (3,) | UAV x, y, z over 100 m |
    | `uav_vel` | (3,) | UAV velocity over 10 m/s |
    | `target_pos` | (3,) | target top-plate centre over 100 m |
    | `target_vel` | (3,) | target velocity over 10 m/s |
    | `obstacle_rel` | (K, 2) | K nearest obstacles (surface distance): centre - UAV x, y, / 100 m |
    | `obstacle_radius` | (K,) | their radii over 100 m |
    | `obstacle_valid` | (K,) | 1 for an obstacle, 0 for padding (fewer than K) |
    | `time` | (1,) | time over time_limit |

    Values are clipped to [-4, 4].

    ``obs_mode="perception"`` (thesis chapter 5): the target fields come from the UAV's
    downward camera through Hough-circle detection and the tracker of
    :mod:`iarc_gym.perception`, one frame per step; with a confirmed track, `target_pos`
    is its estimated position (z the plate height) and `target_vel` its estimated
    velocity (vz 0), scaled as above, else both are 0. Three values follow: `target_seen`
    (1,) (detected in this frame), `target_age` (1,) (time unseen over 10 s, 1 without a
    track) and `target_sigma` (1,) (position standard deviation over 1 m, 1 without a
    track), 48 in all. The UAV, obstacle and time fields stay true. The camera sees the
    floor with a 1 m grid, the target (as Mission7a-v0's robots) and the obstacles as
    cylinders of their radii rising above the camera. ``obs_mode="camera"``: the image
    itself, ``Box(0, 255, (H, W, 3), uint8)`` RGB at ``camera_size`` (default the camera's
    640 x 480). The ground truth stays in ``world_state()``; perception draws nothing from
    the world's generator (its noise is keyed from the world's ``target_key``).

    ## Rewards
    ``task_params.time_penalty`` x dt every step (-0.001 at dt = 0.1 s), plus
    ``success_reward`` (+10) on a rendezvous and ``failure_reward`` (-10) on a crash or
    an obstacle contact, plus the potential-based approach term
    (``task_params.approach_weight``, default 1: the UAV's progress toward the target over
    its starting distance; it sums to exactly 1 over every run, docs/rewards.md).

    Expected returns (mean over 32 development seeds, grid49;
    ``python scripts/reward_returns.py``):

    | crash (into the nearest obstacle) | hover | random | ``pfpn`` |
    | --- | --- | --- | --- |
    | -9.01 | -2.00 | -8.04 | 10.73 |

    ## Starting State
    The layout's: UAV at rest at ``uav_start`` (grid49: the origin at 2 m altitude), the
    target at its start with its initial velocity. ``random`` draws its obstacles from
    the seeded generator (none within 5 m of either start), and the random target's
    stream is keyed from it too.

    ## Episode End
    - Termination: a rendezvous (target contact with |v_uav - v_target| < 1 m/s:
      success), a crash (target contact at 1 m/s or more) or an obstacle contact.
      Contacts follow the thesis' cylinder test (horizontal centre distance below the
      sum of radii; for the target also the UAV's underside at most 0.1 m above the top
      plate).
    - Truncation: ``params.time_limit`` (300 s) of simulated time.

    ## Info
    ``is_success`` (rendezvous), ``outcome`` (:class:`~iarc_gym.sim.intercept.Outcome`),
    ``time`` (s), ``time_to_contact`` (s; inf unless the run ended in a target contact),
    ``path_length`` (m), ``min_clearance`` (m, smallest gap between the UAV's and an
    obstacle's surfaces; inf without obstacles), ``contact_speed`` (m/s).

    ## Arguments
    | argument | default | meaning |
    | --- | --- | --- |
    | `layout` | "grid49" | a name of `LAYOUTS` or an (M, 3) array |
    | `density` | 0.005 | obstacles per m^2 (`random` only) |
    | `uav_model` | "kinematic" | "kinematic", "x8" or a UAVModel |
    | `dt` | 0.1 | env step, s |
    | `params` | InterceptParams() | the world: radii, contact thresholds, time limit |
    | `task_params` | InterceptTaskParams() | observation scales, K, rewards |
    | `uav_start` | layout's | (3,) m |
    | `target_speed` | layout's (1 m/s) | m/s, along the layout's initial heading |
    | `target_motion` | layout's | "constant", "random" or "evasive" |
    | `obs_mode` | "truth" | "truth", "perception" or "camera" (see Observation Space) |
    | `camera_size` | None | (w, h) of the camera observation, px (downscaled), or None |
    | `perception` | None | an `iarc_gym.perception.PerceptionParams` (camera, detector, tracker) |
    | `degradations` | None | {name: severity 0-5}, see `iarc_gym.perception.degrade` |
    | `render_mode` | None | None or "rgb_array" (top-down view with a legend, docs/rendering.md) |
    | `render_size` | 512 | side of the rendered image, px |

    ## Version History
    - v0: first release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    task_class = InterceptBatch


class InterceptVectorEnv(TaskVectorEnv):
    """N Intercept-v0 worlds in one batch (see :class:`InterceptEnv` for the task, spaces
    and arguments, and :mod:`iarc_gym.envs.faces` for ``num_envs``, ``max_episode_steps``,
    ``autoreset_mode`` and ``reset_mask``); ``density``, ``uav_start`` and ``target_speed``
    may be given per world. With ``obs_mode="perception"`` or ``"camera"`` each world has
    its own camera, detector and tracker.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": TaskVectorEnv.metadata["autoreset_mode"],
    }
    task_class = InterceptBatch
