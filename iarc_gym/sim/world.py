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

A UAV that reached ``max_faults`` in an earlier step of a run that goes on (7b with
``fault_ends_match`` false: docs/rules.md, "UAV faults") has left the world: steps 2 to 4
pass it by (no fault, push, bumper, touch; its side scores nothing more), as the
:func:`~iarc_gym.sim.referee.left_mask` of the step's start says.

A world whose run has ended is left unchanged until it is reset.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from ..rules import MissionRules, get_rules
from .contacts import bumpers, separate, top_touches
from .obstacles import advance_obstacle
from .referee import exits, left_mask
from .referee import uav_faults as judge_uav_faults
from .referee import uav_floor as surface_below
from .state import WorldState
from .targets import EVENT_EPS, FORWARD, advance_target, set_heading

__all__ = ["World", "PARALLEL_THRESHOLD"]

PARALLEL_THRESHOLD = 64
"""Batches of at least this many worlds are stepped with a thread per core. Below it the
threads' start costs more than they share: on 2 idle cores a Mission7a-v0 vector step
took 71 / 121 / 214 us serial at 16 / 32 / 64 worlds, and 140 / 148 / 143 us parallel
(``docs/scaling.md``, "Threads on a busy machine")."""


# The world arrays a step reads and writes, in the order the kernels unpack them: every
# WorldState field but the vehicle model's own ``uav_extra``, in declaration order. Each
# kernel unpacks them into locals named exactly as the fields (tests/sim/test_world_step.py
# checks every unpack statement against this tuple).
STEP_FIELDS = tuple(f.name for f in dataclasses.fields(WorldState) if f.name != "uav_extra")


@njit(cache=True, inline="always")
def step_world(b, dt, uav_radius, p, st):
    """Advance world b of the packed state ``st`` (STEP_FIELDS) by dt seconds, in the
    order of the module docstring (the caller skips worlds whose run has ended); ``p``
    is the rules' kernel record (``MissionRules.kernel_params()[0]``)."""
    (time, rng_key, target_pos, target_heading, target_dir, target_mode,
     target_maneuver_left, target_turn_rate, target_noise_elapsed, target_reverse_elapsed,
     target_noise_count, target_in_play, target_exit_edge, target_exit_time, obstacle_pos,
     obstacle_heading, obstacle_stopped, pole_height, uav_pos, uav_vel, uav_floor,
     uav_touch_latch, uav_obstacle_latch, uav_ceiling_latch, uav_uav_latch, uav_outside_time,
     uav_faults, uav_fault_flags, uav_touches, uav_blocks, edge_exits, herded, lost, score,
     terminated, truncated) = st  # fmt: skip
    # short names for the calls below
    tpos, theading, tdir, tmode = target_pos, target_heading, target_dir, target_mode
    tleft, trate = target_maneuver_left, target_turn_rate
    tnoise, trev, tcount = target_noise_elapsed, target_reverse_elapsed, target_noise_count
    in_play, opos, upos = target_in_play, obstacle_pos, uav_pos
    n = tpos.shape[1]
    key = rng_key[b]
    for j in range(n):
        if in_play[b, j]:
            advance_target(
                b, j, tpos, theading, tdir, tmode, tleft, trate, tnoise, trev, tcount, key, dt, p
            )
    for o in range(opos.shape[1]):
        advance_obstacle(b, o, opos, obstacle_heading, obstacle_stopped, dt, p)
    gone = left_mask(b, uav_faults, p)
    judge_uav_faults(
        b,
        upos,
        opos,
        pole_height,
        uav_obstacle_latch,
        uav_ceiling_latch,
        uav_uav_latch,
        uav_outside_time,
        uav_faults,
        uav_fault_flags,
        uav_radius,
        dt,
        gone,
        p,
    )
    separate(b, tpos, in_play, opos, upos, uav_radius, gone, p)
    bumpers(
        b,
        tpos,
        theading,
        tdir,
        tmode,
        tleft,
        trate,
        in_play,
        opos,
        obstacle_heading,
        obstacle_stopped,
        upos,
        uav_blocks,
        uav_radius,
        gone,
        p,
    )
    top_touches(
        b,
        tpos,
        theading,
        tdir,
        tmode,
        tleft,
        trate,
        in_play,
        upos,
        uav_touch_latch,
        uav_touches,
        uav_radius,
        gone,
        p,
    )
    time[b] += dt
    exits(
        b,
        tpos,
        in_play,
        target_exit_edge,
        target_exit_time,
        edge_exits,
        herded,
        lost,
        score,
        time[b],
        gone,
        p,
    )
    any_in_play = False
    for j in range(n):
        if in_play[b, j]:
            any_in_play = True
            break
    k_uavs = upos.shape[1]
    out = 0
    for k in range(k_uavs):
        if uav_faults[b, k] >= p.max_faults:
            out += 1
    if p.fault_ends_match != 0.0:
        fault_end = out > 0
    else:
        fault_end = k_uavs > 0 and out == k_uavs
    terminated[b] = fault_end or not any_in_play
    truncated[b] = (not terminated[b]) and time[b] >= p.time_limit - EVENT_EPS
    surface_below(b, upos, tpos, in_play, uav_floor, uav_radius, p)


def _step_batch(dt, uav_radius, params, active, st):
    """Advance by dt seconds every world b of the packed state ``st`` (STEP_FIELDS) with
    ``active[b]`` set whose run has not ended (:func:`step_world`)."""
    (time, rng_key, target_pos, target_heading, target_dir, target_mode,
     target_maneuver_left, target_turn_rate, target_noise_elapsed, target_reverse_elapsed,
     target_noise_count, target_in_play, target_exit_edge, target_exit_time, obstacle_pos,
     obstacle_heading, obstacle_stopped, pole_height, uav_pos, uav_vel, uav_floor,
     uav_touch_latch, uav_obstacle_latch, uav_ceiling_latch, uav_uav_latch, uav_outside_time,
     uav_faults, uav_fault_flags, uav_touches, uav_blocks, edge_exits, herded, lost, score,
     terminated, truncated) = st  # fmt: skip
    for b in prange(time.shape[0]):
        if active[b] and not terminated[b] and not truncated[b]:
            step_world(b, dt, uav_radius, params[0], st)


_step_serial, _step_parallel = serial_and_parallel(_step_batch)


@njit(cache=True)
def _reset_worlds(mask, raw, uav_radius, p, st):
    """Put the worlds in ``mask`` at the start of a run (docs/rules.md, "Arena and mission")."""
    (time, rng_key, target_pos, target_heading, target_dir, target_mode,
     target_maneuver_left, target_turn_rate, target_noise_elapsed, target_reverse_elapsed,
     target_noise_count, target_in_play, target_exit_edge, target_exit_time, obstacle_pos,
     obstacle_heading, obstacle_stopped, pole_height, uav_pos, uav_vel, uav_floor,
     uav_touch_latch, uav_obstacle_latch, uav_ceiling_latch, uav_uav_latch, uav_outside_time,
     uav_faults, uav_fault_flags, uav_touches, uav_blocks, edge_exits, herded, lost, score,
     terminated, truncated) = st  # fmt: skip
    n = target_pos.shape[1]
    m = obstacle_pos.shape[1]
    k_uavs = uav_pos.shape[1]
    for b in range(time.shape[0]):
        if not mask[b]:
            continue
        time[b] = 0.0
        rng_key[b] = raw[b, 0]
        for j in range(n):
            a = 2.0 * math.pi * j / n
            target_pos[b, j, 0] = p.target_start_radius * math.cos(a)
            target_pos[b, j, 1] = p.target_start_radius * math.sin(a)
            set_heading(b, j, target_heading, target_dir, a)
            target_mode[b, j] = FORWARD
            target_maneuver_left[b, j] = 0.0
            target_turn_rate[b, j] = 0.0
            target_noise_elapsed[b, j] = 0.0
            target_reverse_elapsed[b, j] = 0.0
            target_noise_count[b, j] = 0
            target_in_play[b, j] = True
            target_exit_edge[b, j] = -1
            target_exit_time[b, j] = np.nan
        for o in range(m):
            a = 2.0 * math.pi * o / m
            obstacle_pos[b, o, 0] = p.obstacle_circle_radius * math.cos(a)
            obstacle_pos[b, o, 1] = p.obstacle_circle_radius * math.sin(a)
            obstacle_heading[b, o] = (a - 0.5 * math.pi + math.pi) % (2.0 * math.pi) - math.pi
            obstacle_stopped[b, o] = False
            u = np.float64(raw[b, 1 + o] >> np.uint64(11)) * (1.0 / 9007199254740992.0)
            pole_height[b, o] = p.pole_height_min + (p.pole_height_max - p.pole_height_min) * u
        for k in range(k_uavs):
            sign = -1.0 if k % 2 == 0 else 1.0
            uav_pos[b, k, 0] = 0.0
            uav_pos[b, k, 1] = sign * (p.half_size - p.uav_start_inset)
            uav_pos[b, k, 2] = 0.0
            for c in range(3):
                uav_vel[b, k, c] = 0.0
            for j in range(n):
                uav_touch_latch[b, k, j] = False
            for o in range(m):
                uav_obstacle_latch[b, k, o] = False
            uav_ceiling_latch[b, k] = False
            uav_uav_latch[b, k] = False
            uav_outside_time[b, k] = 0.0
            uav_faults[b, k] = 0
            uav_fault_flags[b, k] = 0
            uav_touches[b, k] = 0
            uav_blocks[b, k] = 0
        for e in range(edge_exits.shape[1]):
            edge_exits[b, e] = 0
        for s in range(score.shape[1]):
            herded[b, s] = 0
            lost[b, s] = 0
            score[b, s] = 0.0
        terminated[b] = False
        truncated[b] = False
        surface_below(b, uav_pos, target_pos, target_in_play, uav_floor, uav_radius, p)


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
            int(n_worlds),
            self.rules.n_targets,
            self.rules.n_obstacles,
            n_uavs,
            extra_size=extra_size,
        )
        self._packed: tuple | None = None
        self._all: np.ndarray | None = None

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

    def step(self, dt: float, active: np.ndarray | None = None) -> None:
        """Advance by ``dt`` seconds every world whose run has not ended and, when
        ``active`` ((B,) bool) is given, whose ``active`` entry is true; the other worlds
        are left exactly as they are.

        Call after the vehicle model has moved the UAVs for the same ``dt``. Raises
        ``ValueError`` if ``active`` is not a (B,) bool array.
        """
        n = self.state.time.shape[0]
        if active is None:
            if self._all is None:
                self._all = np.ones(n, np.bool_)
            active = self._all
        else:
            active = np.asarray(active)
            if active.dtype != np.bool_ or active.shape != (n,):
                raise ValueError(
                    f"active must be a ({n},) bool array, got shape "
                    f"{active.shape} dtype {active.dtype}"
                )
        kernel = _step_parallel if n >= PARALLEL_THRESHOLD else _step_serial
        kernel(float(dt), self.uav_radius, self.params, active, self.packed)

    def place_target(self, b: int, j: int, x: float, y: float, *, heading: float) -> None:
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
