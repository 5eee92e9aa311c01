"""Each rule of the safety layer, alone (pure functions) and end to end."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from conftest import SAFETY
from mavlink_helpers import (
    TIME_SCALE,
    airborne,
    repeat_until,
    stays_true,
    wait_until,
)

from iarc_gym.mavlink.modes import FORCE_ARM_MAGIC
from iarc_gym.mavlink.safety import (
    ActuationDisabled,
    SafetyError,
    SafetyEvent,
    SafetyParams,
    check_link,
    clamp_command,
    geofence_breach,
    is_loopback,
)
from iarc_gym.mavlink.vehicle import ArmingError, MavlinkVehicle

ARM = 400


# ---------------------------------------------------------------- pure rules
def test_clamps():
    p = SafetyParams(max_speed_xy=2.0, max_climb_rate=1.0, max_yaw_rate=0.5, max_delta_speed=10)
    c = clamp_command([6.0, 8.0, -5.0, 3.0], None, p)
    assert np.hypot(c[0], c[1]) == pytest.approx(2.0)
    assert c[0] / c[1] == pytest.approx(0.75)
    assert c[2] == -1.0 and c[3] == 0.5
    slow = SafetyParams(max_delta_speed=0.5, max_delta_yaw_rate=0.1)
    c = clamp_command([2.0, 0.0, 1.0], np.zeros(4), slow)
    np.testing.assert_allclose(c, [0.5, 0.0, 0.5, 0.0])
    c2 = clamp_command([2.0, 0.0, 1.0], c, slow)
    np.testing.assert_allclose(c2, [1.0, 0.0, 1.0, 0.0])
    with pytest.raises(ValueError):
        clamp_command([np.nan, 0, 0], None, slow)
    with pytest.raises(ValueError):
        clamp_command([1, 2], None, slow)
    with pytest.raises(ValueError):
        SafetyParams(max_speed_xy=-1.0)
    with pytest.raises(ValueError):
        SafetyParams().scaled(0)


def test_geofence_function():
    p = SafetyParams()
    assert geofence_breach([0, 0, 1.5], p) is None
    assert geofence_breach([10.9, -10.9, 2.9], p) is None
    assert "outside" in geofence_breach([11.2, 0, 1], p)
    assert "ceiling" in geofence_breach([0, 0, 3.1], p)


def test_loopback_rules():
    assert is_loopback("udpin:127.0.0.1:14550") and is_loopback("udpout:localhost:1")
    assert is_loopback("tcp:127.0.0.1:5760")
    for url in ("udpin:0.0.0.0:14550", "udpout:10.0.0.2:14550", "/dev/ttyUSB0", "COM3"):
        assert not is_loopback(url)
    check_link("/dev/ttyUSB0", allow_actuation=False, allow_non_loopback=False)
    check_link("/dev/ttyUSB0", allow_actuation=True, allow_non_loopback=True)
    with pytest.raises(TypeError):
        is_loopback(None)


# ---------------------------------------------------------------- end to end
def test_non_loopback_refused():
    for url in ("udpout:192.0.2.1:14550", "/dev/ttyUSB0", "udpin:0.0.0.0:14550"):
        with pytest.raises(SafetyError, match="allow_non_loopback"):
            MavlinkVehicle(url, allow_actuation=True)


def test_no_actuation_without_flag(make_sim, connect):
    sim = make_sim()
    v = connect(sim, allow_actuation=False)
    for call in (v.set_control_mode, v.arm, v.disarm, lambda: v.takeoff(1.0)):
        with pytest.raises(ActuationDisabled):
            call()
    with pytest.raises(ActuationDisabled):
        v.command_velocity([1.0, 0.0, 0.0])
    with pytest.raises(ActuationDisabled):
        v.set_param("GUID_TIMEOUT", 1.0)
    assert v.get_param("GUID_TIMEOUT") == 3.0  # reading is allowed
    assert not any(c == ARM for c, _ in sim.commands) and not sim.armed


def test_force_arm_never_sent(make_sim, connect, personality, monkeypatch):
    sim = make_sim(personality)
    v = connect(sim)
    v.set_control_mode()
    sim.position_valid = False  # the autopilot would refuse; forcing would get past it
    no_position = "no valid local position (LOCAL_POSITION_NED)"
    wait_until(
        lambda: no_position in v.preflight_problems(),
        vehicle=v,
        what="the adapter to see the position go stale",
    )
    with pytest.raises(ArmingError):
        v.arm()  # the adapter's own check: no valid local position
    monkeypatch.setattr(v, "preflight_problems", lambda: [])  # the adapter's checks fooled
    with pytest.raises(ArmingError, match="refused"):
        v.arm()  # the autopilot's check still refuses: no retry with force
    monkeypatch.undo()
    assert not sim.armed
    sim.position_valid = True
    wait_until(lambda: not v.preflight_problems(), vehicle=v)
    v.arm()
    v.disarm()
    arms = [p for c, p in sim.commands if c == ARM]
    assert arms and all(int(round(p[1])) != FORCE_ARM_MAGIC for p in arms)


def test_low_battery_blocks_arming(make_sim, connect):
    sim = make_sim()
    v = connect(sim)
    v.set_control_mode()
    sim.battery_percent = 10.0
    wait_until(lambda: v.telemetry.battery_percent == 10.0, vehicle=v)
    with pytest.raises(ArmingError, match="battery"):
        v.arm()
    assert not any(c == ARM for c, _ in sim.commands)


def test_geofence_holds_then_lands(make_sim, connect, personality):
    sim = make_sim(personality)
    fence = replace(SAFETY, fence_half_size=1.0, fence_margin=0.2, fence_hold_s=1.0)
    v = airborne(sim, connect, safety=fence)
    at_halt = []

    def halted():
        if v.halted is not None:
            at_halt.append(sim.position_enu[0])
        return v.halted is not None

    repeat_until(
        lambda: v.command_velocity([1.0, 0.0, 0.0]),
        halted,
        what="a safety event while flying east",
    )
    assert v.halted is SafetyEvent.GEOFENCE
    assert at_halt[0] > 1.2  # beyond the fence (the reported position, then the layer)
    assert v.command_velocity([1.0, 0.0, 0.0]) is None  # commands no longer pass
    wait_until(lambda: np.allclose(sim.last_setpoint_enu, 0.0), vehicle=v)  # hold
    land = "LAND" if personality == "arducopter" else "AUTO.LAND"
    wait_until(lambda: sim.mode == land, vehicle=v)
    wait_until(lambda: not sim.armed, vehicle=v)
    assert sim.position_enu[0] < at_halt[0] + 0.6  # stopped soon after the halt
    assert [e for _, e, _ in v.events] == [SafetyEvent.GEOFENCE]


def test_ceiling_is_part_of_the_fence(make_sim, connect):
    sim = make_sim()
    v = airborne(sim, connect, safety=replace(SAFETY, fence_ceiling=2.0), altitude=1.5)
    repeat_until(
        lambda: v.command_velocity([0.0, 0.0, 1.0]),
        lambda: v.halted is not None,
        what="a safety event while climbing",
    )
    assert v.halted is SafetyEvent.GEOFENCE
    wait_until(lambda: sim.mode == "LAND", vehicle=v)


def test_stalled_policy_triggers_the_watchdog(make_sim, connect, personality):
    sim = make_sim(personality)
    v = airborne(sim, connect, safety=SafetyParams())  # the default watchdog
    sent = []

    def command():
        sent.append(time.monotonic())
        v.command_velocity([1.0, 0.0, 0.0])

    repeat_until(command, lambda: sim.last_setpoint_enu[0] > 0.5, what="the setpoints to arrive")
    # the policy stalls: no more commands
    wait_until(lambda: v.halted is not None)
    assert v.halted is SafetyEvent.WATCHDOG
    assert time.monotonic() - sent[-1] >= SafetyParams().watchdog_s / TIME_SCALE  # not early
    wait_until(lambda: np.allclose(sim.last_setpoint_enu, 0.0))  # zero velocity
    land = "LAND" if personality == "arducopter" else "AUTO.LAND"
    wait_until(lambda: sim.mode == land)
    wait_until(lambda: not sim.armed, vehicle=v)


def test_mode_taken_over_stops_commanding(make_sim, connect, personality):
    sim = make_sim(personality)
    v = airborne(sim, connect)
    v.command_velocity([0.5, 0.0, 0.0])
    sim.pilot_set_mode("LOITER" if personality == "arducopter" else "POSCTL")
    wait_until(lambda: v.halted is not None, vehicle=v)
    assert v.halted is SafetyEvent.MODE_CHANGED
    n = sim.setpoints_received

    def refused():
        assert v.command_velocity([0.5, 0.0, 0.0]) is None
        return True

    # the control loop keeps calling for 0.3 s: nothing more is sent
    end = time.monotonic() + 0.3
    stays_true(
        lambda: refused() and sim.setpoints_received == n,
        until=lambda: time.monotonic() >= end,
        interval=0.02,
        what="no setpoint after the takeover",
    )
    assert sim.mode in ("LOITER", "POSCTL")  # and the adapter did not take it back


def test_lost_link_is_reported_and_the_vehicle_lands(make_sim, connect, personality):
    sim = make_sim(personality)
    if personality == "px4":
        sim.param_table["COM_DL_LOSS_T"] = (5, 6)
    v = airborne(sim, connect, safety=replace(SAFETY, link_timeout_s=5.0))  # the default
    v.command_velocity([0.0, 0.0, 0.0])
    sim.link_up = False  # the radio goes silent both ways
    # the control loop keeps running
    repeat_until(
        lambda: v.command_velocity([0.0, 0.0, 0.0]),
        lambda: v.halted is not None,
        what="a safety event once the link is down",
    )
    assert v.halted is SafetyEvent.LINK_LOST and not v.link_ok
    assert v.command_velocity([0.0, 0.0, 0.0]) is None
    land = "LAND" if personality == "arducopter" else "AUTO.LAND"
    wait_until(lambda: sim.mode == land)  # the autopilot's failsafe
    wait_until(lambda: not sim.armed)
