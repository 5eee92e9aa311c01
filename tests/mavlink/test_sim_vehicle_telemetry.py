"""Telemetry and small protocols of the simulated vehicle, as each autopilot sends them:
default streams, HOME_POSITION, EXTENDED_SYS_STATE, GPS_RAW_INT, BATTERY_STATUS,
ATTITUDE_QUATERNION, SYSTEM_TIME, VFR_HUD, SYS_STATUS bits, TIMESYNC, MAVFTP, the
not-ready period after boot."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from mavlink_helpers import TIME_SCALE, put_in_flight, sim_time_after, wait_until

from iarc_gym.mavlink.sim_vehicle import SimVehicleParams

FAST = 20.0
PREARM = 268435456
DEFAULT_STREAMS = {
    "arducopter": {
        "SYS_STATUS",
        "GPS_RAW_INT",
        "MISSION_CURRENT",
        "LOCAL_POSITION_NED",
        "GLOBAL_POSITION_INT",
        "ATTITUDE",
        "VFR_HUD",
        "SYSTEM_TIME",
        "BATTERY_STATUS",
    },
    "px4": {
        "SYS_STATUS",
        "ATTITUDE",
        "ATTITUDE_QUATERNION",
        "LOCAL_POSITION_NED",
        "GLOBAL_POSITION_INT",
        "GPS_RAW_INT",
        "VFR_HUD",
        "BATTERY_STATUS",
        "HOME_POSITION",
        "EXTENDED_SYS_STATE",
    },
}


def listen_until(g, done):
    """The message types received until ``done(types)`` holds (a generous deadline)."""
    types = set()

    def more():
        m = g.conn.recv_match(blocking=True, timeout=0.05)
        if m is not None:
            g.seen.append(m)
            types.add(m.get_type())
        return done(types)

    wait_until(more, interval=0.0, what="the streams")
    return types


def request(g, name, msg_id, cond=lambda m: True):
    """REQUEST_MESSAGE ``msg_id``; the message ``name`` that answers it."""
    g.mav.command_long_send(1, 1, 512, 0, msg_id, 0, 0, 0, 0, 0, 0)
    m = g.recv(name, cond=cond)
    assert m is not None, f"no {name}"
    return m


def test_default_streams_reach_a_listening_ground_station(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    listen_until(g, lambda types: DEFAULT_STREAMS[personality] <= types)
    if personality == "px4":  # 15 Hz attitude, 1 Hz local position (the vehicle's time)
        assert g.interval_s("ATTITUDE") == pytest.approx(1 / 15, abs=0.021)
        assert g.interval_s("LOCAL_POSITION_NED", n=3) == pytest.approx(1.0, abs=0.021)


def test_arducopter_streams_follow_their_sr0_parameters(make_sim, gcs):
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    g.mav.param_set_send(1, 1, b"SR0_EXTRA1", 0.0, 6)  # ATTITUDE off
    assert g.recv("PARAM_VALUE", cond=lambda m: m.param_id == "SR0_EXTRA1") is not None
    off_ms = sim.t * 1000.0  # at or after the vehicle took it
    # 2 s of the vehicle's time later (by the stamps of its position stream): no ATTITUDE
    g.recv("GLOBAL_POSITION_INT", cond=lambda m: m.time_boot_ms > off_ms + 2000.0)
    assert not [m for m in g.seen if m.get_type() == "ATTITUDE" and m.time_boot_ms > off_ms]
    g.mav.request_data_stream_send(1, 1, 10, 5, 1)  # EXTRA1 at 5 Hz, as ArduPilot: SR0_EXTRA1
    wait_until(lambda: sim.param("SR0_EXTRA1") == 5, what="SR0_EXTRA1 = 5")
    assert g.interval_s("ATTITUDE") == pytest.approx(0.2, abs=0.021)


def test_requested_messages_describe_the_vehicle(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    home = request(g, "HOME_POSITION", 242)
    lat, lon, alt = sim.origin.to_geodetic((0.0, 0.0, 0.0))
    assert home.latitude == round(lat * 1e7) and home.altitude == int(alt * 1000)
    assert request(g, "EXTENDED_SYS_STATE", 245).landed_state == 1  # on the ground
    gps = request(g, "GPS_RAW_INT", 24)
    assert gps.fix_type == 3 and gps.satellites_visible == 12 and gps.lat == round(lat * 1e7)
    bat = request(g, "BATTERY_STATUS", 147)
    assert all(abs(v - (16800 - 10) / 4) <= 1 for v in bat.voltages[:4])  # 4 cells, sag
    assert bat.voltages[4:] == [65535] * 6
    assert bat.battery_remaining == 100 and bat.current_battery == 50  # 0.5 A disarmed
    q = request(g, "ATTITUDE_QUATERNION", 31)
    assert math.hypot(q.q1, q.q2, q.q3, q.q4) == pytest.approx(1.0, abs=1e-6)
    att = request(g, "ATTITUDE", 30)
    assert 2 * math.atan2(q.q4, q.q1) == pytest.approx(att.yaw, abs=1e-5)  # level: yaw only
    t = request(g, "SYSTEM_TIME", 2)
    assert abs(t.time_unix_usec / 1e6 - time.time()) < 60 and t.time_boot_ms > 0
    hud = request(g, "VFR_HUD", 74)
    assert hud.alt == pytest.approx(sim.p.home_alt_m) and hud.throttle == 0
    assert hud.heading == 90  # ENU yaw 0: facing east
    st = request(g, "SYS_STATUS", 1)
    assert st.onboard_control_sensors_present & PREARM
    assert st.onboard_control_sensors_health == st.onboard_control_sensors_present
    assert st.voltage_battery == 16800 - 10  # 0.5 A through 0.02 Ohm


def test_landed_state_follows_the_flight(make_sim, gcs):
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    assert g.command(176, 1, 4).result == 0 and g.command(400, 1).result == 0
    assert g.command(22, 0, 0, 0, 0, 0, 0, 1.0).result == 0
    assert request(g, "EXTENDED_SYS_STATE", 245).landed_state == 3  # taking off
    wait_until(lambda: sim.landed_state() == 2, what="in the air")
    assert request(g, "EXTENDED_SYS_STATE", 245).landed_state == 2
    assert g.command(176, 1, 9).result == 0  # LAND
    assert request(g, "EXTENDED_SYS_STATE", 245).landed_state == 4
    wait_until(lambda: not sim.armed, what="the landing")
    assert request(g, "EXTENDED_SYS_STATE", 245).landed_state == 1


def test_battery_drains_faster_in_flight(make_sim, gcs):
    sim = make_sim("px4", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "AUTO.LOITER")
    wait_until(sim_time_after(sim, 2.0), what="2 s of hover")
    bat = request(g, "BATTERY_STATUS", 147)
    hover = sim.battery.hover_current_a
    assert bat.current_battery == pytest.approx(hover * 100, rel=0.1)
    assert bat.current_consumed > 0 and sim.battery_percent < 100.0
    assert 0 < bat.time_remaining < sim.battery.capacity_mah * 3.6 / (0.9 * hover)
    st = request(g, "SYS_STATUS", 1)
    assert st.voltage_battery < 16800 - 600  # the pack sags under the hover current


def test_timesync_answers_requests_only(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    g.mav.timesync_send(0, 123456789)
    m = g.recv("TIMESYNC")
    assert m is not None and m.ts1 == 123456789
    assert abs(m.tc1 / 1e9 - sim.t) < 1.0  # the vehicle's boot time, ns
    g.mav.timesync_send(5, 42)  # an answer, not a request: not answered
    assert g.nothing_before(
        "TIMESYNC",
        lambda m: m.ts1 == 42,
        probe=lambda: g.mav.timesync_send(0, 777),
        answer=lambda m: m.get_type() == "TIMESYNC" and m.ts1 == 777,
    )


def test_mavftp_is_answered_with_a_nak(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    payload = [0] * 251
    payload[0], payload[3] = 7, 4  # seq 7, OpenFileRO
    g.mav.file_transfer_protocol_send(0, 1, 1, payload)
    m = g.recv("FILE_TRANSFER_PROTOCOL")
    assert m is not None
    assert m.payload[3] == 129 and m.payload[5] == 4 and m.payload[12] == 10  # NAK, not found
    assert m.payload[0] == 8 and sim.error is None


def test_not_ready_after_boot(make_sim, gcs, personality):
    params = SimVehicleParams(not_ready_s=2.0)
    sim = make_sim(personality, time_scale=4.0, params=params, ready=False)
    g = gcs(sim)
    ack = g.command(400, 1)
    assert ack.result == 2 and not sim.armed  # DENIED, with a STATUSTEXT sent before it
    assert any("not ready" in t for t in g.texts())
    st = request(g, "SYS_STATUS", 1)
    assert not st.onboard_control_sensors_health & PREARM
    assert request(g, "GPS_RAW_INT", 24).fix_type < 3
    wait_until(lambda: sim.t > 2.0, what="the end of the not-ready period")
    assert g.command(400, 1).result == 0 and sim.armed
    assert np.isfinite(sim.position_enu).all()


def test_arducopter_reports_its_fence_in_sys_status(make_sim, gcs):
    """ArduCopter's MAV_SYS_STATUS_GEOFENCE bit: present, enabled with FENCE_ENABLE,
    healthy until a breach (MAVProxy reads a missing health bit as "fence breach")."""
    geofence = 1 << 20
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    st = request(g, "SYS_STATUS", 1)
    assert st.onboard_control_sensors_present & geofence
    assert st.onboard_control_sensors_enabled & geofence
    assert st.onboard_control_sensors_health & geofence
    with sim._lock:
        sim._fence_breached = True
    st = request(g, "SYS_STATUS", 1, cond=lambda m: not m.onboard_control_sensors_health & geofence)
    assert st.onboard_control_sensors_enabled & geofence
    with sim._lock:
        sim._fence_breached = False
        sim.param_table["FENCE_ENABLE"] = (0, 6)
    st = request(
        g, "SYS_STATUS", 1, cond=lambda m: not m.onboard_control_sensors_enabled & geofence
    )
    assert st.onboard_control_sensors_present & geofence


def test_px4_sys_status_has_no_fence_bit(make_sim, gcs):
    sim = make_sim("px4", time_scale=FAST)
    st = request(gcs(sim), "SYS_STATUS", 1)
    assert not st.onboard_control_sensors_present & (1 << 20)


def test_arducopter_sends_quaternion_landed_state_and_home_when_asked(make_sim, gcs):
    """As ArduCopter: ATTITUDE_QUATERNION, EXTENDED_SYS_STATE and HOME_POSITION are in
    none of its streams; SET_MESSAGE_INTERVAL streams them (what MAVSDK's set_rate_*
    sends)."""
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    start_ms = sim.t * 1000.0
    g.recv("GLOBAL_POSITION_INT", cond=lambda m: m.time_boot_ms > start_ms + 3000.0)
    asked = {"ATTITUDE_QUATERNION", "EXTENDED_SYS_STATE", "HOME_POSITION"}
    assert not asked & {m.get_type() for m in g.seen}  # 3 s of its streams without them
    for msg_id in (31, 245, 242):
        assert g.command(511, msg_id, 2e5).result == 0  # every 0.2 s
    assert g.interval_s("ATTITUDE_QUATERNION") == pytest.approx(0.2, abs=0.021)
    states = [g.recv("EXTENDED_SYS_STATE") for _ in range(3)]
    assert all(m is not None and m.landed_state == 1 for m in states)
    assert all(g.recv("HOME_POSITION") is not None for _ in range(3))


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_home_position_is_announced_when_home_is_set(make_sim, gcs, personality):
    """HOME_POSITION comes unasked once there is a position after boot and again at
    arming (as ArduPilot's AP_AHRS::set_home and PX4 announce a new home)."""
    # At the suite's time scale, and reading the link while it waits: a ground station
    # that falls behind a faster vehicle's telemetry loses datagrams, the acks among them
    params = SimVehicleParams(not_ready_s=5.0)  # 1 s of wall time to set up
    sim = make_sim(personality, time_scale=TIME_SCALE, params=params, ready=False)
    sim.position_valid = False  # no position yet: no home
    g = gcs(sim)
    ready = g.recv("HEARTBEAT", cond=lambda m: sim.t > params.not_ready_s)
    assert ready is not None, "the not-ready period did not end"
    if personality == "arducopter":  # PX4 streams it anyway: only ArduPilot's is unasked
        assert g.nothing_before(
            "HOME_POSITION",
            lambda m: True,
            probe=lambda: g.mav.command_long_send(1, 1, 520, 0, 1, 0, 0, 0, 0, 0, 0),
            answer=lambda m: m.get_type() == "COMMAND_ACK" and m.command == 520,
        )
    sim.position_valid = True
    home = g.recv("HOME_POSITION")
    assert home is not None and not any(c == 512 for c, _ in sim.commands)  # not asked
    with sim._lock:
        sim._pos[0, 0] = (1.0, 2.0, 0.0)  # moved while disarmed: home is where it arms
    assert g.command(400, 1).result == 0
    lat, lon, _ = sim.origin.to_geodetic((2.0, 1.0, 0.0))  # north, east

    def there(m):
        return m.get_type() == "HOME_POSITION" and m.latitude == round(lat * 1e7)

    # sent before the ack (the ack's wait kept it) or after it
    moved = next(filter(there, g.seen), None) or g.recv("HOME_POSITION", cond=there)
    assert moved is not None and moved.longitude == round(lon * 1e7)
