"""The X8's numbers: the plant (:class:`X8Plant`), the controller's gains
(:class:`X8Gains`) and the two composed (:class:`X8Params`), SI units.

docs/x8.md ("Parameters", "Gains") gives each value with how it was obtained;
:mod:`iarc_gym.vehicle.x8` is the model that flies them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["X8Plant", "X8Gains", "X8Params", "hover_speed", "MAX_RATE_HZ"]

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
