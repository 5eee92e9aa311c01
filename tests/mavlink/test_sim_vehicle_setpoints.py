"""Guided setpoints and commands with a position, sent to the simulated vehicle by a bare
pymavlink ground station: SET_POSITION_TARGET_LOCAL_NED and _GLOBAL_INT, SET_ATTITUDE_TARGET,
DO_REPOSITION and NAV_TAKEOFF over COMMAND_INT."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from mavlink_helpers import DEADLINE, put_in_flight, wait_until

from iarc_gym.mavlink.frames import quaternion_from_euler

FAST = 20.0  # simulated seconds per wall second
POS_ONLY, POS_YAW, VEL_ONLY = 0b110111111000, 0b100111111000, 0b110111000111
ACCEPTED, DENIED, FAILED = 0, 2, 4


def control(personality):
    return "GUIDED" if personality == "arducopter" else "OFFBOARD"


def streaming(send, until, timeout=DEADLINE, period=0.01):
    """Send ``send()`` every ``period`` wall s (PX4 wants a stream) until ``until()``."""
    return wait_until(lambda: until() or send(), timeout=timeout, interval=period, what=until)


def near(sim, enu, tol=0.1):
    return lambda: np.linalg.norm(sim.position_enu - np.asarray(enu)) < tol


def test_local_position_target_flies_there(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, control(personality))
    n0 = sim.setpoints_received

    def send():
        g.mav.set_position_target_local_ned_send(
            0, 1, 1, 1, POS_ONLY, 2.0, -1.0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0
        )

    send()
    streaming(send, near(sim, (-1.0, 2.0, 2.0)))  # NED (2, -1, -2) is ENU (-1, 2, 2)
    assert sim.setpoints_received > n0 and sim.mode == control(personality)
    assert sim.target is not None and sim.target.has_position


def test_body_offset_position_and_yaw_on_arducopter(make_sim, gcs):
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "GUIDED", (1.0, 1.0, 1.5))  # heading east (ENU yaw 0)
    # 2 m ahead of the vehicle, turning to face north (90 deg left: yaw -pi/2 relative)
    g.mav.set_position_target_local_ned_send(
        0, 1, 1, 9, POS_YAW, 2.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, -math.pi / 2, 0
    )
    wait_until(near(sim, (3.0, 1.0, 1.5)), what="2 m ahead")
    wait_until(lambda: abs(sim._extra[0, 0, 2] - math.pi / 2) < 0.05, what="facing north")


def test_velocity_in_body_frame_follows_the_heading(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, control(personality))
    with sim._lock:
        sim._extra[0, 0, 2] = sim._extra[0, 0, 10] = math.pi / 2  # facing north (ENU)

    def send():
        g.mav.set_position_target_local_ned_send(
            0, 1, 1, 8, VEL_ONLY, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0
        )

    streaming(send, lambda: sim.velocity_enu[1] > 0.8)  # forward is north
    assert abs(sim.velocity_enu[0]) < 0.2


def test_global_int_target_is_relative_to_home(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, control(personality))
    lat, lon, _ = sim.origin.to_geodetic((3.0, -2.0, 0.0))  # 3 m north, 2 m west

    def send():
        g.mav.set_position_target_global_int_send(
            0, 1, 1, 6, POS_ONLY, round(lat * 1e7), round(lon * 1e7), 2.5, 0, 0, 0, 0, 0, 0, 0, 0
        )

    send()
    streaming(send, near(sim, (-2.0, 3.0, 2.5), tol=0.15))


@pytest.mark.parametrize(
    "personality, frame, mask",
    [("arducopter", 5, VEL_ONLY), ("arducopter", 1, 0xFFFF), ("px4", 7, POS_ONLY)],
)
def test_a_setpoint_it_cannot_read_is_dropped_with_a_statustext(
    make_sim, gcs, personality, frame, mask
):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, control(personality))
    n0 = sim.setpoints_received
    g.mav.set_position_target_local_ned_send(0, 1, 1, frame, mask, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0)
    assert g.recv("STATUSTEXT", cond=lambda m: "setpoint dropped" in m.text) is not None
    assert sim.setpoints_received == n0 and sim.target is None and sim.error is None


def test_reposition_over_command_long_and_int(make_sim, gcs):
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "LOITER")
    lat, lon, _ = sim.origin.to_geodetic((2.0, 1.0, 0.0))
    nan = math.nan
    # outside GUIDED without the change-mode flag: denied, as ArduCopter does
    assert g.command(192, -1, 0, 0, nan, lat, lon, 2.0).result == DENIED
    # with it: GUIDED, and NaN altitude keeps the present one
    assert g.command(192, -1, 1, 0, nan, lat, lon, nan).result == ACCEPTED
    assert sim.mode == "GUIDED"
    wait_until(near(sim, (1.0, 2.0, 1.5)), what="the reposition")
    # COMMAND_INT in GLOBAL_RELATIVE_ALT_INT: x, y in 1e-7 degrees, INT32_MAX = here
    assert g.command_int(192, 6, -1, 0, 0, nan, x=2**31 - 1, y=2**31 - 1, z=2.5).result == 0
    wait_until(near(sim, (1.0, 2.0, 2.5), tol=0.2), what="the climb in place")


def test_px4_reposition_switches_to_hold(make_sim, gcs):
    sim = make_sim("px4", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "POSCTL")
    lat, lon, _ = sim.origin.to_geodetic((-1.0, 2.0, 0.0))
    ack = g.command_int(192, 6, -1, 1, 0, 90.0, x=round(lat * 1e7), y=round(lon * 1e7), z=2.0)
    assert ack.result == ACCEPTED and sim.mode == "AUTO.LOITER"
    wait_until(near(sim, (2.0, -1.0, 2.0)), what="the reposition in Hold")
    wait_until(lambda: abs(sim._extra[0, 0, 2]) < 0.05, what="heading 90 deg: east")


def test_takeoff_over_command_int_reads_its_frame(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    if personality == "arducopter":
        assert g.command(176, 1, 4).result == ACCEPTED
    assert g.command(400, 1).result == ACCEPTED
    if personality == "arducopter":
        assert g.command_int(22, 6, z=1.2).result == DENIED  # only GLOBAL_RELATIVE_ALT
    assert g.command_int(22, 3, z=1.2).result == ACCEPTED
    wait_until(lambda: sim.position_enu[2] > 1.15, what="the climb to 1.2 m")


def test_px4_attitude_target_drives_the_attitude_loop(make_sim, gcs):
    sim = make_sim("px4", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "OFFBOARD")
    q = quaternion_from_euler(0.0, -0.15, math.pi / 2)  # facing east, nose down

    def send():
        g.mav.set_attitude_target_send(0, 1, 1, 0b111, list(map(float, q)), 0, 0, 0, 0.47)

    streaming(send, lambda: sim.velocity_enu[0] > 0.5)  # it accelerates east
    assert sim.mode == "OFFBOARD" and sim._extra[0, 0, 1] > 0.1  # pitched (X8: theta > 0)


def test_arducopter_attitude_target_thrust_is_a_climb_rate(make_sim, gcs):
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "GUIDED")
    q = quaternion_from_euler(0.1, 0.0, math.pi / 2)  # facing east, rolled right

    def send():
        g.mav.set_attitude_target_send(0, 1, 1, 0b111, list(map(float, q)), 0, 0, 0, 0.5)

    streaming(send, lambda: sim.velocity_enu[1] < -0.3)  # right of east is south
    assert abs(sim.position_enu[2] - 1.5) < 0.2  # 0.5: hold the altitude


def test_px4_follows_offboard_setpoints_only_in_offboard(make_sim, gcs):
    sim = make_sim("px4", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "AUTO.LOITER")
    with sim._lock:  # a loaded machine may pause the stream longer than PX4's 1 s
        sim.param_table["COM_OF_LOSS_T"] = (10.0, sim.param_table["COM_OF_LOSS_T"][1])
    end = sim.t + 1.5
    while sim.t < end:  # streamed (and counted for OFFBOARD) but not flown in Hold
        g.velocity(vx=1.0)
        time.sleep(0.01)
    assert np.linalg.norm(sim.velocity_enu) < 0.05 and sim._stream_alive()
    assert g.command(176, 1, 6).result == ACCEPTED  # OFFBOARD: now it is flown
    streaming(lambda: g.velocity(vx=1.0), lambda: sim.velocity_enu[1] > 0.8)


def test_arducopter_circle_goes_round_clockwise_facing_the_centre(make_sim, gcs):
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    put_in_flight(sim, "GUIDED")  # facing east: the centre is CIRCLE_RADIUS ahead
    assert g.command(176, 1, 7).result == ACCEPTED and sim.mode == "CIRCLE"
    centre, r = np.array([2.0, 0.0]), sim.param("CIRCLE_RADIUS") / 100.0
    bearings = []

    def round_once():
        g.heartbeat()  # no ground-station failsafe
        off = sim.position_enu[:2] - centre
        bearings.append(math.atan2(off[1], off[0]))
        return sim.t > 14.0

    wait_until(round_once, what="14 s of circling")
    off = sim.position_enu[:2] - centre
    assert abs(np.linalg.norm(off) - r) < 0.2 and abs(sim.position_enu[2] - 1.5) < 0.05
    turned = np.unwrap(bearings)
    assert turned[-1] - turned[0] < -math.radians(180)  # clockwise, 20 deg/s
    nose = sim._extra[0, 0, 2]
    to_centre = math.atan2(-off[1], -off[0])
    assert abs((nose - to_centre + math.pi) % (2 * math.pi) - math.pi) < 0.3
