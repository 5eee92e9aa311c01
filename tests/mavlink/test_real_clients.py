"""Real ground-station software flies the simulated vehicle (docs/mavlink.md, "Real
clients"): MAVSDK-Python end to end (``mavsdk-grpc`` on both personalities, ``mavsdk`` 3.x
on ArduCopter), MAVProxy scripted through its stdin. A client that cannot be installed
skips with the reason (a failure in CI, where IARC_GYM_REQUIRE_ALL is set); every wait is
on a condition with a generous deadline, and the client's processes end with the test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from client_envs import (
    CLIENTS,
    Client,
    ClientUnavailable,
    mavproxy,
    mavsdk_client,
    venvs_dir,
    wait_output,
)
from mavlink_helpers import DEADLINE, wait_until

CLIENT_SCALE = 3.0
"""Simulated s per wall s: the clients' own timeouts are wall seconds, so not too fast."""
FLIGHT_TIMEOUT_S = 600.0
"""Wall s, the longest MAVSDK flight (it only bounds a failing one)."""


def _need(fn, *args):
    try:
        return fn(*args)
    except ClientUnavailable as e:
        pytest.skip(str(e))


@pytest.fixture
def venvs(request):
    """The folder of the client environments (``$IARC_GYM_CLIENT_VENVS``, else the pytest
    cache), or None without either."""
    try:
        return venvs_dir(request.config.cache.mkdir("client-venvs"))
    except (AttributeError, ClientUnavailable):  # no cache (-p no:cacheprovider)
        try:
            return venvs_dir()
        except ClientUnavailable:
            return None


@pytest.mark.parametrize(
    "package, personality",
    [("mavsdk-grpc", "arducopter"), ("mavsdk-grpc", "px4"), ("mavsdk", "arducopter")],
)
def test_mavsdk_flies_end_to_end(make_sim, venvs, package, personality):
    """Health; ATTITUDE_QUATERNION, HOME_POSITION and EXTENDED_SYS_STATE asked for (as
    ArduPilot needs) and read as telemetry.attitude_quaternion, home, landed_state and
    in_air on the ground, in the air and after the landing; arm, takeoff, offboard (GUIDED)
    velocity in NED then body frame, a position target, a mission with a speed, land and
    disarm, all through MAVSDK's plugins, for each MAVSDK-Python package."""
    python, module = _need(mavsdk_client, package, venvs)
    sim = make_sim(personality, time_scale=CLIENT_SCALE)
    script = CLIENTS / "mavsdk_flight.py"
    c = Client([python, script, f"udpout://127.0.0.1:{sim.port}", personality, module])
    try:
        rc = c.wait(timeout=FLIGHT_TIMEOUT_S)
    finally:
        c.close()
    assert rc == 0 and not c.errors, f"MAVSDK flight failed: {c.errors} {c.tail()}"
    s = c.steps
    assert s["connected"]["module"] == module
    assert s["health"]["local"] and s["health"]["armable"]
    # the four telemetry items ArduCopter gives once asked (PX4 streams them anyway)
    q = s["quaternion"]
    assert math.hypot(q["w"], q["x"], q["y"], q["z"]) == pytest.approx(1.0, abs=1e-4)
    assert 2 * math.degrees(math.atan2(q["z"], q["w"])) == pytest.approx(90.0, abs=1.0)  # east
    lat, lon, alt = sim.origin.to_geodetic((0.0, 0.0, 0.0))
    home = s["home"]
    assert home["lat"] == pytest.approx(lat, abs=1e-6) and home["lon"] == pytest.approx(
        lon, abs=1e-6
    )
    assert home["alt"] == pytest.approx(alt, abs=0.01)
    assert s["on_ground"] == {"step": "on_ground", "landed_state": "ON_GROUND", "in_air": False}
    assert s["in_air"] == {"step": "in_air", "landed_state": "IN_AIR", "in_air": True}
    assert s["on_ground_again"]["landed_state"] == "ON_GROUND"
    assert not s["on_ground_again"]["in_air"]
    if personality == "arducopter":  # asked for by SET_MESSAGE_INTERVAL, as on ArduCopter
        asked = {int(p[0]) for cmd, p in sim.commands if cmd == 511}
        assert {31, 242, 245} <= asked
    assert s["takeoff"]["alt"] > 1.8
    ned = s["velocity_ned"]  # north at 1 m/s with the nose east
    assert ned["vn"] == pytest.approx(1.0, abs=0.1) and abs(ned["ve"]) < 0.1
    assert ned["heading"] == pytest.approx(90.0, abs=3.0)
    body = s["velocity_body"]  # forward = east
    assert body["ve"] == pytest.approx(1.0, abs=0.1) and abs(body["vn"]) < 0.1
    pos = s["position"]
    assert math.dist((pos["n"], pos["e"], pos["d"]), (1.0, -1.0, -2.0)) < 0.2
    assert sim.setpoint_frames.get(1, 0) > 0 and sim.setpoint_frames.get(8, 0) > 0
    assert s["hold"]["mode"] == "HOLD"
    m = s["mission"]
    assert m["finished"] and m["current"] == m["total"]
    assert math.dist((m["n"], m["e"]), (pos["n"] + 3.0, pos["e"] + 3.0)) < 0.6  # the last wp
    assert any(it.command == 178 for it in sim.missions.mission())  # the speed item
    assert s["landed"]["alt"] < 0.1
    assert not sim.armed and sim.position_enu[2] < 0.05


@pytest.fixture
def mavproxy_exe(venvs):
    if venvs is None:
        pytest.skip("no folder for client environments: set IARC_GYM_CLIENT_VENVS")
    return _need(mavproxy, venvs)


def test_mavproxy_flies_guided(make_sim, personality, mavproxy_exe, tmp_path):
    """mode, arm throttle, takeoff, velocity (BODY_NED), param set, land: ArduCopter in
    GUIDED; PX4 takes off in AUTO.TAKEOFF, then OFFBOARD fed by MAVProxy's ``repeat``. On
    PX4 the modes go through ``long DO_SET_MODE`` (MAVProxy 1.8.75's ``mode`` command
    passes PX4's mode tuple where a number belongs and sends nothing)."""
    sim = make_sim(personality, time_scale=CLIENT_SCALE)
    ardu = personality == "arducopter"
    argv = [mavproxy_exe, f"--master=udpout:127.0.0.1:{sim.port}", f"--state-basedir={tmp_path}"]
    c = Client(argv, cwd=tmp_path, stdin=True)
    try:
        wait_output(c, "online system 1", DEADLINE)
        if ardu:
            c.send("mode guided")
            wait_until(lambda: sim.mode == "GUIDED", timeout=DEADLINE, what="GUIDED")
        c.send("arm throttle")
        wait_until(lambda: sim.armed, timeout=DEADLINE, what="armed")
        c.send("takeoff 1.5")
        wait_output(c, "NAV_TAKEOFF: ACCEPTED", DEADLINE)
        wait_until(lambda: sim.position_enu[2] > 1.4, timeout=DEADLINE, what="the takeoff")
        east = sim.position_enu[0]
        if ardu:  # one setpoint: flown for GUID_TIMEOUT, then a stop
            c.send("velocity 1 0 0")  # forward; the nose points east (ENU yaw 0)
            wait_until(lambda: sim.velocity_enu[0] > 0.7, timeout=DEADLINE, what="moving east")
            wait_until(
                lambda: abs(sim.velocity_enu[0]) < 0.1 and sim.target is None,
                timeout=DEADLINE,
                what="the stop after GUID_TIMEOUT",
            )
        else:  # OFFBOARD needs a stream: MAVProxy repeats the command
            wait_until(lambda: sim.mode == "AUTO.LOITER", timeout=DEADLINE, what="the takeoff end")
            c.send("repeat add 0.1 velocity 0 0 0")
            wait_until(
                lambda: sim.setpoint_frames.get(8, 0) >= 3, timeout=DEADLINE, what="a stream"
            )
            c.send("long DO_SET_MODE 1 6 0")  # OFFBOARD (MAVProxy's "mode" fails on PX4)
            wait_until(lambda: sim.mode == "OFFBOARD", timeout=DEADLINE, what="OFFBOARD")
            c.send("repeat clean")
            c.send("repeat add 0.1 velocity 1 0 0")
            wait_until(lambda: sim.velocity_enu[0] > 0.8, timeout=DEADLINE, what="moving east")
        wait_until(lambda: sim.position_enu[0] > east + 0.5, timeout=DEADLINE, what="gone east")
        assert sim.setpoint_frames.get(8, 0) > 0  # MAVProxy's velocity is BODY_NED
        name, value = ("WPNAV_SPEED", 300.0) if ardu else ("MPC_XY_CRUISE", 4.0)
        wait_output(c, "Received", DEADLINE)  # MAVProxy's parameter list (MAVFTP NAK, then
        c.send(f"param set {name} {value:g}")  # PARAM_REQUEST_LIST) before a param set
        wait_until(lambda: sim.param(name) == value, timeout=DEADLINE, what=f"{name} set")
        c.send(f"param show {name}")
        wait_output(c, f"{name}", DEADLINE)
        c.send("mode land" if ardu else "long DO_SET_MODE 1 4 6")  # AUTO.LAND
        wait_until(
            lambda: sim.mode == ("LAND" if ardu else "AUTO.LAND"),
            timeout=DEADLINE,
            what="the land mode",
        )
        c.send("repeat clean")
        wait_until(lambda: not sim.armed, timeout=DEADLINE, what="landed and disarmed")
        wait_output(c, "DISARMED", DEADLINE)
        assert sim.position_enu[2] < 0.05
        if ardu:  # SYS_STATUS carries ArduPilot's fence bits
            assert not any("fence breach" in ln for ln in c.lines)
        assert np.isfinite(sim.position_enu).all()
    except AssertionError as e:
        raise AssertionError(f"{e}\nMAVProxy's last lines:\n{c.tail(30)}") from None
    finally:
        c.close()
