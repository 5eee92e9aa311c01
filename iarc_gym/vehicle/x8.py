"""The 3DR X8 as a nonlinear rigid-body quadrotor with motor lag and its flight controller.

The thesis (chapter 2, appendices A and B) models the X8, a coaxial octo-quad, as an
X-configured quadrotor with four effective thrust units. State per UAV:

- position and velocity, world ENU frame (z up), in the env's ``pos`` and ``vel``;
- Euler angles phi, theta, psi with R = Rz(psi) Ry(theta) Rx(phi) (body to world), body
  rates p, q, r, the four rotor speeds w1..w4 and the controller's yaw goal, in
  ``extra`` (layout :class:`X8State`).

Plant (per UAV, ``w_i`` in rad/s):

- thrust F_i = K_F w_i^2 (eq. 2.5) along body z, yaw moment K_M w_i^2 (eq. 2.6);
- X-configuration moments (eq. 2.3): M = (L/sqrt(2) K_F [(w2^2 + w3^2) - (w1^2 + w4^2)],
  L/sqrt(2) K_F [(w3^2 + w4^2) - (w1^2 + w2^2)], K_M [(w1^2 + w3^2) - (w2^2 + w4^2)]);
- translation (eq. 2.9): dv/dt = (0, 0, -g) + R (0, 0, sum F_i) / m;
- rotation: J dOmega/dt = M - Omega x J Omega (eq. 2.8 plus the gyroscopic term);
- Euler-rate kinematics (eq. 2.10), with |cos(theta)| kept at or above
  ``euler_cos_min`` so theta = +-90 deg gives large but finite rates, not NaN;
- motor lag (eq. 2.7): dw_i/dt = k_mo (w_ref_i - w_i).

Integrator: semi-implicit (symplectic) Euler at ``rate_hz`` (200 Hz by default), running
``ceil(dt * rate_hz)`` equal substeps per env step. Within a substep the controller is
evaluated once on the state at its start (zero-order hold), velocities and body rates
are advanced with the accelerations of that state, and positions and Euler angles with
the new velocities and rates; the motor lag is integrated exactly over the substep,
``w <- w_ref + (w - w_ref) exp(-k_mo h)``. One evaluation of the trigonometry per
substep keeps a 4096-world batch fast (RK4 would need four). The scheme is first order;
the step-halving test bounds its error: a 10 s manoeuvre ending 16 m away ends 8 mm
apart at 200 and 400 Hz (4 mm between 400 and 800 Hz).

Ground contact: the underside never goes below ``floor``. Touching it, the vertical
velocity is no longer allowed to be downward; if the thrust's vertical component does
not exceed the weight the UAV rests: velocity, roll, pitch and body rates are set to
zero (legs on the ground hold it level, friction holds it in place). It takes off as
soon as the thrust lifts it.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from .base import UAVModel
from .control import attitude_controller, velocity_controller, wrap_angle
from .x8_params import X8Gains, X8Params, X8Plant, hover_speed

__all__ = ["X8Plant", "X8Gains", "X8Params", "X8Model", "X8State", "CommandMode", "hover_speed"]


class X8State(IntEnum):
    """Columns of the X8's ``extra`` state (B, K, 11)."""

    PHI = 0  # rad, roll
    THETA = 1  # rad, pitch
    PSI = 2  # rad, yaw, wrapped to [-pi, pi) after each env step
    P = 3  # rad/s, body roll rate
    Q = 4  # rad/s, body pitch rate
    R = 5  # rad/s, body yaw rate
    W1 = 6  # rad/s, rotor 1 (front right) speed
    W2 = 7  # rad/s, rotor 2 (front left)
    W3 = 8  # rad/s, rotor 3 (rear left)
    W4 = 9  # rad/s, rotor 4 (rear right)
    PSI_TARGET = 10  # rad, the controller's yaw goal


EXTRA_SIZE = len(X8State)


class CommandMode(IntEnum):
    """What the command array of a step holds."""

    VELOCITY = 0  # (3,) world velocity, m/s, optionally a 4th column: yaw rate, rad/s
    ATTITUDE = 1  # (4,) roll rad, pitch rad, yaw rate rad/s, total thrust N
    ROTOR_SPEEDS = 2  # (4,) rotor speed references, rad/s (open loop)


_PHI, _THETA, _PSI = int(X8State.PHI), int(X8State.THETA), int(X8State.PSI)
_P, _Q, _R = int(X8State.P), int(X8State.Q), int(X8State.R)
_W1, _PSIT = int(X8State.W1), int(X8State.PSI_TARGET)
_VELOCITY, _ATTITUDE = int(CommandMode.VELOCITY), int(CommandMode.ATTITUDE)


# ---------------------------------------------------------------- kernels
@njit(cache=True)
def _advance_one(b, k, pos, vel, ex, cmd, mode, floor, P, n_sub, h, decay):
    """Advance UAV (b, k) by ``n_sub`` substeps of ``h`` s (module docstring)."""
    x, y, z = pos[b, k, 0], pos[b, k, 1], pos[b, k, 2]
    vx, vy, vz = vel[b, k, 0], vel[b, k, 1], vel[b, k, 2]
    phi, theta, psi = ex[b, k, _PHI], ex[b, k, _THETA], ex[b, k, _PSI]
    p, q, r = ex[b, k, _P], ex[b, k, _Q], ex[b, k, _R]
    w1, w2, w3, w4 = ex[b, k, _W1], ex[b, k, _W1 + 1], ex[b, k, _W1 + 2], ex[b, k, _W1 + 3]
    psit = ex[b, k, _PSIT]
    fl = floor[b, k]
    r_cmd = 0.0
    if mode == _VELOCITY:
        if cmd.shape[2] > 3:
            r_cmd = cmd[b, k, 3]
    elif mode == _ATTITUDE:
        r_cmd = cmd[b, k, 2]
    ri = 1.0 / P.jxx
    inv_jyy = 1.0 / P.jyy
    inv_jzz = 1.0 / P.jzz
    for _ in range(n_sub):
        # controller (zero-order hold over the substep)
        if mode == _VELOCITY:
            u1, u2, u3, u4 = velocity_controller(
                vx,
                vy,
                vz,
                phi,
                theta,
                psi,
                p,
                q,
                r,
                psit,
                cmd[b, k, 0],
                cmd[b, k, 1],
                cmd[b, k, 2],
                r_cmd,
                P,
            )
        elif mode == _ATTITUDE:
            u1, u2, u3, u4 = attitude_controller(
                phi,
                theta,
                psi,
                p,
                q,
                r,
                psit,
                cmd[b, k, 0],
                cmd[b, k, 1],
                r_cmd,
                cmd[b, k, 3],
                P,
            )
        else:
            u1 = min(max(cmd[b, k, 0], 0.0), P.rotor_speed_max)
            u2 = min(max(cmd[b, k, 1], 0.0), P.rotor_speed_max)
            u3 = min(max(cmd[b, k, 2], 0.0), P.rotor_speed_max)
            u4 = min(max(cmd[b, k, 3], 0.0), P.rotor_speed_max)
        psit += r_cmd * h
        # forces and moments (eqs. 2.3, 2.5, 2.6)
        s1, s2, s3, s4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
        thrust = P.k_f * (s1 + s2 + s3 + s4)
        mx = P.k_roll * ((s2 + s3) - (s1 + s4))
        my = P.k_roll * ((s3 + s4) - (s1 + s2))
        mz = P.k_m * ((s1 + s3) - (s2 + s4))
        sphi, cphi = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(theta), math.cos(theta)
        spsi, cpsi = math.sin(psi), math.cos(psi)
        # translation (eq. 2.9): third column of R = Rz Ry Rx
        a_t = thrust / P.mass
        ax = a_t * (spsi * sphi + cphi * sth * cpsi)
        ay = a_t * (spsi * sth * cphi - cpsi * sphi)
        az = a_t * (cphi * cth) - P.gravity
        vx += ax * h
        vy += ay * h
        vz += az * h
        # rotation: J dOmega/dt = M - Omega x J Omega
        dp = (mx - (P.jzz - P.jyy) * q * r) * ri
        dq = (my - (P.jxx - P.jzz) * r * p) * inv_jyy
        dr = (mz - (P.jyy - P.jxx) * p * q) * inv_jzz
        p += dp * h
        q += dq * h
        r += dr * h
        # Euler-rate kinematics (eq. 2.10), |cos(theta)| guarded
        c_guard = cth
        if abs(c_guard) < P.euler_cos_min:
            c_guard = P.euler_cos_min if c_guard >= 0.0 else -P.euler_cos_min
        tmp = (sphi * q + cphi * r) / c_guard
        phi += (p + tmp * sth) * h
        theta += (cphi * q - sphi * r) * h
        psi += tmp * h
        x += vx * h
        y += vy * h
        z += vz * h
        # motor lag (eq. 2.7), exact for a reference held over the substep
        w1 = u1 + (w1 - u1) * decay
        w2 = u2 + (w2 - u2) * decay
        w3 = u3 + (w3 - u3) * decay
        w4 = u4 + (w4 - u4) * decay
        # ground contact
        if z <= fl:
            z = fl
            if vz < 0.0:
                vz = 0.0
            if az <= 0.0:
                vx = 0.0
                vy = 0.0
                vz = 0.0
                phi = 0.0
                theta = 0.0
                p = 0.0
                q = 0.0
                r = 0.0
    pos[b, k, 0], pos[b, k, 1], pos[b, k, 2] = x, y, z
    vel[b, k, 0], vel[b, k, 1], vel[b, k, 2] = vx, vy, vz
    ex[b, k, _PHI], ex[b, k, _THETA], ex[b, k, _PSI] = phi, theta, wrap_angle(psi)
    ex[b, k, _P], ex[b, k, _Q], ex[b, k, _R] = p, q, r
    ex[b, k, _W1], ex[b, k, _W1 + 1], ex[b, k, _W1 + 2], ex[b, k, _W1 + 3] = w1, w2, w3, w4
    ex[b, k, _PSIT] = wrap_angle(psit)


def _advance_batch(pos, vel, ex, cmd, mode, floor, active, prm, n_sub, h, decay):
    """Advance every UAV of the worlds in ``active`` (``prm``: the 1-element record)."""
    for b in prange(pos.shape[0]):
        if active[b]:
            P = prm[0]
            for k in range(pos.shape[1]):
                _advance_one(b, k, pos, vel, ex, cmd, mode, floor, P, n_sub, h, decay)


_advance_serial, _advance_parallel = serial_and_parallel(_advance_batch)


# ---------------------------------------------------------------- the model
def _view3(a: np.ndarray, name: str, width: int | None, lead: tuple[int, ...] | None):
    """``a`` as a writable (B, K, width) float64 view ((N, w) arrays become (N, 1, w))."""
    if not isinstance(a, np.ndarray) or a.dtype != np.float64 or not a.flags.c_contiguous:
        raise TypeError(f"{name} must be a C-contiguous float64 numpy array")
    v = a.reshape(a.shape[0], 1, a.shape[1]) if a.ndim == 2 else a
    if v.ndim != 3 or (width is not None and v.shape[2] != width):
        raise ValueError(f"{name} must have shape (B, K, {width}) or (N, {width}), got {a.shape}")
    if lead is not None and v.shape[:2] != lead:
        raise ValueError(f"{name} has shape {a.shape}, which does not match the state")
    return v


class X8Model(UAVModel):
    """The X8 plant and controller (module docstring) with :class:`X8Params` (an
    :class:`X8Plant` and its :class:`X8Gains`).

    ``extra`` holds :class:`X8State` (11 columns). :meth:`step` follows world-frame
    velocity commands (optionally with a yaw-rate column); :meth:`step_attitude` and
    :meth:`step_rotor_speeds` drive the same plant with attitude-and-thrust commands or
    open-loop rotor-speed references. Batches of at least ``parallel_min_worlds`` worlds
    run the ``prange`` kernel; results are bit-identical either way.
    """

    name = "x8"

    def __init__(self, params: X8Params | None = None, parallel_min_worlds: int = 256) -> None:
        self.params = params or X8Params()
        self.parallel_min_worlds = int(parallel_min_worlds)
        self._rec = self.params.record()
        self._dt_cache: dict[float, tuple[int, float, float]] = {}

    @property
    def extra_size(self) -> int:
        return EXTRA_SIZE

    def reset(self, mask, pos, vel, extra) -> None:
        """Level, at rest, yaw 0, rotors at the hover speed w_h (eq. 2.11): a UAV placed
        in the air hovers, one on the floor rests on the point of lifting off."""
        extra[mask] = 0.0
        w1 = int(X8State.W1)
        extra[mask, ..., w1 : w1 + 4] = self.params.hover_speed

    def substeps(self, dt: float) -> tuple[int, float, float]:
        """(n, h, decay) for an env step of ``dt`` s: n = ceil(dt * rate_hz) substeps of
        h = dt / n s, and the motor-lag factor exp(-k_mo h)."""
        got = self._dt_cache.get(dt)
        if got is None:
            dt = float(dt)
            if not (math.isfinite(dt) and dt > 0):
                raise ValueError(f"dt must be a positive number of seconds, got {dt}")
            n = max(1, math.ceil(dt * self.params.rate_hz - 1e-9))
            h = dt / n
            got = (n, h, math.exp(-self.params.k_mo * h))
            self._dt_cache[dt] = got
        return got

    def _run(self, mode, pos, vel, extra, cmd, floor, active, dt, width) -> None:
        p3 = _view3(pos, "pos", 3, None)
        lead = p3.shape[:2]
        v3 = _view3(vel, "vel", 3, lead)
        e3 = _view3(extra, "extra", EXTRA_SIZE, lead)
        c = np.ascontiguousarray(cmd, np.float64)
        c3 = c.reshape(c.shape[0], 1, c.shape[1]) if c.ndim == 2 else c
        if c3.ndim != 3 or c3.shape[:2] != lead or c3.shape[2] not in width:
            raise ValueError(
                f"command must have shape (B, K, {' or '.join(map(str, width))}) matching "
                f"the state, got {c.shape}"
            )
        if not np.isfinite(c3).all():
            idx = np.unravel_index(int(np.argmin(np.isfinite(c3))), c3.shape)
            raise ValueError(
                f"command contains NaN or inf at index {tuple(map(int, idx))}; "
                "the state was not changed"
            )
        fl = np.ascontiguousarray(floor, np.float64).reshape(lead)
        if active is None:
            active = np.ones(lead[0], np.bool_)
        n, h, decay = self.substeps(dt)
        kernel = _advance_parallel if lead[0] >= self.parallel_min_worlds else _advance_serial
        kernel(p3, v3, e3, c3, mode, fl, active, self._rec, n, h, decay)

    def step(self, pos, vel, extra, cmd_vel, *, floor, active, dt) -> None:
        """Advance the worlds in ``active`` by ``dt`` s under velocity commands
        ``cmd_vel`` (B, K, 3) m/s world frame, or (B, K, 4) with a yaw-rate command,
        rad/s, last. The commands are used as given (the env's
        :meth:`command_from_action` bounds them). Raises ``ValueError`` on NaN or inf."""
        self._run(_VELOCITY, pos, vel, extra, cmd_vel, floor, active, dt, (3, 4))

    def step_attitude(self, pos, vel, extra, cmd, *, floor, dt, active=None) -> None:
        """Closed-loop inner loop only: ``cmd`` (B, K, 4) or (N, 4) = roll (rad), pitch
        (rad), yaw rate (rad/s), total thrust (N); roll and pitch are clipped to
        +-tilt_max and thrust to [0, 4 K_F w_max^2]. Shapes of the state as in
        :meth:`step`, or (N, 3) / (N, 11) with ``floor`` (N,)."""
        self._run(int(CommandMode.ATTITUDE), pos, vel, extra, cmd, floor, active, dt, (4,))

    def step_rotor_speeds(self, pos, vel, extra, rotor_ref, *, floor, dt, active=None) -> None:
        """Open loop: the plant follows rotor-speed references ``rotor_ref`` (B, K, 4) or
        (N, 4) rad/s, clipped to [0, rotor_speed_max], through the motor lag."""
        self._run(
            int(CommandMode.ROTOR_SPEEDS), pos, vel, extra, rotor_ref, floor, active, dt, (4,)
        )

    def initial_state(self, n: int = 1, altitude: float = 1.0):
        """(pos (n, 3), vel (n, 3), extra (n, 11)) of n UAVs hovering at ``altitude`` m
        above the origin, for :meth:`step_attitude` and friends."""
        pos = np.zeros((n, 3))
        pos[:, 2] = altitude
        vel = np.zeros((n, 3))
        extra = np.zeros((n, EXTRA_SIZE))
        self.reset(np.ones(n, np.bool_), pos, vel, extra)
        return pos, vel, extra
