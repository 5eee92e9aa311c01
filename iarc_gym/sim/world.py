"""The batched Mission 7 world: B worlds of 10 targets, 4 obstacles and K UAVs, one core
for the robots alone (K = 0), Mission 7a (K = 1) and 7b (K = 2).

:class:`World` owns a :class:`~iarc_gym.sim.state.WorldState` and advances every world
by ``dt`` in one compiled call. The UAVs' motion is not simulated here: a vehicle model
(:mod:`iarc_gym.vehicle`) moves ``uav_pos`` and ``uav_vel`` first, then
:meth:`World.step` runs, per world, in this order (thesis figure 4.2):

1. targets through their state machine (:mod:`.targets`) and obstacles along their
   circle (:mod:`.obstacles`);
2. UAV faults, judged on the positions before any push-apart (:mod:`.referee`);
3. contacts: push apart, bumpers, top touches (:mod:`.contacts`);
4. referee: the clock, exits and score, the end of the run (:mod:`.referee`);
5. the surface below each UAV for the vehicle's next step.

A world whose run has ended is left unchanged until it is reset.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from ..rules import MissionRules, get_rules
from .contacts import bumpers, separate, top_touches
from .obstacles import advance_obstacle
from .referee import exits, uav_faults, uav_floor
from .state import WorldState
from .targets import EVENT_EPS, FORWARD, advance_target, set_heading

__all__ = ["World", "PARALLEL_THRESHOLD"]

PARALLEL_THRESHOLD = 16
"""Batches of at least this many worlds are stepped with a thread per core."""


# The world arrays a step reads and writes, in the order the kernels unpack them.
STEP_FIELDS = (
    "time", "rng_key", "target_pos", "target_heading", "target_dir", "target_mode",
    "target_maneuver_left", "target_turn_rate", "target_noise_elapsed",
    "target_reverse_elapsed", "target_noise_count", "target_in_play", "target_exit_edge",
    "target_exit_time", "obstacle_pos", "obstacle_heading", "obstacle_stopped",
    "pole_height", "uav_pos", "uav_vel", "uav_floor", "uav_touch_latch",
    "uav_obstacle_latch", "uav_ceiling_latch", "uav_uav_latch", "uav_outside_time",
    "uav_faults", "uav_fault_flags", "uav_touches", "edge_exits", "herded", "lost", "score",
    "terminated", "truncated",
)  # fmt: skip


def _step_batch(dt, uav_radius, params, st):
    """Advance every world of the packed state ``st`` (STEP_FIELDS) whose run has not
    ended by dt seconds (the order of the module docstring)."""
    (time, rng_key, tpos, theading, tdir, tmode, tleft, trate, tnoise, trev, tcount, in_play,
     exit_edge, exit_time, opos, oheading, ostopped, pole, upos, uvel, floor, touch_latch,
     obstacle_latch, ceiling_latch, uav_latch, outside_time, faults, flags, touches,
     edge_exits, herded, lost, score, terminated, truncated) = st  # fmt: skip
    n = tpos.shape[1]
    for b in prange(time.shape[0]):
        if terminated[b] or truncated[b]:
            continue
        p = params[0]
        key = rng_key[b]
        for j in range(n):
            if in_play[b, j]:
                advance_target(b, j, tpos, theading, tdir, tmode, tleft, trate, tnoise, trev,
                               tcount, key, dt, p)  # fmt: skip
        for o in range(opos.shape[1]):
            advance_obstacle(b, o, opos, oheading, ostopped, dt, p)
        uav_faults(b, upos, opos, pole, obstacle_latch, ceiling_latch, uav_latch,
                   outside_time, faults, flags, uav_radius, dt, p)  # fmt: skip
        separate(b, tpos, in_play, opos, upos, uav_radius, p)
        bumpers(b, tpos, theading, tdir, tmode, tleft, trate, in_play, opos, oheading, ostopped,
                upos, uav_radius, p)  # fmt: skip
        top_touches(b, tpos, theading, tdir, tmode, tleft, trate, in_play, upos, touch_latch,
                    touches, uav_radius, p)  # fmt: skip
        time[b] += dt
        exits(b, tpos, in_play, exit_edge, exit_time, edge_exits, herded, lost, score,
              time[b], p)  # fmt: skip
        any_in_play = False
        for j in range(n):
            if in_play[b, j]:
                any_in_play = True
                break
        fault_end = False
        for k in range(upos.shape[1]):
            if faults[b, k] >= p.max_faults:
                fault_end = True
        terminated[b] = fault_end or not any_in_play
        truncated[b] = (not terminated[b]) and time[b] >= p.time_limit - EVENT_EPS
        uav_floor(b, upos, tpos, in_play, floor, uav_radius, p)


_step_serial, _step_parallel = serial_and_parallel(_step_batch)


@njit(cache=True)
def _reset_worlds(mask, raw, uav_radius, p, st):
    """Put the worlds in ``mask`` at the start of a run (mission7.md, "Arena and mission")."""
    (time, rng_key, tpos, theading, tdir, tmode, tleft, trate, tnoise, trev, tcount, in_play,
     exit_edge, exit_time, opos, oheading, ostopped, pole, upos, uvel, floor, touch_latch,
     obstacle_latch, ceiling_latch, uav_latch, outside_time, faults, flags, touches,
     edge_exits, herded, lost, score, terminated, truncated) = st  # fmt: skip
    n = tpos.shape[1]
    m = opos.shape[1]
    k_uavs = upos.shape[1]
    for b in range(time.shape[0]):
        if not mask[b]:
            continue
        time[b] = 0.0
        rng_key[b] = raw[b, 0]
        for j in range(n):
            a = 2.0 * math.pi * j / n
            tpos[b, j, 0] = p.target_start_radius * math.cos(a)
            tpos[b, j, 1] = p.target_start_radius * math.sin(a)
            set_heading(b, j, theading, tdir, a)
            tmode[b, j] = FORWARD
            tleft[b, j] = 0.0
            trate[b, j] = 0.0
            tnoise[b, j] = 0.0
            trev[b, j] = 0.0
            tcount[b, j] = 0
            in_play[b, j] = True
            exit_edge[b, j] = -1
            exit_time[b, j] = np.nan
        for o in range(m):
            a = 2.0 * math.pi * o / m
            opos[b, o, 0] = p.obstacle_circle_radius * math.cos(a)
            opos[b, o, 1] = p.obstacle_circle_radius * math.sin(a)
            oheading[b, o] = (a - 0.5 * math.pi + math.pi) % (2.0 * math.pi) - math.pi
            ostopped[b, o] = False
            u = np.float64(raw[b, 1 + o] >> np.uint64(11)) * (1.0 / 9007199254740992.0)
            pole[b, o] = p.pole_height_min + (p.pole_height_max - p.pole_height_min) * u
        for k in range(k_uavs):
            sign = -1.0 if k % 2 == 0 else 1.0
            upos[b, k, 0] = 0.0
            upos[b, k, 1] = sign * (p.half_size - p.uav_start_inset)
            upos[b, k, 2] = 0.0
            for c in range(3):
                uvel[b, k, c] = 0.0
            for j in range(n):
                touch_latch[b, k, j] = False
            for o in range(m):
                obstacle_latch[b, k, o] = False
            ceiling_latch[b, k] = False
            uav_latch[b, k] = False
            outside_time[b, k] = 0.0
            faults[b, k] = 0
            flags[b, k] = 0
            touches[b, k] = 0
        for e in range(edge_exits.shape[1]):
            edge_exits[b, e] = 0
        for s in range(score.shape[1]):
            herded[b, s] = 0
            lost[b, s] = 0
            score[b, s] = 0.0
        terminated[b] = False
        truncated[b] = False
        uav_floor(b, upos, tpos, in_play, floor, uav_radius, p)


class World:
    """B Mission 7 worlds with K UAVs, stepped together by compiled kernels.

    Args:
        n_worlds: B, the number of worlds.
        n_uavs: K, the number of UAVs per world (0, 1 or 2).
        rules: a preset name or a :class:`~iarc_gym.rules.MissionRules`.
        uav_radius: radius of the UAV's body for contacts, m (set by the vehicle model).
        extra_size: width of ``state.uav_extra`` (the vehicle model's own state).
    """

    def __init__(
        self,
        n_worlds: int,
        n_uavs: int = 1,
        rules: str | MissionRules | None = None,
        uav_radius: float = 0.3,
        extra_size: int = 0,
    ) -> None:
        if isinstance(n_worlds, bool) or not isinstance(n_worlds, (int, np.integer)):
            raise TypeError(f"n_worlds must be an int, got {type(n_worlds).__name__}")
        if n_worlds < 1:
            raise ValueError(f"n_worlds must be >= 1, got {n_worlds}")
        if n_uavs not in (0, 1, 2):
            raise ValueError(f"n_uavs must be 0, 1 or 2, got {n_uavs}")
        if not (uav_radius > 0 and math.isfinite(uav_radius)):
            raise ValueError(f"uav_radius must be a positive finite number, got {uav_radius}")
        self.rules = get_rules(rules)
        self.params = self.rules.kernel_params()
        self.uav_radius = float(uav_radius)
        self.state = WorldState.allocate(
            int(n_worlds), self.rules.n_targets, self.rules.n_obstacles, n_uavs, extra_size
        )
        self._packed: tuple | None = None

    @property
    def n_worlds(self) -> int:
        return self.state.n_worlds

    @property
    def n_uavs(self) -> int:
        return self.state.n_uavs

    @property
    def packed(self) -> tuple:
        """The state arrays in :data:`STEP_FIELDS` order (what the kernels take)."""
        if self._packed is None:
            self._packed = tuple(getattr(self.state, name) for name in STEP_FIELDS)
        return self._packed

    def draw_reset(self, rng: np.random.Generator) -> np.ndarray:
        """The random bits a reset of one world needs, drawn from ``rng`` in one call:
        (1 + M,) uint64, the key of the world's counter-based stream, then one word per
        obstacle for its pole height (uniform in the rules' range)."""
        return rng.bit_generator.random_raw(1 + self.rules.n_obstacles)

    def reset(
        self,
        mask: np.ndarray | None = None,
        rngs: list[np.random.Generator] | None = None,
        raw: np.ndarray | None = None,
    ) -> None:
        """Reset the worlds where ``mask`` is true (all when ``None``) to the start of a run.

        The randomness comes from ``rngs[b]`` for each reset world b (see
        :meth:`draw_reset`), or directly from ``raw`` (B, 1 + M) uint64.
        """
        b_all = self.n_worlds
        mask = np.ones(b_all, np.bool_) if mask is None else np.asarray(mask, np.bool_)
        if mask.shape != (b_all,):
            raise ValueError(f"mask must have shape ({b_all},), got {mask.shape}")
        if raw is None:
            if rngs is None:
                raise ValueError("reset needs either rngs or raw")
            raw = np.zeros((b_all, 1 + self.rules.n_obstacles), np.uint64)
            for b in np.flatnonzero(mask):
                raw[b] = rngs[b].bit_generator.random_raw(1 + self.rules.n_obstacles)
        raw = np.asarray(raw, np.uint64)
        if raw.shape != (b_all, 1 + self.rules.n_obstacles):
            raise ValueError(f"raw must have shape ({b_all}, {1 + self.rules.n_obstacles})")
        _reset_worlds(mask, raw, self.uav_radius, self.params[0], self.packed)

    def step(self, dt: float) -> None:
        """Advance every world whose run has not ended by ``dt`` seconds.

        Call after the vehicle model has moved the UAVs for the same ``dt``.
        """
        kernel = _step_parallel if self.n_worlds >= PARALLEL_THRESHOLD else _step_serial
        kernel(float(dt), self.uav_radius, self.params, self.packed)

    def place_target(self, b: int, j: int, x: float, y: float, heading: float) -> None:
        """Put target j of world b at (x, y) m with ``heading`` rad (for scenarios and
        tests; keeps ``target_dir`` consistent with the heading)."""
        self.state.target_pos[b, j] = (x, y)
        h = (float(heading) + math.pi) % (2.0 * math.pi) - math.pi
        self.state.target_heading[b, j] = h
        self.state.target_dir[b, j] = (math.cos(h), math.sin(h))

    @property
    def done(self) -> np.ndarray:
        """(B,) bool: the run of each world has ended (terminated or truncated)."""
        return self.state.terminated | self.state.truncated
