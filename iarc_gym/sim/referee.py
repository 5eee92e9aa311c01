"""The referee of one world (docs/rules.md, "Scoring and exits" and "UAV faults"; thesis
chapter 4, "World Model").

- Exits: a target in play whose centre is more than ``exit_margin`` beyond an edge line
  leaves play through that edge (the edge it is farthest beyond). Side s scores
  ``points_green`` for a target out through its green line (side 0: north, y = +h;
  side 1: south, y = -h) and ``points_other`` for one out through any other edge.
- UAV faults, each counted once when it begins: contact with an obstacle robot or its
  pole (horizontal distance below the sum of radii while the underside is below the
  pole's top, the thesis' norm(r - o) < r.radius + o.radius & r.altitude < o.height);
  above the ``ceiling``; outside the arena for longer than ``outside_time_allowed``;
  two UAVs overlapping horizontally within ``uav_collision_height`` of each other (a
  fault only where ``uav_collision_is_fault``; otherwise just flagged).
- The run ends (terminated) once no target is in play, or on faults: with
  ``fault_ends_match`` once any UAV has ``max_faults`` faults, otherwise once every UAV
  has (a UAV at ``max_faults`` has left the world: from the next step on it is judged for
  no fault and its side scores no exit, :func:`left_mask`); it is truncated at
  ``time_limit``. With one UAV the two readings are the same.
"""

from __future__ import annotations

from numba import njit

from .targets import EVENT_EPS

NORTH = 0
SOUTH = 1
EAST = 2
WEST = 3

OBSTACLE = 1
CEILING = 2
OUT_OF_ARENA = 4
UAV_COLLISION = 8


@njit(cache=True, inline="always")
def _fault(b, k, bit, faults, flags):
    faults[b, k] += 1
    flags[b, k] |= bit


@njit(cache=True, inline="always")
def left_mask(b, faults, p):
    """The UAVs of world b that have left it, as bits (bit k: UAV k has ``max_faults``
    faults; read at the start of a step, so a UAV takes part in the whole step of its
    last fault and leaves after it). Only a run that goes on has any (7b with
    ``fault_ends_match`` false: docs/rules.md, "UAV faults")."""
    gone = 0
    for k in range(faults.shape[1]):
        if faults[b, k] >= p.max_faults:
            gone |= 1 << k
    return gone


@njit(cache=True, inline="always")
def uav_faults(
    b,
    upos,
    opos,
    pole_height,
    obstacle_latch,
    ceiling_latch,
    uav_latch,
    outside_time,
    faults,
    flags,
    uav_radius,
    dt,
    gone,
    p,
):
    """Count the faults of every UAV of world b that has not left it (``gone``, the bits
    of :func:`left_mask`; see the module docstring)."""
    k_uavs = upos.shape[1]
    m = opos.shape[1]
    reach = uav_radius + p.obstacle_radius
    h = p.half_size
    for k in range(k_uavs):
        if (gone >> k) & 1:
            continue
        x, y, z = upos[b, k, 0], upos[b, k, 1], upos[b, k, 2]
        for o in range(m):
            dx = x - opos[b, o, 0]
            dy = y - opos[b, o, 1]
            top = max(pole_height[b, o], p.target_height)
            on = dx * dx + dy * dy < reach * reach and z < top
            if on and not obstacle_latch[b, k, o]:
                _fault(b, k, OBSTACLE, faults, flags)
            obstacle_latch[b, k, o] = on
        above = z > p.ceiling
        if above and not ceiling_latch[b, k]:
            _fault(b, k, CEILING, faults, flags)
        ceiling_latch[b, k] = above
        if abs(x) > h or abs(y) > h:
            was = outside_time[b, k]
            outside_time[b, k] = was + dt
            allowed = p.outside_time_allowed
            if was <= allowed + EVENT_EPS < outside_time[b, k]:
                _fault(b, k, OUT_OF_ARENA, faults, flags)
        else:
            outside_time[b, k] = 0.0
    reach_uu = 2.0 * uav_radius
    for k in range(k_uavs):
        if (gone >> k) & 1:
            continue
        hit = False
        for q in range(k_uavs):
            if q == k or (gone >> q) & 1:
                continue
            dx = upos[b, k, 0] - upos[b, q, 0]
            dy = upos[b, k, 1] - upos[b, q, 1]
            dz = upos[b, k, 2] - upos[b, q, 2]
            if dx * dx + dy * dy < reach_uu * reach_uu and abs(dz) < p.uav_collision_height:
                hit = True
        if hit and not uav_latch[b, k]:
            if p.uav_collision_is_fault != 0.0:
                _fault(b, k, UAV_COLLISION, faults, flags)
            else:
                flags[b, k] |= UAV_COLLISION
        uav_latch[b, k] = hit


@njit(cache=True, inline="always")
def exits(b, tpos, in_play, exit_edge, exit_time, edge_exits, herded, lost, score, t, gone, p):
    """Remove targets of world b that crossed an edge and score them per side; a side
    whose UAV has left (``gone``, :func:`left_mask`) keeps its score, herded and lost
    counts as they were."""
    n = tpos.shape[1]
    sides = score.shape[1]
    lim = p.half_size + p.exit_margin
    for j in range(n):
        if not in_play[b, j]:
            continue
        x, y = tpos[b, j, 0], tpos[b, j, 1]
        ex = abs(x) - lim
        ey = abs(y) - lim
        if ex <= 0.0 and ey <= 0.0:
            continue
        if ey >= ex:
            edge = NORTH if y > 0.0 else SOUTH
        else:
            edge = EAST if x > 0.0 else WEST
        in_play[b, j] = False
        exit_edge[b, j] = edge
        exit_time[b, j] = t
        edge_exits[b, edge] += 1
        for s in range(sides):
            if (gone >> s) & 1:
                continue
            goal = NORTH if s == 0 else SOUTH
            if edge == goal:
                herded[b, s] += 1
                score[b, s] += p.points_green
            else:
                lost[b, s] += 1
                score[b, s] += p.points_other


@njit(cache=True, inline="always")
def uav_floor(b, upos, tpos, in_play, floor, uav_radius, p):
    """Height of the surface below each UAV of world b: a target's top plate while the UAV
    is over it and not below the plate, else the floor (0), m."""
    n = tpos.shape[1]
    reach = p.target_radius + uav_radius
    lo = p.target_height - 1e-6
    for k in range(upos.shape[1]):
        f = 0.0
        if upos[b, k, 2] >= lo:
            for j in range(n):
                if in_play[b, j]:
                    dx = upos[b, k, 0] - tpos[b, j, 0]
                    dy = upos[b, k, 1] - tpos[b, j, 1]
                    if dx * dx + dy * dy < reach * reach:
                        f = p.target_height
                        break
        floor[b, k] = f
