"""The batched Intercept world: a UAV meets a moving ground target among cylinders.

The thesis' chapter 4 and 6 experiment as a simulation core. B worlds, each with one
target (a cylinder of ``target_radius`` whose top plate is ``target_height`` above the
floor), up to M stationary obstacles (vertical cylinders taller than any flight
altitude) and one UAV stepped by a :class:`~iarc_gym.vehicle.UAVModel`. Frame: x east,
y north, z up, m.

Target motion (:class:`TargetMotion`):

- ``CONSTANT``: p' = p + v dt.
- ``RANDOM``: the chapter 4 second-order model: each step an acceleration a is drawn
  uniformly in [-target_accel_max, target_accel_max] per horizontal axis (a counter-based
  stream keyed per world), p' = p + v dt + a dt^2 / 2, v' = v + a dt, and |v'| is
  shortened to the world's target speed.
- ``EVASIVE``: moves at the target speed straight away from the UAV (horizontally).

A target that leaves the world's field rectangle is reflected back in (its velocity
component across the edge flips). Targets drive through obstacles (they are not part of
the test).

Contacts (chapter 4, "Collision Detection"): the UAV touches an obstacle when the
horizontal distance of their centres is below the sum of radii; it touches the target
when that holds for the target and its underside is at most ``contact_height`` above
the top plate. A target contact with a relative speed |v_uav - v_target| below
``rendezvous_speed`` is a rendezvous (success), at or above it a crash.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from .rng import uniform01

__all__ = [
    "FAILURE_SCENARIOS",
    "LAYOUTS",
    "Scenario",
    "scenario",
    "InterceptParams",
    "InterceptState",
    "Outcome",
    "TargetMotion",
    "advance",
]


class TargetMotion(enum.IntEnum):
    """How a world's target moves (module docstring)."""

    CONSTANT = 0
    RANDOM = 1
    EVASIVE = 2


class Outcome(enum.IntEnum):
    """How a world's run has ended so far."""

    RUNNING = 0
    RENDEZVOUS = 1
    """Target contact with relative speed below ``rendezvous_speed`` (success)."""
    CRASH = 2
    """Target contact at a relative speed at or above ``rendezvous_speed``."""
    OBSTACLE = 3
    """The UAV touched an obstacle."""
    TIMEOUT = 4
    """``time_limit`` reached without contact (truncation)."""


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


@dataclass(frozen=True)
class InterceptParams:
    """Constants of the Intercept world (SI units).

    Attributes:
        target_radius: radius of the target cylinder, m (an iRobot Create: 0.17 m).
        target_height: height of its top plate above the floor, m.
        contact_height: the UAV's underside touches the target while at most this far
            above the top plate, m.
        rendezvous_speed: relative speed below which a target contact is a rendezvous,
            m/s; at or above it the contact is a crash.
        target_accel_max: bound of each horizontal component of the random target's
            acceleration, m/s^2 (chapter 4 model).
        time_limit: simulated time after which a run is truncated, s.

    The observation and the reward are the env's
    (:class:`~iarc_gym.envs.intercept.InterceptTaskParams`).
    """

    target_radius: float = 0.17
    target_height: float = 0.1
    contact_height: float = 0.1
    rendezvous_speed: float = 1.0
    target_accel_max: float = 0.5
    time_limit: float = 300.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"InterceptParams.{f.name} must be a finite number, got {v!r}")
            if v <= 0:
                raise ValueError(f"InterceptParams.{f.name} must be > 0, got {v!r}")


class InterceptState:
    """The state of B Intercept worlds, one array per field (leading batch axis).

    Attributes:
        uav_pos: (B, 1, 3) m, world; z is the UAV's underside.
        uav_vel: (B, 1, 3) m/s, world.
        uav_extra: (B, 1, E) the UAV model's own state.
        uav_floor: (B, 1) m, the floor under the UAV (0).
        target_pos: (B, 3) m, centre of the target's top plate.
        target_vel: (B, 3) m/s.
        target_acc: (B, 3) m/s^2, the last step's acceleration.
        target_motion: (B,) :class:`TargetMotion`.
        target_speed: (B,) m/s, the constant, bounding or fleeing speed.
        target_key: (B,) uint64 key of the target's random stream.
        field_lo, field_hi: (B, 2) m, the target's field rectangle.
        obstacle_pos: (B, M, 2) m; obstacle_radius (B, M) m; n_obstacles (B,).
        time: (B,) s. steps: (B,) step count (the random stream's counter).
        outcome: (B,) :class:`Outcome`.
        path_length: (B,) m flown. min_clearance: (B,) m, the smallest horizontal gap
            between the UAV's and any obstacle's surface (inf without obstacles).
        contact_speed: (B,) m/s, relative speed at the target contact (0 before).
    """

    def __init__(self, n_worlds: int, n_obstacles: int, extra_size: int) -> None:
        b, m = int(n_worlds), int(n_obstacles)
        self.uav_pos = np.zeros((b, 1, 3))
        self.uav_vel = np.zeros((b, 1, 3))
        self.uav_extra = np.zeros((b, 1, extra_size))
        self.uav_floor = np.zeros((b, 1))
        self.target_pos = np.zeros((b, 3))
        self.target_vel = np.zeros((b, 3))
        self.target_acc = np.zeros((b, 3))
        self.target_motion = np.zeros(b, np.int64)
        self.target_speed = np.zeros(b)
        self.target_key = np.zeros(b, np.uint64)
        self.field_lo = np.zeros((b, 2))
        self.field_hi = np.zeros((b, 2))
        self.obstacle_pos = np.zeros((b, m, 2))
        self.obstacle_radius = np.zeros((b, m))
        self.n_obstacles = np.zeros(b, np.int64)
        self.time = np.zeros(b)
        self.steps = np.zeros(b, np.int64)
        self.outcome = np.zeros(b, np.int64)
        self.path_length = np.zeros(b)
        self.min_clearance = np.full(b, np.inf)
        self.contact_speed = np.zeros(b)

    @property
    def n_worlds(self) -> int:
        return self.time.shape[0]

    def world(self, b: int) -> dict[str, np.ndarray]:
        """Copies of world ``b``'s fields (no batch axis), obstacles cut to its count."""
        n = int(self.n_obstacles[b])
        d = {k: np.array(v[b]) for k, v in vars(self).items()}
        d["obstacle_pos"] = d["obstacle_pos"][:n]
        d["obstacle_radius"] = d["obstacle_radius"][:n]
        return d


@njit(cache=True, inline="always")
def _clearance(b, x, y, opos, orad, nobs, uav_radius):
    best = np.inf
    for j in range(nobs[b]):
        dx = x - opos[b, j, 0]
        dy = y - opos[b, j, 1]
        c = math.sqrt(dx * dx + dy * dy) - orad[b, j] - uav_radius
        if c < best:
            best = c
    return best


def _advance_batch(
    active,
    dt,
    prev,
    upos,
    uvel,
    tpos,
    tvel,
    tacc,
    tmotion,
    tspeed,
    tkey,
    lo,
    hi,
    opos,
    orad,
    nobs,
    time,
    steps,
    outcome,
    path,
    minclr,
    cspeed,
    uav_radius,
    t_radius,
    contact_height,
    rendezvous_speed,
    accel_max,
    time_limit,
):
    """Advance the targets of the worlds in ``active`` by dt, then referee them (module
    docstring). The UAV has already been stepped; ``prev`` (B, 3) is its position before."""
    for b in prange(time.shape[0]):
        if not active[b] or outcome[b] != 0:
            continue
        # ---- target
        m = tmotion[b]
        ax = 0.0
        ay = 0.0
        if m == 1:
            ax = accel_max * (2.0 * uniform01(tkey[b], 0, steps[b]) - 1.0)
            ay = accel_max * (2.0 * uniform01(tkey[b], 1, steps[b]) - 1.0)
            tpos[b, 0] += tvel[b, 0] * dt + 0.5 * ax * dt * dt
            tpos[b, 1] += tvel[b, 1] * dt + 0.5 * ay * dt * dt
            vx = tvel[b, 0] + ax * dt
            vy = tvel[b, 1] + ay * dt
            n = math.sqrt(vx * vx + vy * vy)
            if n > tspeed[b]:
                vx *= tspeed[b] / n
                vy *= tspeed[b] / n
            tvel[b, 0] = vx
            tvel[b, 1] = vy
        else:
            if m == 2:
                dx = tpos[b, 0] - upos[b, 0, 0]
                dy = tpos[b, 1] - upos[b, 0, 1]
                n = math.sqrt(dx * dx + dy * dy)
                if n > 0.0:
                    tvel[b, 0] = tspeed[b] * dx / n
                    tvel[b, 1] = tspeed[b] * dy / n
            tpos[b, 0] += tvel[b, 0] * dt
            tpos[b, 1] += tvel[b, 1] * dt
        tacc[b, 0] = ax
        tacc[b, 1] = ay
        for q in range(2):
            if tpos[b, q] < lo[b, q]:
                tpos[b, q] = 2.0 * lo[b, q] - tpos[b, q]
                tvel[b, q] = abs(tvel[b, q])
            elif tpos[b, q] > hi[b, q]:
                tpos[b, q] = 2.0 * hi[b, q] - tpos[b, q]
                tvel[b, q] = -abs(tvel[b, q])
        steps[b] += 1
        time[b] += dt
        # ---- UAV bookkeeping
        x = upos[b, 0, 0]
        y = upos[b, 0, 1]
        z = upos[b, 0, 2]
        dx = x - prev[b, 0]
        dy = y - prev[b, 1]
        dz = z - prev[b, 2]
        path[b] += math.sqrt(dx * dx + dy * dy + dz * dz)
        clr = _clearance(b, x, y, opos, orad, nobs, uav_radius)
        if clr < minclr[b]:
            minclr[b] = clr
        # ---- referee
        hx = x - tpos[b, 0]
        hy = y - tpos[b, 1]
        if (
            math.sqrt(hx * hx + hy * hy) < uav_radius + t_radius
            and z - tpos[b, 2] <= contact_height
        ):
            rx = uvel[b, 0, 0] - tvel[b, 0]
            ry = uvel[b, 0, 1] - tvel[b, 1]
            rz = uvel[b, 0, 2] - tvel[b, 2]
            rel = math.sqrt(rx * rx + ry * ry + rz * rz)
            cspeed[b] = rel
            outcome[b] = 1 if rel < rendezvous_speed else 2
        elif clr < 0.0:
            outcome[b] = 3
        elif time[b] >= time_limit - 1e-9:
            outcome[b] = 4


_advance_serial, _advance_parallel = serial_and_parallel(_advance_batch)


def advance(
    state: InterceptState, prev_uav: np.ndarray, active, dt, *, p: InterceptParams, uav_radius
):
    """Advance the targets and referee every world in ``active`` (see the module
    docstring); ``prev_uav`` (B, 3) is the UAV's position before its own step."""
    kernel = _advance_parallel if state.n_worlds >= 256 else _advance_serial
    s = state
    kernel(
        active,
        float(dt),
        prev_uav,
        s.uav_pos,
        s.uav_vel,
        s.target_pos,
        s.target_vel,
        s.target_acc,
        s.target_motion,
        s.target_speed,
        s.target_key,
        s.field_lo,
        s.field_hi,
        s.obstacle_pos,
        s.obstacle_radius,
        s.n_obstacles,
        s.time,
        s.steps,
        s.outcome,
        s.path_length,
        s.min_clearance,
        s.contact_speed,
        float(uav_radius),
        p.target_radius,
        p.contact_height,
        p.rendezvous_speed,
        p.target_accel_max,
        p.time_limit,
    )
