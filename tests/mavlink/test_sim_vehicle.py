"""The simulated vehicle's MAVLink behaviour, seen by a bare pymavlink ground station."""

from __future__ import annotations

import time

import numpy as np
import pytest
from mavlink_helpers import (
    DEADLINE,
    airborne,
    repeat_until,
    sim_time_after,
    stays_true,
    wait_until,
)

from iarc_gym.mavlink._deps import mavutil
from iarc_gym.mavlink.modes import px4_custom_mode
from iarc_gym.mavlink.sim_vehicle import SimVehicle

ACCEPTED, TEMP_REJECTED, UNSUPPORTED, FAILED = 0, 1, 3, 4


def test_bad_arguments():
    with pytest.raises(ValueError, match="personality"):
        SimVehicle(personality="inav", start=False)
    with pytest.raises(ValueError, match="time_scale"):
        SimVehicle(time_scale=0, start=False)


def test_step_runs_in_simulated_time_only_without_the_thread(make_sim):
    sim = SimVehicle(start=False)
    sim.step(50)
    assert sim.t == pytest.approx(50 * sim.p.physics_dt_s) and sim.error is None
    running = make_sim()
    with pytest.raises(RuntimeError, match="thread"):
        running.step()


@pytest.mark.parametrize(
    "personality, autopilot, custom_mode",
    [("arducopter", 3, 0), ("px4", 12, px4_custom_mode(3))],
)
def test_heartbeat_encoding(make_sim, gcs, personality, autopilot, custom_mode):
    g = gcs(make_sim(personality))
    hb = g.recv("HEARTBEAT", 2.0)
    assert hb.autopilot == autopilot and hb.type == 14 and hb.custom_mode == custom_mode
    assert hb.get_srcSystem() == 1 and not hb.base_mode & 128 and hb.base_mode & 1


def test_px4_modes_in_heartbeat(make_sim, gcs):
    sim = make_sim("px4")
    g = gcs(sim)
    assert g.command(176, 1, 4, 6).result == ACCEPTED  # AUTO.LAND: main 4, sub 6
    hb = g.recv("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode != px4_custom_mode(3))
    assert (hb.custom_mode >> 16) & 0xFF == 4 and (hb.custom_mode >> 24) & 0xFF == 6


def test_arming_needs_a_position(make_sim, gcs, personality):
    sim = make_sim(personality)
    sim.position_valid = False
    g = gcs(sim)
    assert g.command(400, 1).result == FAILED
    texts = [m.text for m in g.seen if m.get_type() == "STATUSTEXT"]
    assert any("Position" in t for t in texts)
    assert not sim.armed
    sim.position_valid = True
    assert g.command(400, 1).result == ACCEPTED and sim.armed
    hb = g.recv("HEARTBEAT", 2.0, cond=lambda m: m.base_mode & 128)
    assert hb is not None and hb.system_status == 4


def offboard_while_streaming(g, sim):
    """Ask for OFFBOARD while streaming setpoints, as a control loop does, until the
    vehicle is in it; the acks' results."""
    acks = []

    def ask():
        g.velocity()
        g.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)
        ack = g.recv("COMMAND_ACK", timeout=0.5, cond=lambda m: m.command == 176)
        acks.append(None if ack is None else ack.result)

    repeat_until(ask, lambda: sim.mode == "OFFBOARD", what="OFFBOARD")
    acks += [m.result for m in g.seen if m.get_type() == "COMMAND_ACK" and m.command == 176]
    return acks


def test_px4_offboard_needs_the_stream_first(make_sim, gcs):
    sim = make_sim("px4")
    g = gcs(sim)
    assert g.command(176, 1, 6).result == TEMP_REJECTED
    assert ACCEPTED in offboard_while_streaming(g, sim)
    # the stream stops: after COM_OF_LOSS_T, COM_OBL_RC_ACT 0 (Position)
    wait_until(lambda: sim.mode == "POSCTL", what="the offboard-loss failsafe")


def test_guided_timeout_stops_the_vehicle(make_sim, connect):
    sim = make_sim("arducopter")
    v = airborne(sim, connect)
    repeat_until(
        lambda: v.command_velocity([1.0, 0.0, 0.0]),
        lambda: sim.velocity_enu[0] > 0.9,
        what="1 m/s east",
    )
    v._in_control = False  # silence the adapter's watchdog: only the autopilot acts
    stays_true(
        lambda: sim.velocity_enu[0] > 0.8,
        until=sim_time_after(sim, 0.5 * sim.param("GUID_TIMEOUT")),
        what="obeying the last setpoint within GUID_TIMEOUT",
    )
    wait_until(lambda: abs(sim.velocity_enu[0]) < 0.1, vehicle=v)
    assert sim.mode == "GUIDED"


def test_takeoff_rules(make_sim, gcs):
    sim = make_sim("arducopter")
    g = gcs(sim)
    assert g.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == FAILED  # not armed
    assert g.command(400, 1).result == ACCEPTED
    assert g.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == FAILED  # not in GUIDED
    assert g.command(176, 1, 4).result == ACCEPTED
    assert g.command(22, 0, 0, 0, 0, 0, 0, 1.5).result == ACCEPTED
    wait_until(lambda: sim.position_enu[2] > 1.4)
    assert g.command(400, 0).result == FAILED  # no disarm in flight


def test_disarms_without_takeoff(make_sim, gcs):
    sim = make_sim("arducopter")
    sim.param_table["DISARM_DELAY"] = (2, 6)
    g = gcs(sim)
    assert g.command(400, 1).result == ACCEPTED
    wait_until(lambda: not sim.armed)
    assert "Disarming: no takeoff" in sim.statustext


def test_telemetry_at_the_requested_interval(make_sim, gcs, personality):
    sim = make_sim(personality)
    g = gcs(sim)
    assert g.command(511, 32, 1e6 / 10.0).result == ACCEPTED  # 10 Hz of vehicle time
    assert g.command(511, 30, -1).result == ACCEPTED  # ATTITUDE off
    off_ms = sim.t * 1000.0  # at or after the vehicle took it
    # LOCAL_POSITION_NED 0.1 s apart in the vehicle's time (one 20 ms tick of slack)
    assert g.interval_s("LOCAL_POSITION_NED") == pytest.approx(0.1, abs=0.021)
    atts = [m for m in g.seen if m.get_type() == "ATTITUDE" and m.time_boot_ms > off_ms]
    assert atts == []  # none sent since


def test_unknown_command_is_unsupported(make_sim, gcs):
    g = gcs(make_sim())
    assert g.command(31000).result == UNSUPPORTED
    assert g.command(512, 148).result == ACCEPTED
    assert any(m.get_type() == "AUTOPILOT_VERSION" for m in g.seen)  # sent before the ACK


def test_no_failsafe_before_a_ground_station(make_sim):
    sim = make_sim("arducopter")
    sim.armed, sim.mode = True, "GUIDED"  # armed by a pilot, no ground station ever
    stays_true(
        lambda: sim.mode == "GUIDED",
        until=sim_time_after(sim, 1.5 * sim.param("FS_GCS_TIMEOUT")),
        what="no GCS failsafe",
    )


def test_pymavlink_ground_station_helpers(make_sim, personality):
    """What MAVProxy-style tools call: pymavlink's own mode, arm and parameter helpers
    (param_fetch_all, as the thesis' appendix C fetch), with the vehicle sending to a ground
    station that listens (udpout, as SITL does)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    gcs = mavutil().mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=255, source_component=190
    )
    try:
        sim = make_sim(personality)
        sim.stop()
        sim.url = f"udpout:127.0.0.1:{port}"
        sim.start()
        assert gcs.wait_heartbeat(timeout=DEADLINE) is not None
        gcs.mav.heartbeat_send(6, 8, 0, 0, 4)
        mode = "GUIDED" if personality == "arducopter" else "POSCTL"
        assert mode in gcs.mode_mapping()
        gcs.set_mode(mode if personality == "arducopter" else "LAND")
        expect = "GUIDED" if personality == "arducopter" else "AUTO.LAND"
        wait_until(lambda: sim.mode == expect)
        gcs.arducopter_arm()
        wait_until(lambda: sim.armed)
        gcs.param_fetch_all()
        end = time.monotonic() + DEADLINE
        while len(gcs.params) < len(sim.param_table) and time.monotonic() < end:
            gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.1)
        assert set(gcs.params) == set(sim.param_table)
    finally:
        gcs.close()


def test_arducopter_does_not_arm_in_land_or_rtl(make_sim, gcs):
    sim = make_sim("arducopter")
    g = gcs(sim)
    wait_until(lambda: sim.position_valid)
    for mode in ("LAND", "RTL"):
        sim.pilot_set_mode(mode)
        ack = g.command(400, 1.0)
        assert ack is not None and ack.result == 4 and not sim.armed  # FAILED
        assert "Arm: Mode not armable" in sim.statustext
    sim.pilot_set_mode("GUIDED")
    ack = g.command(400, 1.0)
    assert ack is not None and ack.result == 0 and sim.armed


def test_autopilot_version_reports_a_release_and_only_what_it_honours(make_sim, gcs, personality):
    sim = make_sim(personality)
    g = gcs(sim)
    g.command(520, 1.0)
    v = next((m for m in g.seen if m.get_type() == "AUTOPILOT_VERSION"), None)
    v = v or g.recv("AUTOPILOT_VERSION")
    assert (
        v is not None and v.flight_sw_version >> 24 in (1, 4) and v.flight_sw_version & 0xFF == 255
    )
    assert v.capabilities & 128 and v.capabilities & 256  # LOCAL_NED and GLOBAL_INT setpoints
    assert v.capabilities & 4 and v.capabilities & 16384  # MISSION_INT, MISSION_FENCE
    assert not v.capabilities & 32  # no MAVFTP (answered with a NAK)


def test_rtl_climbs_flies_home_and_lands_there(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=20.0)
    g = gcs(sim)
    wait_until(lambda: sim.position_valid)
    with sim._lock:  # airborne 4 m from home at 1 m
        sim.armed, sim.flying = True, True
        sim._armed_since = sim.t
        sim._pos[0, 0] = (4.0, -3.0, 1.0)
        sim._enter_mode("GUIDED" if personality == "arducopter" else "AUTO.LOITER")
        sim._hold = sim.position_enu
    sim.pilot_set_mode("RTL" if personality == "arducopter" else "AUTO.RTL")
    top = [0.0]

    def landed():
        top[0] = max(top[0], sim.position_enu[2])
        g.heartbeat()
        return not sim.armed

    wait_until(landed, what="the landing at home")
    assert top[0] > 2.8  # it climbed to the return altitude first
    assert np.linalg.norm(sim.position_enu[:2]) < 0.5 and sim.position_enu[2] < 0.1


def test_px4_offboard_needs_only_a_recent_setpoint(make_sim, gcs):
    sim = make_sim("px4", time_scale=20.0)
    g = gcs(sim)
    results = []

    def one_setpoint_then_ask():
        # one setpoint: PX4's offboard check wants one within COM_OF_LOSS_T (a loaded
        # machine may take longer than that between the two: then again)
        n = sim.setpoints_received
        g.velocity()
        wait_until(lambda: sim.setpoints_received == n + 1, what="the setpoint")
        results.append(g.command(176, 1, 6).result)
        return results[-1] == ACCEPTED

    wait_until(one_setpoint_then_ask, interval=0.0, what="OFFBOARD after one setpoint")
    assert set(results) <= {ACCEPTED, TEMP_REJECTED}
    wait_until(lambda: sim.mode == "POSCTL", what="the loss of the stream")  # then it is lost
    wait_until(sim_time_after(sim, 0.5), what="0.5 s")
    assert g.command(176, 1, 6).result == TEMP_REJECTED  # nothing recent any more
