"""The X8 controller: its pieces (eqs. 2.17, 2.21, 2.26-2.28), its contract and its
closed-loop step responses on the full plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.vehicle import X8Model, X8Params, X8State
from iarc_gym.vehicle.control import (
    mix,
    rotor_refs,
    velocity_to_attitude,
    wrap_angle,
    yaw_reference,
)
from iarc_gym.vehicle.x8 import hover_speed

P = X8Params()
REC = P.record()[0]
TILT = math.pi / 8
TILT_TOL = 0.02  # rad: attitude-loop overshoot allowed beyond the reference limit


def step_metrics(t, y, ref, band=0.05):
    """(overshoot fraction, 90% rise time s, settling time s into +-band of ref)."""
    over = max(0.0, (y.max() - ref) / ref)
    rise = t[np.argmax(y >= 0.9 * ref)]
    out = np.nonzero(np.abs(y - ref) > band * abs(ref))[0]
    settle = t[out[-1] + 1] if out.size else 0.0
    return over, rise, settle


def test_mixer_inverts_eq_2_16():
    w_mean, d_phi, d_theta, d_psi = 600.0, 40.0, -25.0, 10.0
    w1, w2, w3, w4 = mix(w_mean, d_phi, d_theta, d_psi, REC)
    assert w1 + w2 + w3 + w4 == pytest.approx(4 * w_mean)
    assert -w1 + w2 + w3 - w4 == pytest.approx(d_phi)
    assert -w1 - w2 + w3 + w4 == pytest.approx(d_theta)
    assert w1 - w2 + w3 - w4 == pytest.approx(d_psi)
    w = mix(880.0, 400.0, 0.0, 0.0, REC)
    assert max(w) == P.rotor_speed_max and min(w) >= P.rotor_speed_min
    assert min(mix(0.0, 0.0, 0.0, 0.0, REC)) == P.rotor_speed_min


@pytest.mark.parametrize("psi", [0.0, 0.7, -2.0, 3.1])
def test_velocity_loop_inverts_the_hover_linearisation(psi):
    """phi, theta from eqs. 2.26/2.27 give back the asked acceleration through 2.23/2.24."""
    vx, vy = 0.1, -0.05
    phi, theta, az = velocity_to_attitude(
        0.0, 0.0, 0.0, vx, vy, 0.2, math.sin(psi), math.cos(psi), REC
    )
    ax, ay = P.kp_vel_xy * vx, P.kp_vel_xy * vy
    g = P.gravity
    assert g * (phi * math.sin(psi) + theta * math.cos(psi)) == pytest.approx(ax)
    assert g * (theta * math.sin(psi) - phi * math.cos(psi)) == pytest.approx(ay)
    assert az == pytest.approx(P.kp_vel_z * 0.2)
    phi, theta, az = velocity_to_attitude(0, 0, 0, 50, -50, 50, math.sin(psi), math.cos(psi), REC)
    assert abs(phi) <= P.tilt_max and abs(theta) <= P.tilt_max and az == P.accel_z_max


def test_yaw_reference_steps_at_most_pi_over_8():
    assert yaw_reference(0.0, 3.0, REC) == pytest.approx(P.yaw_step_max)
    assert yaw_reference(0.0, -0.1, REC) == pytest.approx(-0.1)
    # shortest way round across +-pi
    assert yaw_reference(3.0, -3.0, REC) == pytest.approx(3.0 + (2 * math.pi - 6.0))
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)


def test_controller_contract():
    """Inputs: vel (B, K, 3) m/s, attitude (B, K, 7), cmd (B, K, 3|4); output (B, K, 4)
    rad/s within the rotor limits; w_h at hover; serial and parallel bit-identical."""
    att = np.zeros((1, 1, 7))
    out = rotor_refs(np.zeros((1, 1, 3)), att, np.zeros((1, 1, 3)), P.record())
    assert out.shape == (1, 1, 4) and np.allclose(out, hover_speed(P), rtol=1e-12)
    rng = np.random.default_rng(1)
    b, k = 300, 2
    vel = rng.uniform(-6, 6, (b, k, 3))
    att = rng.uniform(-0.5, 0.5, (b, k, 7))
    cmd = rng.uniform(-6, 6, (b, k, 4))
    par = rotor_refs(vel, att, cmd, P.record())
    ser = rotor_refs(vel, att, cmd, P.record(), parallel_min_worlds=10**9)
    assert np.array_equal(par, ser)
    assert par.min() >= P.rotor_speed_min and par.max() <= P.rotor_speed_max
    cmd[3, 1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        rotor_refs(vel, att, cmd, P.record())


def _velocity_step(v_cmd, seconds=5.0, dt=0.02):
    m = X8Model()
    pos, vel, extra = m.initial_state(1, 2.0)
    cmd = np.array([[v_cmd, 0.0, 0.0]])
    t, v = [], []
    for i in range(int(round(seconds / dt))):
        m.step(pos, vel, extra, cmd, floor=np.zeros(1), active=None, dt=dt)
        t.append((i + 1) * dt)
        v.append(vel[0, 0])
    return np.array(t), np.array(v), pos


def test_velocity_step_response():
    """Documented bounds (1 m/s step from hover): overshoot < 2%, 90% rise < 1.1 s,
    settling into 5% < 1.4 s (measured 1.0%, 0.9 s, 1.03 s); altitude held within 1 cm.
    A 6 m/s step, acceleration-limited by the pi/8 tilt, settles within 2.2 s."""
    t, v, pos = _velocity_step(1.0)
    over, rise, settle = step_metrics(t, v, 1.0)
    assert over < 0.02 and rise < 1.1 and settle < 1.4
    assert abs(pos[0, 2] - 2.0) < 0.01
    t, v, _ = _velocity_step(6.0)
    over, rise, settle = step_metrics(t, v, 6.0)
    assert over < 0.02 and settle < 2.2


def test_attitude_step_response():
    """Documented bounds (0.3 rad roll step from hover, thrust at the weight):
    overshoot < 2%, 90% rise < 0.45 s, settling into 5% < 0.55 s (measured 0%,
    0.40 s, 0.46 s); pitch and yaw stay within 1e-6 rad."""
    m = X8Model()
    pos, vel, extra = m.initial_state(1, 10.0)
    cmd = np.array([[0.3, 0.0, 0.0, P.mass * P.gravity]])
    dt = 0.005
    t, y = [], []
    for i in range(400):
        m.step_attitude(pos, vel, extra, cmd, floor=np.zeros(1), dt=dt)
        t.append((i + 1) * dt)
        y.append(extra[0, X8State.PHI])
        assert abs(extra[0, X8State.THETA]) < 1e-6 and abs(extra[0, X8State.PSI]) < 1e-6
    over, rise, settle = step_metrics(np.array(t), np.array(y), 0.3)
    assert over < 0.02 and rise < 0.45 and settle < 0.55


def test_tilt_limited_under_aggressive_commands():
    rng = np.random.default_rng(7)
    b = 8
    m = X8Model()
    pos, vel, extra = m.initial_state(b, 5.0)
    floor = np.zeros(b)
    worst = 0.0
    cmd = np.zeros((b, 3))
    for i in range(400):  # 20 s at 0.05 s, a new extreme command every 0.5 s
        if i % 10 == 0:
            cmd = rng.choice([-1.0, 1.0], (b, 3)) * (P.max_speed_xy, P.max_speed_xy, 0.0)
        m.step(pos, vel, extra, cmd, floor=floor, active=None, dt=0.05)
        worst = max(worst, np.abs(extra[:, X8State.PHI : X8State.THETA + 1]).max())
    assert worst <= TILT + TILT_TOL
    assert worst > TILT - 0.05  # the commands did drive it to the limit


def test_full_yaw_turn_tracked():
    """A yaw-rate command of 2 pi / 8 s for 8 s turns the UAV a full 2 pi (within
    0.02 rad), the yaw lagging its goal by under 0.2 rad, while hovering in place."""
    m = X8Model()
    pos, vel, extra = m.initial_state(1, 2.0)
    rate = 2 * math.pi / 8.0
    dt = 0.05
    unwrapped, prev, worst_lag = 0.0, 0.0, 0.0
    for i in range(int(12.0 / dt)):
        r_cmd = rate if i * dt < 8.0 else 0.0
        m.step(
            pos,
            vel,
            extra,
            np.array([[0.0, 0.0, 0.0, r_cmd]]),
            floor=np.zeros(1),
            active=None,
            dt=dt,
        )
        psi = extra[0, X8State.PSI]
        unwrapped += wrap_angle(psi - prev)
        prev = psi
        lag = abs(wrap_angle(extra[0, X8State.PSI_TARGET] - psi))
        worst_lag = max(worst_lag, lag)
    assert unwrapped == pytest.approx(2 * math.pi, abs=0.02)
    assert worst_lag < 0.2
    assert np.linalg.norm(pos[0] - (0.0, 0.0, 2.0)) < 0.05
