"""The X8 plant: equilibrium, integration accuracy, free fall, contact, guards, batching."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import iarc_gym  # noqa: F401  (registers the envs)
from iarc_gym.vehicle import X8Gains, X8Model, X8Params, X8Plant, X8State, make_uav_model
from iarc_gym.vehicle.x8 import hover_speed

W = slice(int(X8State.W1), int(X8State.W1) + 4)


def fly(model, cmd_fn, seconds, dt=0.1, altitude=2.0, record=None):
    """Fly one UAV from hover at ``altitude``; ``cmd_fn(t)`` gives the (3,) or (4,)
    velocity command. Returns (pos, vel, extra)."""
    pos, vel, extra = model.initial_state(1, altitude)
    floor = np.zeros(1)
    for i in range(int(round(seconds / dt))):
        model.step(
            pos,
            vel,
            extra,
            np.asarray(cmd_fn(i * dt), float)[None],
            floor=floor,
            active=None,
            dt=dt,
        )
        if record is not None:
            record(pos, vel, extra)
    return pos, vel, extra


def test_params_derivation():
    p = X8Params()
    assert p.mass == 2.56
    # hover thrust is 45% of full thrust: w_h = sqrt(0.45) w_max
    assert hover_speed(p) == pytest.approx(math.sqrt(0.45) * p.rotor_speed_max)
    assert hover_speed(p) == pytest.approx(math.sqrt(p.mass * p.gravity / (4 * p.k_f)))
    assert p.k_mo == pytest.approx(20.0)
    assert p.tilt_max == pytest.approx(math.pi / 8) and p.yaw_step_max == pytest.approx(math.pi / 8)
    assert p.rate_hz >= 200
    rec = p.record()
    assert rec.shape == (1,) and rec[0]["w_hover"] == pytest.approx(hover_speed(p))
    with pytest.raises(ValueError):
        X8Params(rate_hz=100.0)
    with pytest.raises(ValueError):
        X8Params(mass=float("nan"))
    with pytest.raises(ValueError):
        X8Params(rotor_speed_max=100.0)  # below the hover speed


def test_params_compose_plant_and_gains():
    p = X8Params(X8Plant(rate_hz=400.0), X8Gains(kp_yaw=1200.0))
    assert p == X8Params(rate_hz=400.0, kp_yaw=1200.0)
    assert p.plant == X8Plant(rate_hz=400.0) and p.gains == X8Gains(kp_yaw=1200.0)
    assert (p.rate_hz, p.kp_yaw, p.mass) == (400.0, 1200.0, X8Plant().mass)
    assert p.replace(mass=2.0).plant == X8Plant(rate_hz=400.0, mass=2.0)
    # every field of either part reads by name, and the kernels' record has them all
    rec = X8Params().record()[0]
    for part in (X8Plant(), X8Gains()):
        for name, value in vars(part).items():
            assert getattr(X8Params(), name) == value == rec[name]
    assert not set(vars(X8Plant())) & set(vars(X8Gains()))
    with pytest.raises(TypeError, match="no field kp_roll"):
        X8Params(kp_roll=1.0)
    with pytest.raises(TypeError, match="X8Plant"):
        X8Params(X8Gains())
    with pytest.raises(ValueError, match="rotor_speed_min"):
        X8Params(rotor_speed_min=X8Plant().rotor_speed_max)
    with pytest.raises(ValueError, match=r"X8Gains\.kd_yaw"):
        X8Gains(kd_yaw=0.0)
    with pytest.raises(ValueError, match=r"X8Plant\.rate_hz"):
        X8Plant(rate_hz=100.0)


def test_registry_and_reset():
    m = make_uav_model("x8")
    assert isinstance(m, X8Model) and m.name == "x8" and m.extra_size == len(X8State)
    pos, vel, extra = m.initial_state(3, 1.0)
    assert np.all(extra[:, W] == hover_speed(m.params))
    assert np.all(extra[:, : int(X8State.W1)] == 0.0)


def test_hover_equilibrium():
    m = X8Model()
    pos, vel, extra = fly(m, lambda t: (0.0, 0.0, 0.0), 10.0)
    assert np.linalg.norm(pos[0] - (0.0, 0.0, 2.0)) < 0.01
    assert np.abs(vel).max() < 1e-6
    assert np.allclose(extra[0, W], hover_speed(m.params))


def _manoeuvre(t):
    if t < 3.0:
        return (3.0, 1.0, 0.5)
    if t < 6.0:
        return (-2.0, 4.0, -0.5)
    return (0.0, 0.0, 0.0)


def test_halving_the_step_moves_a_flight_under_1cm():
    a = fly(X8Model(), _manoeuvre, 10.0)[0]
    b = fly(X8Model(X8Params(rate_hz=400.0)), _manoeuvre, 10.0)[0]
    assert np.linalg.norm(a - b) < 0.01


def test_top_speed_close_to_6():
    m = X8Model()
    cmd = np.array([[6.0, 0.0, 0.0]])
    speeds = []
    fly(m, lambda t: cmd[0], 8.0, record=lambda p, v, e: speeds.append(np.hypot(*v[0, :2])))
    # documented tolerance: within 1% of 6 m/s at the end, never more than 2% above it
    assert speeds[-1] == pytest.approx(6.0, rel=0.01)
    assert max(speeds) < 6.0 * 1.02


def test_climb_rate():
    m = X8Model()
    pos, vel, _ = fly(m, lambda t: (0.0, 0.0, 2.0), 4.0, altitude=1.0)
    assert vel[0, 2] == pytest.approx(2.0, rel=0.01)


def test_free_fall_at_g():
    m = X8Model()
    pos, vel, extra = m.initial_state(1, 5.0)
    extra[:, W] = 0.0  # motors stopped
    floor = np.zeros(1)
    dt, t = 0.05, 0.0
    for _ in range(10):
        m.step_rotor_speeds(pos, vel, extra, np.zeros((1, 4)), floor=floor, dt=dt)
        t += dt
    g = m.params.gravity
    assert vel[0, 2] == pytest.approx(-g * t, rel=1e-9)
    # semi-implicit Euler is first order: its error is g t h / 2 = 1.2 cm here
    assert pos[0, 2] == pytest.approx(5.0 - 0.5 * g * t * t, abs=0.015)
    assert np.all(pos[0, :2] == 0.0)


def test_rests_on_floor_without_sinking_or_drifting():
    m = X8Model()
    pos, vel, extra = m.initial_state(1, 0.0)
    pos[0, :2] = (1.0, -2.0)
    floor = np.full(1, 0.0)
    for cmd in ((0.0, 0.0, 0.0), (0.0, 0.0, -2.0)):
        for _ in range(50):
            m.step(pos, vel, extra, np.array([cmd]), floor=floor, active=None, dt=0.1)
            assert pos[0, 2] >= floor[0]
        assert pos[0, 2] == pytest.approx(0.0, abs=1e-9)
        assert np.array_equal(pos[0, :2], (1.0, -2.0))
        assert abs(vel[0, 2]) < 1e-9


def test_lands_and_takes_off():
    m = X8Model()
    pos, vel, extra = m.initial_state(1, 1.0)
    floor = np.full(1, 0.2)  # a robot's top plate under the UAV
    for _ in range(40):
        m.step(pos, vel, extra, np.array([[0.0, 0.0, -1.0]]), floor=floor, active=None, dt=0.1)
        assert pos[0, 2] >= 0.2
    assert pos[0, 2] == 0.2 and np.all(vel == 0.0)
    for _ in range(20):
        m.step(pos, vel, extra, np.array([[0.0, 0.0, 1.0]]), floor=floor, active=None, dt=0.1)
    assert pos[0, 2] > 1.0 and vel[0, 2] == pytest.approx(1.0, rel=0.05)


def test_open_loop_roll_sign():
    """Rotors 2 and 3 (left side) faster roll the UAV positive (right wing down)."""
    m = X8Model()
    pos, vel, extra = m.initial_state(1, 5.0)
    wh = hover_speed(m.params)
    ref = np.array([[wh - 5, wh + 5, wh + 5, wh - 5]])
    m.step_rotor_speeds(pos, vel, extra, ref, floor=np.zeros(1), dt=0.1)
    assert extra[0, X8State.P] > 0 and extra[0, X8State.PHI] > 0
    assert abs(extra[0, X8State.Q]) < 1e-9


def test_euler_singularity_guarded():
    m = X8Model()
    pos, vel, extra = m.initial_state(2, 5.0)
    extra[:, X8State.THETA] = (math.pi / 2, -math.pi / 2 + 1e-9)
    extra[:, X8State.Q] = 0.3
    extra[:, X8State.R] = 0.5
    m.step_rotor_speeds(pos, vel, extra, np.full((2, 4), 600.0), floor=np.zeros(2), dt=0.1)
    m.step(pos, vel, extra, np.zeros((2, 3)), floor=np.zeros(2), active=None, dt=0.1)
    assert np.isfinite(pos).all() and np.isfinite(vel).all() and np.isfinite(extra).all()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_commands_rejected(bad):
    m = X8Model()
    pos, vel, extra = m.initial_state(2, 1.0)
    before = (pos.copy(), vel.copy(), extra.copy())
    cmd3 = np.zeros((2, 3))
    cmd3[1, 2] = bad
    cmd4 = np.zeros((2, 4))
    cmd4[0, 1] = bad
    with pytest.raises(ValueError, match="NaN or inf"):
        m.step(pos, vel, extra, cmd3, floor=np.zeros(2), active=None, dt=0.1)
    with pytest.raises(ValueError, match="NaN or inf"):
        m.step_attitude(pos, vel, extra, cmd4, floor=np.zeros(2), dt=0.1)
    with pytest.raises(ValueError, match="NaN or inf"):
        m.step_rotor_speeds(pos, vel, extra, cmd4, floor=np.zeros(2), dt=0.1)
    for a, b in zip(before, (pos, vel, extra), strict=True):
        assert np.array_equal(a, b)


def _random_batch(b, k, seed):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.5, 2.5, (b, k, 3))
    vel = rng.uniform(-1, 1, (b, k, 3))
    extra = np.zeros((b, k, len(X8State)))
    extra[..., X8State.PHI : X8State.PSI + 1] = rng.uniform(-0.3, 0.3, (b, k, 3))
    extra[..., W] = 604.0
    cmd = rng.uniform(-6, 6, (b, k, 3))
    return pos, vel, extra, cmd


def test_parallel_equals_serial_and_batch_equals_singles():
    b, k = 300, 2
    pos, vel, extra, cmd = _random_batch(b, k, 0)
    floor = np.zeros((b, k))
    active = np.ones(b, np.bool_)
    active[::7] = False
    runs = []
    for threshold in (1, 10**9):  # parallel kernel, serial kernel
        m = X8Model(parallel_min_worlds=threshold)
        s = (pos.copy(), vel.copy(), extra.copy())
        for _ in range(5):
            m.step(*s, cmd, floor=floor, active=active, dt=0.1)
        runs.append(s)
    for a, c in zip(*runs, strict=True):
        assert np.array_equal(a, c)
    assert np.array_equal(runs[0][0][~active], pos[~active])
    m = X8Model()
    for i in (1, 50, 299):
        s = (pos[i : i + 1].copy(), vel[i : i + 1].copy(), extra[i : i + 1].copy())
        for _ in range(5):
            m.step(*s, cmd[i : i + 1], floor=floor[i : i + 1], active=active[i : i + 1], dt=0.1)
        for a, c in zip(s, runs[0], strict=True):
            assert np.array_equal(a[0], c[i])


def test_mission7a_with_x8_runs_and_passes_check_env():
    env = gym.make("iarc_gym/Mission7a-v0", uav_model="x8")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(200):
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and np.isfinite(r)
        if term or trunc:
            obs, _ = env.reset()
    s = env.unwrapped.task.state
    assert np.isfinite(s.uav_pos).all() and np.isfinite(s.uav_extra).all()
    assert (s.uav_pos[..., 2] >= s.uav_floor - 1e-12).all()
    with pytest.raises(ValueError):
        env.step(np.array([np.nan, 0, 0], np.float32))
    env.close()
