"""The X8 flight controller (thesis figure 2.3): velocity loop, attitude loop, mixer.

Per substep of the plant, for one UAV:

1. P velocity loop (thesis eq. 2.28): desired world accelerations
   ``a_des = k_p,v (v_ref - v)``, horizontal and vertical gains apart; the vertical one is
   bounded by ``accel_z_max``.
2. Yaw-dependent inversion (eqs. 2.26, 2.27) of the hover linearisation (2.23, 2.24) to
   desired roll and pitch, each limited to ``tilt_max`` (pi/8)::

       phi_des   = (sin(psi) ax - cos(psi) ay) / g
       theta_des = (cos(psi) ax + sin(psi) ay) / g

   The thesis prints a product with g; the inverse of (2.23, 2.24) divides by g, which
   is what is implemented.
3. Collective term (below eq. 2.25): the mean rotor speed that makes the vertical
   component of thrust ``m (g + a_z)``, ``w_c = sqrt(m (g + a_z) / (4 K_F cos(phi)
   cos(theta)))``. This is the exact inversion of the z row of eq. 2.9; its
   linearisation about hover is the thesis' ``4 w_h + dw_z = m a_z / (2 K_F w_h) + 4 w_h``
   (appendix B; the line below 2.25 drops the factor w_h). Dividing by the tilt keeps
   the altitude while the vehicle leans to accelerate.
4. Yaw reference: the attitude loop is never asked for more than ``yaw_step_max`` (pi/8)
   of yaw at a time; it is fed ``psi + clip(wrap(psi_target - psi), +-yaw_step_max)``,
   where ``psi_target`` is the held (or, with a yaw-rate command, integrated) yaw goal.
5. PD attitude loop (eq. 2.21) with reference body rates 0 for roll and pitch and the
   commanded yaw rate for yaw: rotor-speed perturbations ``dw_phi, dw_theta, dw_psi``.
6. Mixer (eq. 2.17) to the four rotor-speed references within
   ``[rotor_speed_min, rotor_speed_max]``, the attitude perturbations scaled down
   together when a rotor would leave the limits.

Rotor numbering (body frame x forward, y left, z up; the X of eq. 2.3): 1 front right,
2 front left, 3 rear left, 4 rear right; 1 and 3 give positive yaw moment.

All numbers come from a parameter record (``X8Params.record()`` in
:mod:`iarc_gym.vehicle.x8`: the gains of :class:`~iarc_gym.vehicle.x8.X8Gains` and the
plant constants of :class:`~iarc_gym.vehicle.x8.X8Plant` they invert): a 1-element
numpy structured array. Kernels index it [0] themselves, because numba's parallel kernels
cannot take a record scalar argument.

Numba's on-disk cache does not follow calls across modules: after editing this file,
delete ``iarc_gym/vehicle/__pycache__/x8.*.nbi`` and ``x8.*.nbc`` (or touch ``x8.py``)
so the plant kernels that call these functions are recompiled.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel

__all__ = [
    "wrap_angle",
    "velocity_to_attitude",
    "collective_speed",
    "yaw_reference",
    "attitude_pd",
    "mix",
    "velocity_controller",
    "attitude_controller",
    "rotor_refs",
]


@njit(cache=True)
def wrap_angle(a):
    """``a`` rad wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True)
def velocity_to_attitude(vx, vy, vz, cmd_x, cmd_y, cmd_z, s_psi, c_psi, P):
    """Outer loop: velocity error (world, m/s) to (phi_des, theta_des, a_z_des).

    Eq. 2.28 (P loop) gives desired accelerations, m/s^2; eqs. 2.26 and 2.27 (divided by
    g, see the module docstring) turn the horizontal ones into roll and pitch, rad, each
    clipped to +-``tilt_max``. ``a_z_des`` is clipped to +-``accel_z_max``.
    """
    ax = P.kp_vel_xy * (cmd_x - vx)
    ay = P.kp_vel_xy * (cmd_y - vy)
    az = _clip(P.kp_vel_z * (cmd_z - vz), -P.accel_z_max, P.accel_z_max)
    phi_des = (s_psi * ax - c_psi * ay) / P.gravity
    theta_des = (c_psi * ax + s_psi * ay) / P.gravity
    phi_des = _clip(phi_des, -P.tilt_max, P.tilt_max)
    theta_des = _clip(theta_des, -P.tilt_max, P.tilt_max)
    return phi_des, theta_des, az


@njit(cache=True)
def collective_speed(az, c_phi, c_theta, P):
    """Mean rotor speed, rad/s, whose thrust has vertical component m (g + az) at the
    current tilt (exact z row of eq. 2.9; the thesis' term below 2.25 is its
    linearisation). The tilt factor is floored at ``cos_tilt_floor``."""
    tilt = max(c_phi * c_theta, P.cos_tilt_floor)
    thrust = max(P.mass * (P.gravity + az), 0.0)
    return math.sqrt(thrust / (4.0 * P.k_f * tilt))


@njit(cache=True)
def yaw_reference(psi, psi_target, P):
    """The yaw fed to the attitude loop, rad: ``psi_target`` approached from ``psi`` in a
    step of at most ``yaw_step_max`` (shortest way round)."""
    return psi + _clip(wrap_angle(psi_target - psi), -P.yaw_step_max, P.yaw_step_max)


@njit(cache=True)
def attitude_pd(phi, theta, psi, p, q, r, phi_ref, theta_ref, psi_ref, r_ref, P):
    """PD attitude loop (eq. 2.21): Euler angles (rad) and body rates (rad/s) to the
    rotor-speed perturbations (dw_phi, dw_theta, dw_psi), rad/s. Reference roll and
    pitch rates are 0; the reference yaw rate is ``r_ref``."""
    d_phi = P.kp_roll_pitch * (phi_ref - phi) - P.kd_roll_pitch * p
    d_theta = P.kp_roll_pitch * (theta_ref - theta) - P.kd_roll_pitch * q
    d_psi = P.kp_yaw * wrap_angle(psi_ref - psi) + P.kd_yaw * (r_ref - r)
    return d_phi, d_theta, d_psi


@njit(cache=True)
def mix(w_mean, d_phi, d_theta, d_psi, P):
    """Mixer (eq. 2.17): mean rotor speed and perturbations (rad/s) to the four rotor
    speed references, rad/s, within [rotor_speed_min, rotor_speed_max].

    The mean is first clipped to the limits; if a rotor would then leave them, the
    perturbations are scaled down together (their ratios, hence the direction of the
    moment, kept) until all four fit, so attitude authority is shared, not cut off.
    """
    lo = P.rotor_speed_min
    hi = P.rotor_speed_max
    w = _clip(w_mean, lo, hi)
    e1 = 0.25 * (-d_phi - d_theta + d_psi)
    e2 = 0.25 * (d_phi - d_theta - d_psi)
    e3 = 0.25 * (d_phi + d_theta + d_psi)
    e4 = 0.25 * (-d_phi + d_theta - d_psi)
    up = max(max(e1, e2), max(e3, e4))
    down = min(min(e1, e2), min(e3, e4))
    scale = 1.0
    if up > hi - w:
        scale = (hi - w) / up
    if down < lo - w:
        scale = min(scale, (lo - w) / down)
    w1 = _clip(w + scale * e1, lo, hi)
    w2 = _clip(w + scale * e2, lo, hi)
    w3 = _clip(w + scale * e3, lo, hi)
    w4 = _clip(w + scale * e4, lo, hi)
    return w1, w2, w3, w4


@njit(cache=True)
def velocity_controller(
    vx, vy, vz, phi, theta, psi, p, q, r, psi_target, cmd_x, cmd_y, cmd_z, r_cmd, P
):
    """The full velocity controller for one UAV: world velocity (m/s), Euler angles
    (rad), body rates (rad/s), yaw goal (rad), velocity command (m/s) and yaw-rate
    command (rad/s) to four rotor-speed references, rad/s (steps 1-6 of the module)."""
    s_psi = math.sin(psi)
    c_psi = math.cos(psi)
    phi_des, theta_des, az = velocity_to_attitude(vx, vy, vz, cmd_x, cmd_y, cmd_z, s_psi, c_psi, P)
    w_mean = collective_speed(az, math.cos(phi), math.cos(theta), P)
    psi_ref = yaw_reference(psi, psi_target, P)
    d_phi, d_theta, d_psi = attitude_pd(
        phi, theta, psi, p, q, r, phi_des, theta_des, psi_ref, r_cmd, P
    )
    return mix(w_mean, d_phi, d_theta, d_psi, P)


@njit(cache=True)
def attitude_controller(phi, theta, psi, p, q, r, psi_target, phi_cmd, theta_cmd, r_cmd, thrust, P):
    """The inner loop alone for one UAV: roll and pitch commands (rad, clipped to
    +-``tilt_max``), yaw-rate command (rad/s, acting through ``psi_target``) and total
    thrust (N, clipped to [0, 4 K_F w_max^2]) to four rotor-speed references, rad/s
    (eqs. 2.21 and 2.17; the mean rotor speed is sqrt(thrust / (4 K_F)), eq. 2.5)."""
    phi_ref = _clip(phi_cmd, -P.tilt_max, P.tilt_max)
    theta_ref = _clip(theta_cmd, -P.tilt_max, P.tilt_max)
    t_max = 4.0 * P.k_f * P.rotor_speed_max * P.rotor_speed_max
    w_mean = math.sqrt(_clip(thrust, 0.0, t_max) / (4.0 * P.k_f))
    psi_ref = yaw_reference(psi, psi_target, P)
    d_phi, d_theta, d_psi = attitude_pd(
        phi, theta, psi, p, q, r, phi_ref, theta_ref, psi_ref, r_cmd, P
    )
    return mix(w_mean, d_phi, d_theta, d_psi, P)


@njit(cache=True)
def _refs_one(b, k, vel, att, cmd, prm, out):
    P = prm[0]
    r_cmd = cmd[b, k, 3] if cmd.shape[2] > 3 else 0.0
    w1, w2, w3, w4 = velocity_controller(
        vel[b, k, 0],
        vel[b, k, 1],
        vel[b, k, 2],
        att[b, k, 0],
        att[b, k, 1],
        att[b, k, 2],
        att[b, k, 3],
        att[b, k, 4],
        att[b, k, 5],
        att[b, k, 6],
        cmd[b, k, 0],
        cmd[b, k, 1],
        cmd[b, k, 2],
        r_cmd,
        P,
    )
    out[b, k, 0] = w1
    out[b, k, 1] = w2
    out[b, k, 2] = w3
    out[b, k, 3] = w4


def _refs_batch(vel, att, cmd, prm, out):
    """Rotor-speed references of every UAV (see :func:`rotor_refs`)."""
    for b in prange(vel.shape[0]):
        for k in range(vel.shape[1]):
            _refs_one(b, k, vel, att, cmd, prm, out)


_refs_serial, _refs_parallel = serial_and_parallel(_refs_batch)


def rotor_refs(vel, attitude, cmd, prm, *, parallel_min_worlds: int = 256) -> np.ndarray:
    """The controller's rotor-speed references (B, K, 4) rad/s for one instant.

    Args:
        vel: (B, K, 3) m/s, world velocity.
        attitude: (B, K, 7): phi, theta, psi (rad), p, q, r (rad/s, body), psi_target (rad).
        cmd: (B, K, 3) m/s world velocity command, or (B, K, 4) with a yaw-rate command,
            rad/s, last.
        prm: the 1-element parameter record (``X8Params.record()``).
        parallel_min_worlds: batches at least this large run the ``prange`` driver.

    Raises ``ValueError`` if ``cmd`` holds NaN or inf.
    """
    vel = np.ascontiguousarray(vel, np.float64)
    att = np.ascontiguousarray(attitude, np.float64)
    cmd = np.ascontiguousarray(cmd, np.float64)
    if not np.isfinite(cmd).all():
        raise ValueError("controller command contains NaN or inf")
    if vel.ndim != 3 or vel.shape[2] != 3 or att.shape != vel.shape[:2] + (7,):
        raise ValueError(
            f"vel must be (B, K, 3) and attitude (B, K, 7), got {vel.shape}, {att.shape}"
        )
    if cmd.shape[:2] != vel.shape[:2] or cmd.shape[2] not in (3, 4):
        raise ValueError(f"cmd must be (B, K, 3) or (B, K, 4), got {cmd.shape}")
    out = np.empty(vel.shape[:2] + (4,), np.float64)
    kernel = _refs_parallel if vel.shape[0] >= parallel_min_worlds else _refs_serial
    kernel(vel, att, cmd, prm, out)
    return out
