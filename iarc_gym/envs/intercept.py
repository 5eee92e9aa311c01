"""``iarc_gym/Intercept-v0``: a UAV must rendezvous with a moving ground target among
stationary cylindrical obstacles (the thesis' chapter 6 experiment as an env).

:class:`InterceptBatch` holds B worlds and the task around them; :class:`InterceptEnv` is
a batch of one and :class:`InterceptVectorEnv` (the registry's vector entry point) a
batch of N, so both run the same kernels (:mod:`iarc_gym.sim.intercept`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..sim.intercept import (
    InterceptParams,
    InterceptState,
    Outcome,
    TargetMotion,
    advance,
    observe,
)
from ..vehicle import UAVModel, make_uav_model
from .core import check_dt, check_unknown_kwargs
from .mission7a import OBS_MODES, check_obs_mode
from .obs import ObsField, ObsLayout
from .vector import resolve_seeds

__all__ = [
    "InterceptBatch",
    "InterceptEnv",
    "InterceptVectorEnv",
    "InterceptPerceptionView",
    "LAYOUTS",
    "OBS_MODES",
    "Scenario",
    "intercept_layout",
    "scenario",
]


@dataclass(frozen=True)
class Scenario:
    """One Intercept layout (SI units, world frame).

    Attributes:
        obstacles: (M, 3) rows of obstacle x, y, radius, m (empty for ``random``).
        uav_start: (3,) UAV position, m (z: its underside).
        target_start: (2,) target x, y, m.
        target_velocity: (2,) initial target velocity, m/s (its norm is the target speed).
        target_motion: a :class:`~iarc_gym.sim.intercept.TargetMotion` name.
        field: (x_lo, y_lo, x_hi, y_hi) m, the rectangle the target is kept in.
        random_region: (x_lo, y_lo, x_hi, y_hi) m where ``random`` draws obstacles, or None.
        radius: obstacle radius of ``random``, m; start_clearance: no drawn obstacle
            comes closer than this to the UAV's or the target's start, m.
        doc: what the layout tests.
    """

    obstacles: tuple = ()
    uav_start: tuple = (0.0, 0.0, 2.0)
    target_start: tuple = (0.0, 40.0)
    target_velocity: tuple = (1.0, 0.0)
    target_motion: str = "CONSTANT"
    field: tuple = (-50.0, -50.0, 50.0, 50.0)
    random_region: tuple | None = None
    radius: float = 1.0
    start_clearance: float = 4.0
    doc: str = ""


def _grid(xs, ys, radius=1.0):
    return tuple((float(x), float(y), radius) for y in ys for x in xs)


_GRID_X = range(-15, 16, 5)
_GRID_Y = range(5, 36, 5)

LAYOUTS: dict[str, Scenario] = {
    "grid49": Scenario(
        obstacles=_grid(_GRID_X, _GRID_Y),
        uav_start=(0.0, 0.0, 2.0),
        target_start=(-30.0, 40.0),
        target_velocity=(1.0, 0.0),
        field=(-60.0, -10.0, 60.0, 60.0),
        doc="thesis ch. 6: 7 x 7 obstacles of radius 1 m at 5 m spacing; the target "
        "drives west to east along the top; the UAV starts south of the grid at the origin",
    ),
    "random": Scenario(
        uav_start=(0.0, 0.0, 2.0),
        target_start=(0.0, 100.0),
        target_velocity=(1.0, 0.0),
        target_motion="RANDOM",
        field=(0.0, 0.0, 100.0, 100.0),
        random_region=(0.0, 5.0, 100.0, 95.0),
        doc="thesis ch. 6 Monte Carlo: a 100 m x 100 m field with obstacles of radius 1 m "
        "drawn uniformly at `density` per m^2; the target starts at the north-west corner",
    ),
    "los_obstacle": Scenario(
        obstacles=((0.0, 10.0, 1.0),),
        target_start=(0.0, 20.0),
        target_velocity=(0.0, 0.0),
        doc="weakness 1: an obstacle exactly on the line of sight to a still target "
        "(attraction and repulsion cancel: a local minimum)",
    ),
    "u_trap": Scenario(
        obstacles=tuple((float(x), 12.0, 1.0) for x in range(-6, 7, 2))
        + tuple((float(sx), float(y), 1.0) for sx in (-6, 6) for y in (6, 8, 10)),
        target_start=(0.0, 25.0),
        target_velocity=(0.0, 0.0),
        doc="weakness 2: a U of obstacles open toward the UAV between it and a still target",
    ),
    "narrow_gap": Scenario(
        obstacles=((-1.8, 10.0, 1.0), (1.8, 10.0, 1.0)),
        target_start=(0.0, 20.0),
        target_velocity=(0.0, 0.0),
        doc="weakness 3: the line of sight runs through a 1.6 m gap, narrower than 2 rho",
    ),
    "goal_near_obstacle": Scenario(
        obstacles=((0.0, 21.8, 1.0),),
        target_start=(0.0, 20.0),
        target_velocity=(0.0, 0.0),
        doc="weakness 4: the target stands still within rho of an obstacle",
    ),
    "fast_crossing": Scenario(
        target_start=(-40.0, 20.0),
        target_velocity=(8.0, 0.0),
        doc="weakness 5: the target crosses the line of sight at 8 m/s, faster than the UAV",
    ),
    "grid_corridor": Scenario(
        obstacles=_grid(_GRID_X, _GRID_Y),
        uav_start=(2.5, -2.0, 2.0),
        target_start=(2.5, 45.0),
        target_velocity=(0.0, 0.0),
        field=(-60.0, -10.0, 60.0, 60.0),
        doc="weakness 6: the grid with the line of sight straight along a corridor "
        "(both sides repel: oscillation)",
    ),
}
"""The named layouts (``layout=``); a (M, 3) array of x, y, radius rows is a user layout."""

FAILURE_SCENARIOS = (
    "los_obstacle",
    "u_trap",
    "narrow_gap",
    "goal_near_obstacle",
    "fast_crossing",
    "grid_corridor",
)
"""The named weaknesses of potential fields, in the order of the guidance notes."""


def scenario(layout) -> Scenario:
    """The :class:`Scenario` of ``layout``: a name of :data:`LAYOUTS`, a Scenario, or a
    user layout (an (M, 3) array of obstacle x, y, radius rows, m, with grid49's starts)."""
    if isinstance(layout, Scenario):
        return layout
    if isinstance(layout, str):
        if layout not in LAYOUTS:
            raise ValueError(
                f"unknown layout {layout!r}; valid layouts: {', '.join(LAYOUTS)} "
                "(or an (M, 3) array of obstacle x, y, radius)"
            )
        return LAYOUTS[layout]
    try:
        a = np.asarray(layout, np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"layout must be a name, a Scenario or an (M, 3) array, got {type(layout).__name__}"
        ) from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"a user layout must have shape (M, 3) (x, y, radius), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError("the user layout contains NaN or inf")
    if (a[:, 2] <= 0).any():
        raise ValueError("obstacle radii of the user layout must be > 0")
    base = LAYOUTS["grid49"]
    return Scenario(
        obstacles=tuple(map(tuple, a)),
        uav_start=base.uav_start,
        target_start=base.target_start,
        target_velocity=base.target_velocity,
        field=base.field,
        doc="user layout",
    )


def intercept_layout(n_observed: int = 8) -> ObsLayout:
    """The Intercept-v0 observation layout with K = ``n_observed`` nearest obstacles."""
    k = int(n_observed)
    return ObsLayout(
        [
            ObsField("uav_pos", (3,), -4.0, 4.0, "UAV x, y, z over pos_scale (100 m)"),
            ObsField("uav_vel", (3,), -4.0, 4.0, "UAV velocity over vel_scale (10 m/s)"),
            ObsField("target_pos", (3,), -4.0, 4.0, "target top-plate centre over pos_scale"),
            ObsField("target_vel", (3,), -4.0, 4.0, "target velocity over vel_scale"),
            ObsField(
                "obstacle_rel",
                (k, 2),
                -4.0,
                4.0,
                "nearest obstacles' centres minus the UAV's x, y, over pos_scale",
            ),
            ObsField("obstacle_radius", (k,), 0.0, 4.0, "their radii over pos_scale"),
            ObsField("obstacle_valid", (k,), 0.0, 1.0, "1 for an obstacle, 0 for padding"),
            ObsField("time", (1,), 0.0, 1.0, "time over time_limit"),
        ]
    )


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


class InterceptBatch:
    """B Intercept worlds and the task around them (see :class:`InterceptEnv`).

    ``density`` (obstacles per m^2, ``random`` only) and ``uav_start`` ((3,) m) may be
    given per world ((B,) and (B, 3)).
    """

    def __init__(
        self,
        n_worlds: int,
        layout="grid49",
        density=0.005,
        uav_model: str | UAVModel | None = None,
        dt: float = 0.1,
        params: InterceptParams | None = None,
        uav_start=None,
        target_speed: float | None = None,
        target_motion: str | None = None,
    ) -> None:
        b = int(n_worlds)
        self.params = params or InterceptParams()
        if not isinstance(self.params, InterceptParams):
            raise TypeError(f"params must be InterceptParams, got {type(params).__name__}")
        self.dt = check_dt(dt)
        self.uav = make_uav_model(uav_model)
        self.scenario = sc = scenario(layout)
        self.density = _as_per_world("density", density, b)
        if (self.density < 0).any():
            raise ValueError("density must be >= 0 obstacles per m^2")
        self.uav_start = _as_per_world(
            "uav_start", sc.uav_start if uav_start is None else uav_start, b, 3
        )
        if (self.uav_start[:, 2] < 0).any():
            raise ValueError("uav_start z must be >= 0 (the floor is at z = 0)")
        v0 = np.asarray(sc.target_velocity, np.float64)
        if target_speed is not None:
            ts = float(target_speed)
            if not (math.isfinite(ts) and ts >= 0):
                raise ValueError(f"target_speed must be finite and >= 0 m/s, got {target_speed}")
            nv = np.linalg.norm(v0)
            v0 = v0 * (ts / nv) if nv > 0 else np.array([ts, 0.0])
        self.target_velocity0 = v0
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
        self.layout = intercept_layout(self.params.n_observed)
        self.rngs: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(b)]
        self._cmd = np.zeros((b, 1, 3))
        self._prev = np.zeros((b, 3))
        self.reward = np.zeros(b)

    @property
    def n_worlds(self) -> int:
        return self.state.n_worlds

    @property
    def done(self) -> np.ndarray:
        return self.state.outcome != Outcome.RUNNING

    def seed(self, index: int, seed: int | None) -> None:
        self.rngs[index] = seeding.np_random(seed)[0]

    def _draw_obstacles(self, i: int) -> np.ndarray:
        sc, n = self.scenario, int(self._n_random[i])
        if n == 0:
            return np.zeros((0, 3))
        x0, y0, x1, y1 = sc.random_region
        rng = self.rngs[i]
        starts = np.array([self.uav_start[i, :2], sc.target_start])
        pts = np.empty((0, 2))
        while len(pts) < n:
            cand = rng.uniform((x0, y0), (x1, y1), size=(n, 2))
            d = np.linalg.norm(cand[:, None, :] - starts[None], axis=-1).min(axis=1)
            pts = np.concatenate([pts, cand[d >= sc.start_clearance + sc.radius]])
        return np.column_stack([pts[:n], np.full(n, sc.radius)])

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
        s.target_vel[mask, :2] = self.target_velocity0
        s.target_vel[mask, 2] = 0.0
        s.target_acc[mask] = 0.0
        s.target_motion[mask] = int(self.target_motion)
        s.target_speed[mask] = float(np.linalg.norm(self.target_velocity0))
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

    def set_actions(self, actions, shape: tuple[int, ...]) -> None:
        """Read ``actions`` as ``shape`` and turn them into velocity commands (see
        :meth:`~iarc_gym.vehicle.UAVModel.command_from_action`); ``ValueError`` on a
        wrong shape or NaN/inf, leaving the world unchanged."""
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"action cannot be read as numbers of shape {shape}: {e}") from None
        if a.shape != shape:
            if a.size != int(np.prod(shape)):
                raise ValueError(f"action has shape {a.shape}; expected {shape}")
        self.uav.command_from_action(a.reshape(self.n_worlds, 1, 3), out=self._cmd)

    def step(self, active: np.ndarray | None = None) -> None:
        """Advance the worlds in ``active`` (all running ones when None) by dt."""
        s, p = self.state, self.params
        if active is None:
            active = ~self.done
        active = active & ~self.done
        np.copyto(self._prev, s.uav_pos[:, 0])
        self.uav.step(s.uav_pos, s.uav_vel, s.uav_extra, self._cmd, s.uav_floor, active, self.dt)
        advance(s, self._prev, active, self.dt, p, self.uav.body_radius)
        out = s.outcome
        r = np.where(active, p.time_penalty * self.dt, 0.0)
        r += np.where(active & (out == Outcome.RENDEZVOUS), p.success_reward, 0.0)
        r += np.where(
            active & ((out == Outcome.CRASH) | (out == Outcome.OBSTACLE)), p.failure_reward, 0.0
        )
        self.reward[:] = r

    def observe(self, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty((self.n_worlds, self.layout.size), np.float32)
        return observe(self.state, out, self.params)

    def info_arrays(self) -> dict[str, np.ndarray]:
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

    def world_state(self, b: int = 0) -> dict[str, Any]:
        """Copies of world ``b``'s state (see :class:`~iarc_gym.sim.intercept.InterceptState`)
        with the UAV axis dropped."""
        d = self.state.world(b)
        for k in ("uav_pos", "uav_vel", "uav_extra", "uav_floor"):
            d[k] = d[k][0]
        d["time"] = float(d["time"])
        return d


OBSTACLE_TOP_MARGIN = 2.0
"""Intercept's obstacles are drawn up to this far above the camera, m (they are taller
than any flight altitude; a camera looking down sees nothing higher)."""

FLOOR_MARGIN = 20.0
"""The drawn floor reaches at least this far beyond the field on every side, m."""


class InterceptPerceptionView:
    """The perception side of an Intercept observation for B worlds (all the perception
    work of ``obs_mode != "truth"``; see :mod:`iarc_gym.perception`).

    Each world has a :class:`~iarc_gym.perception.PerceptionObserver` for one target of
    ``params.target_radius`` with its plate at ``params.target_height``, on a square floor
    the size of the field's longer side. The renderer's frame is the world's shifted by
    the field centre (its arena centre); tracks are shifted back. Obstacles are drawn as
    cylinders of their own radii up to :data:`OBSTACLE_TOP_MARGIN` above the camera.
    """

    def __init__(self, batch: InterceptBatch, obs_mode: str, camera_size, perception,
                 degradations) -> None:  # fmt: skip
        import dataclasses

        from ..perception import observer as po
        from ..rules import MissionRules

        self.po = po
        self.batch = batch
        self.mode = obs_mode
        x0, y0, x1, y1 = (float(v) for v in batch.scenario.field)
        self.centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
        size = max(x1 - x0, y1 - y0)
        bp = batch.params
        self.rules = MissionRules().replace(
            n_targets=1,
            target_radius=bp.target_radius,
            target_height=bp.target_height,
            arena_size=size,
        )
        if perception is not None and not isinstance(perception, po.PerceptionParams):
            raise TypeError(
                f"perception must be a PerceptionParams, got {type(perception).__name__}"
            )
        pp = perception or po.PerceptionParams()
        extent = max(pp.scene.floor_extent, 0.5 * size + FLOOR_MARGIN)
        pp = dataclasses.replace(pp, scene=dataclasses.replace(pp.scene, floor_extent=extent))
        self.observers = [
            po.PerceptionObserver(self.rules, pp, degradations) for _ in range(batch.n_worlds)
        ]
        self.params = self.observers[0].p
        self.camera_size = po.check_camera_size(camera_size, self.params)
        self.layout = po.perception_layout(batch.layout, 1)
        self.base_size = batch.layout.size

    def space(self) -> spaces.Box:
        """The image observation space (``camera`` mode): uint8 (H, W, 3) RGB."""
        return spaces.Box(0, 255, self.po.camera_space_shape(self.camera_size), np.uint8)

    def reset(self, mask: np.ndarray) -> None:
        """Forget the tracks of the worlds in ``mask`` and re-seed their noise generators
        from their new ``target_key`` (drawn from the env's seeded generator at reset)."""
        keys = self.batch.state.target_key
        for i in np.flatnonzero(mask):
            self.observers[i].reset(self.po.perception_rng(int(keys[i]), 0))

    def _scene(self, i: int):
        """World i's camera pose and scene arguments, in the renderer's frame."""
        s, c = self.batch.state, self.centre
        n = int(s.n_obstacles[i])
        uav = s.uav_pos[i, 0].copy()
        uav[:2] -= c
        pose = self.observers[i].camera.pose(uav, self.po.uav_euler(self.batch.uav,
                                                                    s.uav_extra[i, 0]))  # fmt: skip
        v = s.target_vel[i, :2]
        speed = math.hypot(v[0], v[1])
        tdir = (v / speed if speed > 0 else np.zeros(2))[None]
        radius = s.obstacle_radius[i, :n]
        top = np.full(n, max(float(uav[2]), 0.0) + OBSTACLE_TOP_MARGIN)
        args = ((s.target_pos[i, :2] - c)[None], tdir, np.ones(1, np.bool_),
                s.obstacle_pos[i, :n] - c, top)  # fmt: skip
        return pose, args, s.uav_vel[i, 0], radius

    def fill(self, i: int, base_obs: np.ndarray, dt: float, out: np.ndarray) -> np.ndarray:
        """World i's perception observation (layout.size,) into ``out``: ``base_obs`` (the
        truth observation) with its target fields replaced by one tracker frame ``dt`` s
        after the last."""
        out[: self.base_size] = base_obs
        out[self.base_size :] = 0.0
        pose, args, vel, radius = self._scene(i)
        frame = self.observers[i].step(pose, *args, dt, vel, obstacle_radius=radius,
                                       pole_radius=radius)  # fmt: skip
        bp = self.batch.params
        self.po.fill_intercept_targets(out, self.layout, frame.tracks, self.params, bp.pos_scale,
                                       bp.vel_scale, bp.obs_bound, self.centre,
                                       bp.target_height)  # fmt: skip
        return out

    def image(self, i: int) -> np.ndarray:
        """World i's camera image at ``camera_size``, uint8 (H, W, 3) RGB (a new array)."""
        pose, args, vel, radius = self._scene(i)
        img = self.observers[i].image(pose, *args, vel, obstacle_radius=radius,
                                      pole_radius=radius)  # fmt: skip
        return self.po.resize_image(img, self.camera_size)


_KWARGS = [
    "layout",
    "density",
    "uav_model",
    "dt",
    "params",
    "uav_start",
    "target_speed",
    "target_motion",
]

_PERCEPTION_KWARGS = ["obs_mode", "camera_size", "perception", "degradations"]


class InterceptEnv(gym.Env):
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
    (K = ``params.n_observed`` = 8: 45 values), read by name with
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
    ``params.time_penalty`` x dt every step (-0.001 at dt = 0.1 s), plus
    ``success_reward`` (+10) on a rendezvous and ``failure_reward`` (-10) on a crash or
    an obstacle contact.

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
    | `params` | InterceptParams() | radii, thresholds, scales, rewards |
    | `uav_start` | layout's | (3,) m |
    | `target_speed` | layout's (1 m/s) | m/s |
    | `target_motion` | layout's | "constant", "random" or "evasive" |
    | `obs_mode` | "truth" | "truth", "perception" or "camera" (see Observation Space) |
    | `camera_size` | None | (w, h) of the camera observation, px (downscaled), or None |
    | `perception` | None | an `iarc_gym.perception.PerceptionParams` (camera, detector, tracker) |
    | `degradations` | None | {name: severity 0-5}, see `iarc_gym.perception.degrade` |

    ## Version History
    - v0: first release.
    """

    metadata = {"render_modes": [], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        obs_mode: str = "truth",
        camera_size: tuple[int, int] | None = None,
        perception=None,
        degradations: dict[str, int] | None = None,
        **kwargs: Any,
    ) -> None:
        unknown = {k: v for k, v in kwargs.items() if k not in _KWARGS}
        check_unknown_kwargs("InterceptEnv", unknown, ["render_mode"] + _KWARGS
                             + _PERCEPTION_KWARGS)  # fmt: skip
        if render_mode is not None:
            raise ValueError(f"Intercept-v0 has no render modes, got {render_mode!r}")
        check_obs_mode(obs_mode, "flat", camera_size, perception, degradations)
        self.render_mode = None
        self.obs_mode = obs_mode
        self.batch = InterceptBatch(1, **kwargs)
        self.params = self.batch.params
        self.layout = self.batch.layout
        self.uav = self.batch.uav
        self.dt = self.batch.dt
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.perception: InterceptPerceptionView | None = None
        if obs_mode != "truth":
            self.perception = InterceptPerceptionView(self.batch, obs_mode, camera_size,
                                                      perception, degradations)  # fmt: skip
            if obs_mode == "perception":
                self.layout = self.perception.layout
                self._pobs = np.zeros(self.layout.size, np.float32)
        if obs_mode == "camera":
            self.observation_space = self.perception.space()
        else:
            self.observation_space = self.layout.box()
        self._obs = np.zeros((1, self.batch.layout.size), np.float32)
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.batch.rngs[0] = self.np_random
        self.batch.reset()
        self._started = True
        if self.perception is not None:
            self.perception.reset(np.ones(1, np.bool_))
            return self._perception_observation(0.0), self._info()
        return self._observation(), self._info()

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self.batch.done[0]:
            raise RuntimeError("the episode has ended; call reset()")
        self.batch.set_actions(action, (3,))
        self.batch.step()
        out = int(self.batch.state.outcome[0])
        terminated = out in (Outcome.RENDEZVOUS, Outcome.CRASH, Outcome.OBSTACLE)
        truncated = out == Outcome.TIMEOUT
        obs = (
            self._observation()
            if self.perception is None
            else self._perception_observation(self.batch.dt)
        )
        return obs, float(self.batch.reward[0]), terminated, truncated, self._info()

    def world_state(self) -> dict[str, Any]:
        """The world's state as named numpy arrays (copies)."""
        return self.batch.world_state(0)

    def _observation(self):
        self.batch.observe(self._obs)
        return self._obs[0].copy()

    def _perception_observation(self, dt: float):
        """The camera image, or the truth observation with its target fields from one
        tracker frame ``dt`` s after the last."""
        if self.obs_mode == "camera":
            return self.perception.image(0)
        self.batch.observe(self._obs)
        return self.perception.fill(0, self._obs[0], dt, self._pobs).copy()

    def _info(self) -> dict[str, Any]:
        info = self.batch.info_arrays()
        out = {k: v[0].item() for k, v in info.items()}
        out["is_success"] = bool(out["is_success"])
        return out


class InterceptVectorEnv(VectorEnv):
    """N Intercept-v0 worlds in one batch (see :class:`InterceptEnv` for the task, spaces
    and arguments); ``density`` and ``uav_start`` may be given per world.

    Auto-resets in ``AutoresetMode.NEXT_STEP`` (the step after a world's episode ends
    resets it: action ignored, reward 0, neither terminated nor truncated). World i
    seeded with s_i runs bit for bit as the single env reset with s_i. ``info`` holds
    (N,) arrays with ``_key`` masks. With ``obs_mode="perception"`` or ``"camera"`` each
    world has its own camera, detector and tracker (one frame per world per step); a
    world outside a masked reset's ``reset_mask`` repeats its last perception observation.
    """

    metadata = {"render_modes": [], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        *,
        obs_mode: str = "truth",
        camera_size: tuple[int, int] | None = None,
        perception=None,
        degradations: dict[str, int] | None = None,
        **kwargs: Any,
    ) -> None:
        unknown = {k: v for k, v in kwargs.items() if k not in _KWARGS}
        check_unknown_kwargs("InterceptVectorEnv", unknown, ["num_envs", "render_mode"]
                             + _KWARGS + _PERCEPTION_KWARGS)  # fmt: skip
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None:
            raise ValueError(f"Intercept-v0 has no render modes, got {render_mode!r}")
        check_obs_mode(obs_mode, "flat", camera_size, perception, degradations)
        self.num_envs = int(num_envs)
        self.render_mode = None
        self.obs_mode = obs_mode
        self.batch = InterceptBatch(self.num_envs, **kwargs)
        self.params = self.batch.params
        self.layout = self.batch.layout
        self.uav = self.batch.uav
        self.dt = self.batch.dt
        self.single_action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.perception: InterceptPerceptionView | None = None
        if obs_mode != "truth":
            self.perception = InterceptPerceptionView(self.batch, obs_mode, camera_size,
                                                      perception, degradations)  # fmt: skip
            if obs_mode == "perception":
                self.layout = self.perception.layout
                self._pobs = np.zeros((self.num_envs, self.layout.size), np.float32)
        if obs_mode == "camera":
            self.single_observation_space = self.perception.space()
        else:
            self.single_observation_space = self.layout.box()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._obs = np.zeros((self.num_envs, self.batch.layout.size), np.float32)
        self._autoreset = np.zeros(self.num_envs, np.bool_)
        self._started = False

    def reset(self, *, seed=None, options: dict[str, Any] | None = None):
        super().reset(seed=seed if isinstance(seed, (int, type(None))) else None)
        mask = np.ones(self.num_envs, np.bool_)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], np.bool_)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        if seed is not None or not self._started:
            for i, s in enumerate(resolve_seeds(seed, self.num_envs)):
                if mask[i]:
                    self.batch.seed(i, s)
        self.batch.reset(mask)
        self._autoreset[mask] = False
        self._started = True
        if self.perception is not None:
            self.perception.reset(mask)
            # worlds outside the mask keep their last camera frame (no time has passed)
            return self._perception_observation(np.where(mask, 0.0, np.nan)), self._infos()
        return self._observation(), self._infos()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        self.batch.set_actions(actions, (self.num_envs, 3))
        resetting = self._autoreset.copy()
        self.batch.step(~resetting)
        rewards = self.batch.reward.copy()
        if resetting.any():
            self.batch.reset(resetting)
            rewards[resetting] = 0.0
            if self.perception is not None:
                self.perception.reset(resetting)
        out = self.batch.state.outcome
        terminated = (
            (out == Outcome.RENDEZVOUS) | (out == Outcome.CRASH) | (out == Outcome.OBSTACLE)
        )
        truncated = out == Outcome.TIMEOUT
        self._autoreset = terminated | truncated
        if self.perception is not None:
            obs = self._perception_observation(np.where(resetting, 0.0, self.batch.dt))
            return obs, rewards, terminated, truncated, self._infos()
        return self._observation(), rewards, terminated, truncated, self._infos()

    def world_state(self, index: int = 0) -> dict[str, Any]:
        """World ``index``'s state (see :meth:`InterceptEnv.world_state`)."""
        return self.batch.world_state(index)

    def _observation(self):
        self.batch.observe(self._obs)
        return self._obs.copy()

    def _perception_observation(self, dt: np.ndarray) -> np.ndarray:
        """The camera images, or the truth observations with their target fields from one
        tracker frame per world; ``dt`` (N,) s since each world's last frame (NaN: no new
        frame, the world's last perception observation is repeated)."""
        if self.obs_mode == "camera":
            return np.stack([self.perception.image(i) for i in range(self.num_envs)])
        self.batch.observe(self._obs)
        for i in range(self.num_envs):
            if not np.isnan(dt[i]):
                self.perception.fill(i, self._obs[i], float(dt[i]), self._pobs[i])
        return self._pobs.copy()

    def _infos(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        mask = np.ones(self.num_envs, np.bool_)
        for k, v in self.batch.info_arrays().items():
            out[k] = v
            out["_" + k] = mask
        return out
