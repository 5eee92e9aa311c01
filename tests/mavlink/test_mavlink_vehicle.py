"""The adapter end to end over loopback UDP against the simulated vehicle."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from mavlink_helpers import airborne, patient_offboard, repeat_until, sim_time_after, wait_until

from iarc_gym.mavlink.modes import Autopilot
from iarc_gym.mavlink.vehicle import MavlinkVehicle, rc_pwm


def test_full_flow(make_sim, connect, personality):
    sim = make_sim(personality)
    patient_offboard(sim)
    v = connect(sim)
    assert v.autopilot is Autopilot(personality)
    assert v.telemetry_method == "message_interval"
    wait_until(lambda: None not in (v.telemetry.position_time, v.telemetry.status_time), vehicle=v)
    tel = v.telemetry
    assert tel.sensors_healthy and tel.battery_percent == pytest.approx(100, abs=1)
    assert not tel.armed
    v.set_control_mode()
    assert v.telemetry.mode == ("GUIDED" if personality == "arducopter" else "OFFBOARD")
    v.arm()
    assert v.telemetry.armed and sim.armed
    v.takeoff(1.5)
    assert v.telemetry.position_enu[2] == pytest.approx(1.5, abs=0.12)
    assert sim.position_enu[2] == pytest.approx(1.5, abs=0.12)
    # 1 m/s east for 4 s of vehicle time: about 3.5 m east after the step response
    start = sim.position_enu.copy()
    repeat_until(
        lambda: v.command_velocity([1.0, 0.0, 0.0]),
        sim_time_after(sim, 4.0),
        what="4 s of vehicle time",
    )
    moved = sim.position_enu - start
    assert 2.5 < moved[0] < 4.5 and abs(moved[1]) < 0.1 and abs(moved[2]) < 0.2
    assert v.telemetry.velocity_enu[0] == pytest.approx(1.0, abs=0.1)
    np.testing.assert_allclose(v.telemetry.position_enu, sim.position_enu, atol=0.3)
    np.testing.assert_allclose(sim.last_setpoint_enu, [1, 0, 0, 0], atol=1e-6)
    v.land(wait=True)
    assert not v.telemetry.armed and not sim.armed
    assert sim.position_enu[2] == pytest.approx(0.0, abs=0.01)
    v.disarm()  # already disarmed: accepted
    assert not v.events


def test_origin_offsets_the_arena_position(make_sim, connect):
    sim = make_sim()
    v = connect(sim, origin_enu=(0.0, -9.0, 0.0))
    wait_until(lambda: v.telemetry.position_enu is not None, vehicle=v)
    np.testing.assert_allclose(v.telemetry.position_enu, [0, -9, 0], atol=1e-6)


def test_data_stream_fallback(make_sim, connect):
    from iarc_gym.mavlink.sim_vehicle import SimVehicleParams

    sim = make_sim("arducopter", params=SimVehicleParams(message_interval_supported=False))
    v = connect(sim)
    assert v.telemetry_method == "data_stream"
    wait_until(lambda: v.telemetry.position_time is not None, vehicle=v)
    wait_until(lambda: v.telemetry.status_time is not None, vehicle=v)


def test_parameters(make_sim, connect, personality):
    sim = make_sim(personality)
    v = connect(sim)
    name = "GUID_TIMEOUT" if personality == "arducopter" else "COM_OF_LOSS_T"
    got = v.get_params([name, "RC1_MIN", "NO_SUCH_PARAM"])
    assert got[name] == pytest.approx(sim.param(name))
    assert got["RC1_MIN"] == 1100 and got["NO_SUCH_PARAM"] is None
    allp = v.fetch_all_params()
    assert set(allp) == set(sim.param_table)
    # an integer parameter (PX4 sends it bytewise) reads back as its value
    iname = "FS_GCS_ENABLE" if personality == "arducopter" else "NAV_DLL_ACT"
    assert allp[iname] == sim.param(iname)
    assert v.set_param(iname, 2) == 2 and sim.param(iname) == 2
    with pytest.raises(ValueError):
        v.get_params(["X" * 17])


def test_rc_override_mapping(make_sim, connect):
    assert rc_pwm(0.0, 1100, 1500, 1900) == 1500
    assert rc_pwm(1.0, 1100, 1500, 1900) == 1900
    assert rc_pwm(-1.0, 1000, 1400, 2000) == 1000
    assert rc_pwm(0.5, 1000, 1400, 2000) == 1700
    assert rc_pwm(7.0, 1100, 1500, 1900) == 1900
    with pytest.raises(ValueError):
        rc_pwm(float("nan"), 1100, 1500, 1900)
    sim = make_sim()
    v = connect(sim)
    sent = v.rc_override(roll=0.5, pitch=-1.0, throttle=0.25, yaw=0.0)
    assert sent[:4] == [1700, 1100, 1300, 1500] and sent[4:] == [65535] * 4
    wait_until(lambda: sim.rc_channels is not None, vehicle=v)
    assert sim.rc_channels[:4] == [1700, 1100, 1300, 1500]
    v.rc_release()
    wait_until(lambda: sim.rc_channels[:4] == [0, 0, 0, 0], vehicle=v)


def test_garbage_on_the_link_is_ignored(make_sim, connect):
    from iarc_gym.mavlink._deps import mavutil

    sim = make_sim()
    v = connect(sim)
    mav = mavutil().mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    good = mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    unknown = bytes([0xFD, 2, 0, 0, 7, 255, 190, 0x39, 0x30, 0x00, 1, 2, 0xAB, 0xCD])
    junk = [b"\x00\xff garbage \xfe\xfd", bytes(bad_crc), unknown, bytes(range(256))]
    for data in junk:
        v.conn.write(data)  # to the vehicle
        sim.send_raw(data)  # to the adapter
    # a stray sender on the vehicle's port too
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(b"\xfe\x09\x00\x00\x00junkjunkjunk", ("127.0.0.1", sim.port))
    # both sides still answer (a cut frame may swallow the next few messages: retry)
    wait_until(lambda: v.get_params(["RC1_MAX"])["RC1_MAX"] == 1900, vehicle=v)
    t0 = v.telemetry.position_time
    wait_until(lambda: v.telemetry.position_time != t0, vehicle=v)
    assert sim.error is None  # it has read past the garbage: it answered what came after
    v.set_control_mode()
    assert v.telemetry.mode == "GUIDED"


def test_connect_timeout_without_vehicle():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        from iarc_gym.mavlink.vehicle import LinkParams

        with pytest.raises(TimeoutError):
            MavlinkVehicle(f"udpout:127.0.0.1:{port}", link=LinkParams(connect_timeout_s=0.3))


def test_airborne_helper_hovers(make_sim, connect, personality):
    sim = make_sim(personality)
    v = airborne(sim, connect)
    assert v.in_control
    v.land(wait=True)
    assert not sim.armed


def test_without_pymavlink_the_error_names_the_extra(monkeypatch):
    import subprocess
    import sys

    code = "import sys, iarc_gym, iarc_gym.mavlink; assert 'pymavlink' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
    monkeypatch.setitem(sys.modules, "pymavlink", None)
    monkeypatch.setitem(sys.modules, "pymavlink.mavutil", None)
    with pytest.raises(ImportError, match=r"iarc-gym\[mavlink\]"):
        MavlinkVehicle("udpout:127.0.0.1:9")
