"""RealVehicleEnv over loopback against the simulated vehicle: spaces, a hardware-in-the-
loop episode that ends in a top touch, robots from a callback, pacing; and the opt-in
run against a real SITL."""

from __future__ import annotations

import os
import time

import gymnasium as gym
import numpy as np
import pytest
from mavlink_helpers import TIME_SCALE, patient_offboard, repeat_until, wait_until

import iarc_gym  # noqa: F401
from iarc_gym import agents
from iarc_gym.mavlink.real_env import RealVehicleEnv, arena_start
from iarc_gym.mavlink.safety import SafetyParams
from iarc_gym.mavlink.vehicle import LinkParams, MavlinkVehicle

POLICY = "pfpn" if "pfpn" in agents.names() else "greedy_touch"


@pytest.fixture
def hil_env(make_sim, connect):
    envs = []

    def make(personality="arducopter", **kw):
        sim = make_sim(personality)
        patient_offboard(sim)
        v = connect(sim, origin_enu=arena_start())
        env = RealVehicleEnv(v, time_scale=TIME_SCALE, **kw)
        envs.append(env)
        return sim, v, env

    yield make
    for e in envs:
        e.close()


def fly_until_touch(env, policy, obs, max_steps=400):
    info = {}
    for _ in range(max_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if info["touches"] >= 1 or terminated or truncated:
            break
    return info


def test_spaces_match_mission7a(hil_env):
    _, _, env = hil_env()
    ref = gym.make("iarc_gym/Mission7a-v0")
    assert env.action_space == ref.action_space
    assert env.observation_space == ref.observation_space
    ref.close()


def test_hil_episode_touches_a_virtual_target(hil_env, personality):
    # the policy object is built for, and first flies, the simulated Mission7a-v0
    sim_env = gym.make("iarc_gym/Mission7a-v0", uav_model="x8")
    policy = agents.make(POLICY, sim_env)
    sim_obs, _ = sim_env.reset(seed=0)
    for _ in range(5):
        sim_obs, *_ = sim_env.step(policy(sim_obs))
    sim_env.close()
    sim, v, env = hil_env(personality)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    np.testing.assert_allclose(env.world_state()["uav_pos"][:2], arena_start()[:2], atol=0.2)
    assert env.world_state()["uav_pos"][2] == pytest.approx(1.5, abs=0.12)
    info = fly_until_touch(env, policy, obs)
    assert info["touches"] >= 1, info
    assert info["safety_event"] is None  # (how many steps overran depends on the load)
    assert sim.armed and sim.flying
    env.close()  # lands and disarms
    assert not sim.armed and not v.telemetry.armed


def test_robots_from_a_callback(hil_env):
    n = iarc_gym.get_rules().n_targets
    calls = []

    def perceived(t):
        calls.append(t)
        pos = np.zeros((n, 2))
        pos[:, 0] = np.linspace(-5, 5, n)
        return {"target_pos": pos, "target_heading": np.full(n, np.pi / 2)}

    _, v, env = hil_env(robots=perceived)
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.zeros(3, np.float32))
    x = env.layout.slice(obs, "target_pos")[:, 0] * env.rules.half_size
    np.testing.assert_allclose(x, np.linspace(-5, 5, n), atol=1e-5)
    assert len(calls) == 2


def test_overruns_are_reported(hil_env):
    _, _, env = hil_env()
    obs, _ = env.reset(seed=0)
    obs, *_, info = env.step(np.zeros(3, np.float32))
    n = info["overruns"]  # 0 unless the machine was slow
    time.sleep(env.period_s * 1.5)  # a slow policy: this step begins half a period late
    obs, *_, info = env.step(np.zeros(3, np.float32))
    assert info["overrun_s"] >= 0.5 * env.period_s and info["overruns"] == n + 1


def test_safety_event_ends_the_episode(hil_env):
    sim, v, env = hil_env()
    obs, _ = env.reset(seed=0)
    sim.pilot_set_mode("LOITER")
    for _ in range(50):
        obs, r, terminated, truncated, info = env.step(np.zeros(3, np.float32))
        if terminated:
            break
    assert terminated and info["safety_event"] == "mode_changed"


def test_bad_arguments(make_sim, connect):
    v = connect(make_sim())
    with pytest.raises(TypeError):
        RealVehicleEnv("udpin:127.0.0.1:14550")
    with pytest.raises(ValueError):
        RealVehicleEnv(v, robots="camera")
    with pytest.raises(ValueError):
        RealVehicleEnv(v, time_scale=-1.0)


@pytest.mark.sitl
def test_sitl_flow():
    """The same flow against a real ArduPilot or PX4 SITL (IARC_GYM_SITL_URL, e.g.
    udpin:127.0.0.1:14550): connect, take off, move, land."""
    url = os.environ.get("IARC_GYM_SITL_URL")
    if not url:
        pytest.skip("set IARC_GYM_SITL_URL to the address of a running SITL")
    link = LinkParams(connect_timeout_s=30.0, takeoff_timeout_s=60.0, land_timeout_s=90.0)
    with MavlinkVehicle(url, allow_actuation=True, link=link, safety=SafetyParams()) as v:
        wait_until(
            lambda: not v.preflight_problems(),
            60.0,
            0.1,
            vehicle=v,
            what="the pre-arm checks to pass",
        )
        v.set_control_mode()
        v.arm()
        v.takeoff(1.5)
        start = v.telemetry.position_enu.copy()
        repeat_until(
            lambda: v.command_velocity([0.5, 0.0, 0.0]),
            lambda: v.telemetry.position_enu[0] - start[0] > 0.5,
            10.0,
            0.05,
            what="0.5 m east at 0.5 m/s",
        )
        v.land(wait=True)
        assert not v.telemetry.armed
