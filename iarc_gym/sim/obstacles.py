"""The obstacle robot (docs/rules.md, "Obstacle robot").

It drives a clockwise circle of radius ``obstacle_circle_radius`` at ``obstacle_speed``
(yaw rate -v / R) and stands still while its front bumper was pressed at the last
contact check (:mod:`iarc_gym.sim.contacts`). The thesis writes the same path as
o(t) = k_rad [cos(v t), sin(v t)] (chapter 4, "iRobot and Obstacle Trajectories"); this
module integrates the arc exactly, so an obstacle that never stops stays on the circle.
"""

from __future__ import annotations

from numba import njit

from .targets import _arc, wrap_angle


@njit(cache=True, inline="always")
def advance_obstacle(b, o, pos, heading, stopped, dt, p):
    """Advance obstacle o of world b by ``dt`` seconds along its clockwise circle."""
    if stopped[b, o]:
        return
    rate = -p.obstacle_speed / p.obstacle_circle_radius
    x, y, h = _arc(pos[b, o, 0], pos[b, o, 1], heading[b, o], p.obstacle_speed, rate, dt)
    pos[b, o, 0] = x
    pos[b, o, 1] = y
    heading[b, o] = wrap_angle(h)
