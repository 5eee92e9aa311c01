"""A fast kinematic UAV: a first-order lag toward the commanded velocity.

dv/dt = (v_cmd - v) / tau, integrated exactly over a step
(v' = v_cmd + (v - v_cmd) exp(-dt / tau)), then the change of velocity is limited to
``max_accel_xy * dt`` horizontally and ``max_accel_z * dt`` vertically, and the position
advances by the trapezoidal rule, p' = p + (v + v') dt / 2. The underside never goes below
the floor the world reports; a UAV on the floor has no downward velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from .base import UAVModel

__all__ = ["KinematicParams", "KinematicUAV"]


@dataclass(frozen=True)
class KinematicParams:
    """Constants of the kinematic UAV (SI units), chosen to stand in for the X8.

    Attributes:
        max_speed_xy: top horizontal speed, m/s; the thesis' tuned X8 reaches about 6 m/s.
        max_speed_z: top climb and descent rate, m/s.
        tau: time constant of the velocity lag, s (the X8 velocity loop's closed-loop
            time constant is of this order).
        max_accel_xy: horizontal acceleration bound, m/s^2: g tan(pi/8) = 4.06 m/s^2, what
            the X8's attitude limit of pi/8 allows at constant altitude.
        max_accel_z: vertical acceleration bound, m/s^2.
        body_radius: radius of the vehicle's cylinder for contacts, m (an X8-class frame
            with 0.35 m motor diagonal and 10 inch propellers spans about 0.6 m).
    """

    max_speed_xy: float = 6.0
    max_speed_z: float = 2.0
    tau: float = 0.4
    max_accel_xy: float = 9.80665 * math.tan(math.pi / 8)
    max_accel_z: float = 4.0
    body_radius: float = 0.3

    def __post_init__(self) -> None:
        for name in (
            "max_speed_xy",
            "max_speed_z",
            "tau",
            "max_accel_xy",
            "max_accel_z",
            "body_radius",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(
                    f"KinematicParams.{name} must be a positive finite number, got {v!r}"
                )


@njit(cache=True, inline="always")
def _step_one(b, k, pos, vel, cmd, floor, dt, decay, dv_xy, dv_z):
    vx = cmd[b, k, 0] + (vel[b, k, 0] - cmd[b, k, 0]) * decay
    vy = cmd[b, k, 1] + (vel[b, k, 1] - cmd[b, k, 1]) * decay
    vz = cmd[b, k, 2] + (vel[b, k, 2] - cmd[b, k, 2]) * decay
    ax = vx - vel[b, k, 0]
    ay = vy - vel[b, k, 1]
    az = vz - vel[b, k, 2]
    n = math.sqrt(ax * ax + ay * ay)
    if n > dv_xy:
        ax *= dv_xy / n
        ay *= dv_xy / n
    if az > dv_z:
        az = dv_z
    elif az < -dv_z:
        az = -dv_z
    vx = vel[b, k, 0] + ax
    vy = vel[b, k, 1] + ay
    vz = vel[b, k, 2] + az
    pos[b, k, 0] += 0.5 * (vel[b, k, 0] + vx) * dt
    pos[b, k, 1] += 0.5 * (vel[b, k, 1] + vy) * dt
    z = pos[b, k, 2] + 0.5 * (vel[b, k, 2] + vz) * dt
    if z <= floor[b, k]:
        z = floor[b, k]
        if vz < 0.0:
            vz = 0.0
    pos[b, k, 2] = z
    vel[b, k, 0] = vx
    vel[b, k, 1] = vy
    vel[b, k, 2] = vz


def _step_batch(pos, vel, cmd, floor, active, dt, decay, dv_xy, dv_z):
    """Advance every UAV of the worlds in ``active`` by dt (module docstring)."""
    for b in prange(pos.shape[0]):
        if active[b]:
            for k in range(pos.shape[1]):
                _step_one(b, k, pos, vel, cmd, floor, dt, decay, dv_xy, dv_z)


_step_serial, _step_parallel = serial_and_parallel(_step_batch)


class KinematicUAV(UAVModel):
    """The kinematic UAV (module docstring) with :class:`KinematicParams`."""

    name = "kinematic"

    def __init__(self, params: KinematicParams | None = None) -> None:
        self.params = params or KinematicParams()

    def step(self, pos, vel, extra, cmd_vel, *, floor, active, dt) -> None:
        p = self.params
        kernel = _step_parallel if pos.shape[0] >= 256 else _step_serial
        kernel(
            pos,
            vel,
            np.asarray(cmd_vel, np.float64),
            floor,
            active,
            float(dt),
            math.exp(-dt / p.tau),
            p.max_accel_xy * dt,
            p.max_accel_z * dt,
        )
