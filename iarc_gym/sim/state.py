"""The batched world state: a structure of arrays with a leading batch axis.

Shapes use B worlds, N targets, M obstacles, K UAVs and S = max(K, 1) scoring sides.
Positions are metres in the world frame (ENU, origin at the arena centre), headings
radians counter-clockwise from +x, times seconds.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["TargetMode", "Edge", "Fault", "WorldState", "WORLD_STATE_KEYS"]


class TargetMode(enum.IntEnum):
    """Behaviour of a target ground robot (docs/rules.md, "Target robot")."""

    FORWARD = 0
    """Driving straight at ``target_speed``; the only mode in which the timers are checked."""
    NOISE = 1
    """Driving with offset wheel speeds for ``noise_duration`` (an arc)."""
    REVERSE = 2
    """Spinning clockwise in place by ``reverse_angle`` (timed or bumper reversal)."""
    TOUCH = 3
    """Spinning clockwise in place by ``touch_angle`` after a top touch."""


class Edge(enum.IntEnum):
    """Arena edge a target left through; side 0's green line is NORTH (y = +10)."""

    NONE = -1
    NORTH = 0
    SOUTH = 1
    EAST = 2
    WEST = 3


class Fault(enum.IntFlag):
    """Kinds of UAV fault (docs/rules.md, "UAV faults"), as bits of ``uav_fault_flags``."""

    NONE = 0
    OBSTACLE = 1
    """Contact with an obstacle robot or its pole."""
    CEILING = 2
    """Above the ceiling."""
    OUT_OF_ARENA = 4
    """Outside the arena for longer than allowed."""
    UAV_COLLISION = 8
    """Contact with the other UAV (7b)."""


@dataclass
class WorldState:
    """All state of B Mission 7 worlds; every field is a numpy array (see the comments).

    ``uav_extra`` holds the UAV model's own state (for example the X8's attitude and rotor
    speeds); its width is set by the model.
    """

    time: np.ndarray  # (B,) s since the start of the run
    rng_key: np.ndarray  # (B,) uint64 key of the world's counter-based random stream
    target_pos: np.ndarray  # (B, N, 2) m, world
    target_heading: np.ndarray  # (B, N) rad, CCW from +x, wrapped to [-pi, pi)
    target_dir: np.ndarray  # (B, N, 2) unit vector (cos, sin) of target_heading
    target_mode: np.ndarray  # (B, N) int8, TargetMode
    target_maneuver_left: np.ndarray  # (B, N) s left of the current NOISE/REVERSE/TOUCH
    target_turn_rate: np.ndarray  # (B, N) rad/s of the current manoeuvre (CCW positive)
    target_noise_elapsed: np.ndarray  # (B, N) s since the noise timer last fired
    target_reverse_elapsed: np.ndarray  # (B, N) s since the reversal timer last fired
    target_noise_count: np.ndarray  # (B, N) int64 noise draws so far (stream counter)
    target_in_play: np.ndarray  # (B, N) bool, False once it has left the arena
    target_exit_edge: np.ndarray  # (B, N) int8, Edge it left through (NONE in play)
    target_exit_time: np.ndarray  # (B, N) s at which it left (nan while in play)
    obstacle_pos: np.ndarray  # (B, M, 2) m, world
    obstacle_heading: np.ndarray  # (B, M) rad
    obstacle_stopped: np.ndarray  # (B, M) bool, bumper pressed at the last contact check
    pole_height: np.ndarray  # (B, M) m above the floor
    uav_pos: np.ndarray  # (B, K, 3) m, world; z is the altitude of the UAV's underside
    uav_vel: np.ndarray  # (B, K, 3) m/s, world
    uav_extra: np.ndarray  # (B, K, E) UAV model state (model-defined)
    uav_floor: np.ndarray  # (B, K) m, height of the surface below each UAV
    uav_touch_latch: np.ndarray  # (B, K, N) bool, UAV k's underside is on target j's plate
    uav_obstacle_latch: np.ndarray  # (B, K, M) bool, UAV k is in contact with obstacle o
    uav_ceiling_latch: np.ndarray  # (B, K) bool, above the ceiling
    uav_uav_latch: np.ndarray  # (B, K) bool, in contact with another UAV
    uav_outside_time: np.ndarray  # (B, K) s spent outside the arena in a row
    uav_faults: np.ndarray  # (B, K) int32, faults so far
    uav_fault_flags: np.ndarray  # (B, K) int32, Fault bits seen so far
    uav_touches: np.ndarray  # (B, K) int32, top touches given so far
    uav_blocks: np.ndarray  # (B, K) int32, reversals its body started (a target's bumper)
    edge_exits: np.ndarray  # (B, 4) int32, targets out through each Edge
    herded: np.ndarray  # (B, S) int32, targets out through side s's green line
    lost: np.ndarray  # (B, S) int32, targets out through any other edge
    score: np.ndarray  # (B, S) float64, points of side s
    terminated: np.ndarray  # (B,) bool, the run ended (fault or no target in play)
    truncated: np.ndarray  # (B,) bool, the time limit was reached

    @classmethod
    def allocate(
        cls, n_worlds: int, n_targets: int, n_obstacles: int, n_uavs: int, *, extra_size: int = 0
    ) -> WorldState:
        """Zeroed arrays for ``n_worlds`` worlds (call the world's reset before use)."""
        b, n, m, k = n_worlds, n_targets, n_obstacles, n_uavs
        s = max(k, 1)
        f8, i4, bo = np.float64, np.int32, np.bool_
        return cls(
            time=np.zeros(b, f8),
            rng_key=np.zeros(b, np.uint64),
            target_pos=np.zeros((b, n, 2), f8),
            target_heading=np.zeros((b, n), f8),
            target_dir=np.zeros((b, n, 2), f8),
            target_mode=np.zeros((b, n), np.int8),
            target_maneuver_left=np.zeros((b, n), f8),
            target_turn_rate=np.zeros((b, n), f8),
            target_noise_elapsed=np.zeros((b, n), f8),
            target_reverse_elapsed=np.zeros((b, n), f8),
            target_noise_count=np.zeros((b, n), np.int64),
            target_in_play=np.zeros((b, n), bo),
            target_exit_edge=np.full((b, n), Edge.NONE, np.int8),
            target_exit_time=np.full((b, n), np.nan, f8),
            obstacle_pos=np.zeros((b, m, 2), f8),
            obstacle_heading=np.zeros((b, m), f8),
            obstacle_stopped=np.zeros((b, m), bo),
            pole_height=np.zeros((b, m), f8),
            uav_pos=np.zeros((b, k, 3), f8),
            uav_vel=np.zeros((b, k, 3), f8),
            uav_extra=np.zeros((b, k, extra_size), f8),
            uav_floor=np.zeros((b, k), f8),
            uav_touch_latch=np.zeros((b, k, n), bo),
            uav_obstacle_latch=np.zeros((b, k, m), bo),
            uav_ceiling_latch=np.zeros((b, k), bo),
            uav_uav_latch=np.zeros((b, k), bo),
            uav_outside_time=np.zeros((b, k), f8),
            uav_faults=np.zeros((b, k), i4),
            uav_fault_flags=np.zeros((b, k), i4),
            uav_touches=np.zeros((b, k), i4),
            uav_blocks=np.zeros((b, k), i4),
            edge_exits=np.zeros((b, 4), i4),
            herded=np.zeros((b, s), i4),
            lost=np.zeros((b, s), i4),
            score=np.zeros((b, s), f8),
            terminated=np.zeros(b, bo),
            truncated=np.zeros(b, bo),
        )

    @property
    def n_worlds(self) -> int:
        return self.time.shape[0]

    @property
    def n_uavs(self) -> int:
        return self.uav_pos.shape[1]

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields by name (the arrays themselves, not copies)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def world(self, b: int) -> dict[str, np.ndarray]:
        """Copies of world ``b``'s arrays, without the batch axis."""
        return {name: np.array(a[b]) for name, a in self.arrays().items()}

    def copy(self) -> WorldState:
        """A deep copy."""
        return WorldState(**{name: a.copy() for name, a in self.arrays().items()})


WORLD_STATE_KEYS = tuple(f.name for f in fields(WorldState))
