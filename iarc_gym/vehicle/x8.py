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

import dataclasses
import math
from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from .base import UAVModel
from .control import attitude_controller, velocity_controller, wrap_angle

__all__ = ["X8Plant", "X8Gains", "X8Params", "X8Model", "X8State", "CommandMode", "hover_speed"]

# ------------------------------------------------ public figures (docs/x8.md, "Parameters")
_MASS = 2.56
"""kg: 3DR X8+ with battery."""
_G = 9.80665
"""m/s^2: standard gravity."""
_ARM = 0.35 / 2.0
"""m: centre-to-rotor distance, half the 0.35 m motor diagonal of ArduPilot SITL's
default 3 kg multicopter (the comparable public frame closest in mass)."""
_HOVER_THRUST = 0.45
"""ArduPilot's X8 hover throttle, read as the fraction of full thrust used in hover
(ArduPilot's throttle is linearised to thrust)."""
_W_MAX = 900.0
"""rad/s (8,600 rpm): top rotor speed, what a 10-inch propeller on a 4-cell battery
reaches under load; chosen, not published."""
_LEE_M, _LEE_ARM, _LEE_J = 4.34, 0.315, (0.082, 0.0845, 0.1377)
"""Lee, Leok and McClamroch's quad: kg, m, kg m^2."""
_J_SCALE = (_MASS / _LEE_M) * (_ARM / _LEE_ARM) ** 2
"""Inertia scales as m L^2 between similar frames: 0.182."""
_K_F = _MASS * _G / (4.0 * _HOVER_THRUST * _W_MAX**2)
"""N s^2: 4 K_F w_max^2 = m g / 0.45, so w_h = sqrt(0.45) w_max = 604 rad/s (eq. 2.11)."""
_KM_OVER_KF = 0.1 / 5.0
"""m: ratio of rotor drag torque to thrust, PX4 SIH's default 0.1 N m over 5 N."""


MAX_RATE_HZ = 10_000.0
"""Upper bound of the integration rate, Hz: with ``dt`` at most 1 s, a step runs at most
this many substeps, so no option can stall a step."""


def _check_fields(obj) -> None:
    """Every field of the dataclass ``obj`` a finite positive number (``ValueError``)."""
    cls = type(obj).__name__
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{cls}.{f.name} must be a finite number, got {v!r}")
        if v <= 0:
            raise ValueError(f"{cls}.{f.name} must be positive, got {v!r}")


@dataclass(frozen=True)
class X8Plant:
    """Constants of the X8 plant and its integration (SI units; docs/x8.md, "Plant").

    Attributes:
        mass: kg, m of eq. 2.9: 3DR X8+ with battery (2.56).
        gravity: m/s^2, g of eq. 2.9: standard gravity.
        arm_length: m, L of eq. 2.3, centre to each (effective) rotor: half the 0.35 m
            motor diagonal of ArduPilot SITL's comparable 3 kg frame.
        jxx, jyy, jzz: kg m^2, J of eq. 2.8: Lee-Leok-McClamroch's (0.082, 0.0845,
            0.1377) for 4.34 kg and 0.315 m arms scaled by m L^2 (factor 0.182): 0.0149,
            0.0154, 0.0251. (PX4 SIH's 1 kg quad, 0.025 / 0.030, is relatively heavier in
            inertia; the m L^2 scaling of a frame with measured values was preferred.)
        k_f: N s^2, thrust coefficient K_F of eq. 2.5, from the hover throttle: with
            thrust at 45% of full in hover, 4 K_F w_max^2 = m g / 0.45, so K_F = 1.72e-5
            and the hover speed w_h = sqrt(m g / (4 K_F)) = 604 rad/s = 0.67 w_max.
        k_m: N m s^2, rotor drag-torque coefficient K_M of eq. 2.6, 0.02 m times K_F
            (PX4 SIH's torque-to-thrust ratio, 0.1 N m / 5 N).
        motor_time_constant: s, 1 / k_mo of eq. 2.7 (PX4 SIH's 0.05 s).
        rotor_speed_max: rad/s, top rotor speed (900 rad/s, see ``_W_MAX``); open-loop
            references are clipped to [0, rotor_speed_max].
        body_radius: m, radius of the contact cylinder: 0.35 m diagonal plus 10-inch
            propellers spans about 0.6 m (as the kinematic model).
        rate_hz: Hz, integration rate, in [200, ``MAX_RATE_HZ``] (module docstring).
        euler_cos_min: floor of |cos(theta)| in the Euler-rate kinematics (eq. 2.10).
    """

    mass: float = _MASS
    gravity: float = _G
    arm_length: float = _ARM
    jxx: float = _LEE_J[0] * _J_SCALE
    jyy: float = _LEE_J[1] * _J_SCALE
    jzz: float = _LEE_J[2] * _J_SCALE
    k_f: float = _K_F
    k_m: float = _KM_OVER_KF * _K_F
    motor_time_constant: float = 0.05
    rotor_speed_max: float = _W_MAX
    body_radius: float = 0.3
    rate_hz: float = 200.0
    euler_cos_min: float = 1e-3

    def __post_init__(self) -> None:
        _check_fields(self)
        if not 200.0 <= self.rate_hz <= MAX_RATE_HZ:
            raise ValueError(
                f"X8Plant.rate_hz must be in [200, {MAX_RATE_HZ:g}] Hz, got {self.rate_hz}"
            )
        if hover_speed(self) >= self.rotor_speed_max:
            raise ValueError("X8Plant: the hover speed is beyond rotor_speed_max")

    @property
    def k_mo(self) -> float:
        """1/s, motor-lag rate of eq. 2.7."""
        return 1.0 / self.motor_time_constant

    @property
    def hover_speed(self) -> float:
        """rad/s, w_h = sqrt(m g / (4 K_F)) (eq. 2.11)."""
        return hover_speed(self)


@dataclass(frozen=True)
class X8Gains:
    """Gains and limits of the X8's feedback-linearised controller (SI units; docs/x8.md,
    "Controller" and "Gains").

    Attributes:
        max_speed_xy: m/s, top horizontal command (the thesis' tuned X8: about 6 m/s).
        max_speed_z: m/s, top climb or descent command.
        tilt_max: rad, roll and pitch reference limit, pi/8 (thesis).
        yaw_step_max: rad, largest yaw step given to the attitude loop, pi/8 (thesis).
        accel_z_max: m/s^2, bound on the vertical acceleration the velocity loop asks.
        kp_vel_xy, kp_vel_z: 1/s, P gains of the velocity loop (eq. 2.28); 2 1/s keeps
            the velocity loop about five times slower than the attitude loop (1 m/s step:
            rise to 90% in 0.9 s, 1% overshoot).
        kp_roll_pitch: (rad/s of rotor speed) per rad; kd_roll_pitch: per rad/s; PD gains
            of the roll and pitch loops (eq. 2.21), as found by ``scripts/tune_x8.py``
            (particle swarm, 24 particles, 30 iterations, seed 0) on the ITAE of a 0.3 rad
            step of the full plant with motor lag, overshoot beyond 2% penalised, and
            excursions beyond the pi/8 tilt limit during a full-speed velocity reversal
            penalised: kp 887.5, kd 161.9. With b = sqrt(2) w_h L K_F / Jxx = 0.172
            (eq. 2.18) the lag-free poles have natural frequency 12 rad/s and damping 1.1.
        kp_yaw, kd_yaw: the same for yaw (b = 2 w_h K_M / Jzz = 0.0166, eq. 2.20), the
            swarm's best with kp bounded at 1500 and time at a rotor limit penalised:
            kp 1500, kd 428.2.
        cos_tilt_floor: floor of cos(phi) cos(theta) in the collective term.
        rotor_speed_min: rad/s, lowest speed the controller asks for in flight (idle
            thrust 15% of full, the size of ArduPilot's default MOT_SPIN_MIN:
            sqrt(0.15) w_max = 349 rad/s). The plant itself accepts 0 (motors stopped).
    """

    max_speed_xy: float = 6.0
    max_speed_z: float = 2.0
    tilt_max: float = math.pi / 8
    yaw_step_max: float = math.pi / 8
    accel_z_max: float = 4.0
    kp_vel_xy: float = 2.0
    kp_vel_z: float = 3.0
    kp_roll_pitch: float = 887.5
    kd_roll_pitch: float = 161.9
    kp_yaw: float = 1500.0
    kd_yaw: float = 428.2
    cos_tilt_floor: float = 0.5
    rotor_speed_min: float = math.sqrt(0.15) * _W_MAX

    def __post_init__(self) -> None:
        _check_fields(self)
        if not (0 < self.tilt_max < math.pi / 2 and self.cos_tilt_floor < 1):
            raise ValueError("X8Gains.tilt_max must be below pi/2, cos_tilt_floor below 1")


_PLANT_FIELDS = tuple(f.name for f in fields(X8Plant))
_GAIN_FIELDS = tuple(f.name for f in fields(X8Gains))


@dataclass(frozen=True, init=False)
class X8Params:
    """The X8's plant (:class:`X8Plant`) and controller (:class:`X8Gains`) together.

    ``X8Params(plant, gains)`` composes the two; ``X8Params(**changes)`` (or with both)
    takes any field of either by name, e.g. ``X8Params(rate_hz=400.0, kp_yaw=1200.0)``,
    and every field reads by name too (``params.mass``, ``params.kp_yaw``). Raises
    ``ValueError`` on a bad value (each part checks its own; ``rotor_speed_min`` must be
    below ``rotor_speed_max``) and ``TypeError`` on an unknown name.
    """

    plant: X8Plant
    gains: X8Gains

    def __init__(
        self, plant: X8Plant | None = None, gains: X8Gains | None = None, **changes: float
    ) -> None:
        unknown = sorted(set(changes) - set(_PLANT_FIELDS) - set(_GAIN_FIELDS))
        if unknown:
            raise TypeError(f"X8Params has no field {', '.join(unknown)}")
        plant = X8Plant() if plant is None else plant
        gains = X8Gains() if gains is None else gains
        if not isinstance(plant, X8Plant) or not isinstance(gains, X8Gains):
            raise TypeError("X8Params takes an X8Plant and an X8Gains")
        p_ch = {n: v for n, v in changes.items() if n in _PLANT_FIELDS}
        g_ch = {n: v for n, v in changes.items() if n in _GAIN_FIELDS}
        plant = dataclasses.replace(plant, **p_ch) if p_ch else plant
        gains = dataclasses.replace(gains, **g_ch) if g_ch else gains
        if gains.rotor_speed_min >= plant.rotor_speed_max:
            raise ValueError("X8Params: rotor_speed_min must be below rotor_speed_max")
        object.__setattr__(self, "plant", plant)
        object.__setattr__(self, "gains", gains)

    @property
    def k_mo(self) -> float:
        """1/s, motor-lag rate of eq. 2.7."""
        return self.plant.k_mo

    @property
    def hover_speed(self) -> float:
        """rad/s, w_h = sqrt(m g / (4 K_F)) (eq. 2.11)."""
        return self.plant.hover_speed

    def replace(self, **changes) -> X8Params:
        """A copy with ``changes`` (fields of either part, by name)."""
        return X8Params(self.plant, self.gains, **changes)

    def record(self) -> np.ndarray:
        """The 1-element numpy record the kernels read: every field of both parts plus the
        derived ``k_mo``, ``w_hover`` and ``k_roll`` = L K_F / sqrt(2) (N m s^2, eq. 2.3)."""
        vals = {n: float(getattr(self, n)) for n in _PLANT_FIELDS + _GAIN_FIELDS}
        vals["k_mo"] = self.k_mo
        vals["w_hover"] = self.hover_speed
        vals["k_roll"] = self.plant.arm_length * self.plant.k_f / math.sqrt(2.0)
        dtype = np.dtype([(n, np.float64) for n in vals])
        rec = np.zeros(1, dtype)
        for n, v in vals.items():
            rec[n] = v
        return rec


def _field_reader(part: str, name: str) -> property:
    return property(lambda self: getattr(getattr(self, part), name), doc=f"``{part}.{name}``.")


for _name in _PLANT_FIELDS:
    setattr(X8Params, _name, _field_reader("plant", _name))
for _name in _GAIN_FIELDS:
    setattr(X8Params, _name, _field_reader("gains", _name))
del _name


def hover_speed(params: X8Plant | X8Params) -> float:
    """Rotor speed that holds the X8 level in hover, rad/s (eq. 2.11)."""
    return math.sqrt(params.mass * params.gravity / (4.0 * params.k_f))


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
