"""The simulated vehicle's bounds (iarc_gym/mavlink/limits.py): every altitude, position
and speed that reaches it is checked, and whatever it stores, it never leaves the
envelope (a property test over random messages in simulated time)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mavlink_helpers import put_in_flight

from iarc_gym.mavlink._deps import mavutil
from iarc_gym.mavlink.frames import quaternion_from_euler
from iarc_gym.mavlink.limits import (
    VehicleLimits,
    guard_velocity,
    param_problem,
    param_range,
    position_problem,
)
from iarc_gym.mavlink.modes import ARDUCOPTER_MODES, MAV_PARAM_TYPE_REAL32, PX4_MODES
from iarc_gym.mavlink.sim_vehicle import SimVehicle, default_parameters

ACCEPTED, DENIED = 0, 2
MAV = mavutil().mavlink.MAVLink(None, srcSystem=255, srcComponent=190)

TOLERANCE_M = 0.05
"""m the vehicle may pass a bound of the envelope. The guard plans each stop with the X8
velocity loop's time constant as a lag and half of the loop's deceleration
(limits.VehicleLimits), which leaves the loop's own overshoot of its velocity command,
about 1% (docs/x8.md), and the 20 ms tick between two corrections: 2000 random examples of
the property below (random seeds) passed a bound by 8.4 mm at most. 5 cm is that with
room, and far below what would matter (the X8's body radius, 0.3 m)."""


def msg(name, *args):
    """A pymavlink message as it arrives from a ground station (system 255)."""
    m = getattr(MAV, name + "_encode")(*args)
    m.pack(MAV)
    return m


class Recorder:
    """Replaces a vehicle's link: what it would send, as (name, args)."""

    def __init__(self, sim):
        self.sent = []
        sim._send = lambda name, *args: self.sent.append((name, args))

    def acks(self, command):
        return [a[1] for n, a in self.sent if n == "command_ack" and a[0] == command]


def vehicle(personality, mode=None, position=(0.0, 0.0, 1.5)):
    sim = SimVehicle(personality=personality, start=False)
    rec = Recorder(sim)
    sim.step(5)  # past the not-ready time
    if mode is not None:
        put_in_flight(sim, mode, position)
    return sim, rec


def control(personality):
    return "GUIDED" if personality == "arducopter" else "OFFBOARD"


# ---------------------------------------------------------------- the functions
def test_envelope_is_the_arena_fence_and_the_ceiling_around_the_boot_point():
    lim = VehicleLimits()
    # boots 1 m inside the red edge at the middle: the arena (20 m) plus 1 m around it
    np.testing.assert_allclose(lim.low, [-11.0, -2.0, 0.0])
    np.testing.assert_allclose(lim.high, [11.0, 20.0, 3.0])
    assert position_problem([0.0, 0.0, 3.0], lim) is None
    assert "ceiling" in position_problem([0.0, 0.0, 3.01], lim)
    assert "floor" in position_problem([0.0, 0.0, -0.1], lim)
    assert "fence" in position_problem([0.0, -2.5, 1.0], lim)
    assert "not finite" in position_problem([math.inf, 0.0, 1.0], lim)
    assert position_problem([math.nan, math.nan, 1.0], lim) is None  # NaN: no target
    with pytest.raises(ValueError):
        VehicleLimits(ceiling_m=math.inf)
    with pytest.raises(ValueError):
        VehicleLimits(boot_arena_y_m=-12.0)


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_every_parameter_has_a_finite_range_holding_its_default(personality):
    lim = VehicleLimits()
    for name, (value, ptype) in default_parameters(personality).items():
        r = param_range(personality, name, lim)
        assert r is not None and all(math.isfinite(v) for v in r), name
        assert r[0] <= value <= r[1], (name, value, r)
        integer = ptype != MAV_PARAM_TYPE_REAL32
        assert param_problem(personality, name, value, integer, limits=lim) is None
        for bad in (math.nan, math.inf, -math.inf, 1e38, r[1] + 1.0, r[0] - 1.0):
            assert param_problem(personality, name, bad, integer, limits=lim) is not None
    alt = "RTL_ALT" if personality == "arducopter" else "RTL_RETURN_ALT"
    top = param_range(personality, alt, lim)[1]
    assert top == (300.0 if personality == "arducopter" else 3.0)  # the ceiling


def test_guard_stops_at_a_bound_and_lets_the_vehicle_back():
    lim = VehicleLimits()
    lag = np.array([0.5, 0.5, 1 / 3])
    c = guard_velocity([0.0, 0.0, 50.0, 0.0], [0, 0, 0.0], np.zeros(3), lag, limits=lim)
    assert c[2] == pytest.approx(lim.max_speed_z)  # far from the ceiling: the top speed
    c = guard_velocity([0.0, 0.0, 3.0, 0.0], [0, 0, 2.99], [0, 0, 0.5], lag, limits=lim)
    assert 0.0 <= c[2] < 0.02  # at the ceiling: almost nothing up
    c = guard_velocity([0.0, 0.0, -1.0, 0.0], [0, 0, 3.5], np.zeros(3), lag, limits=lim)
    assert c[2] == -1.0  # above it: down is allowed
    c = guard_velocity([9.0, 0.0, 0.0, 0.2], [11.5, 0, 1.0], np.zeros(3), lag, limits=lim)
    assert c[0] == 0.0 and c[3] == 0.2  # beyond the fence: not further out
    c = guard_velocity([-9.0, 0.0, 0.0, 0.0], [11.5, 0, 1.0], np.zeros(3), lag, limits=lim)
    assert c[0] == -6.0  # back in at the top horizontal speed


# ---------------------------------------------------------------- commands
@pytest.mark.parametrize("personality", ["arducopter", "px4"])
@pytest.mark.parametrize("p7", [math.inf, 1e38, 3.5, -math.inf])
def test_a_takeoff_above_the_ceiling_is_denied_in_flight(personality, p7):
    """The bug: PX4 in OFFBOARD took NAV_TAKEOFF with param7 inf or 1e38 and climbed
    without end through the ceiling. Now DENIED with a STATUSTEXT, and nothing climbs."""
    sim, rec = vehicle(personality, control(personality), (0.0, 0.0, 2.0))
    sim.handle(msg("command_long", 1, 1, 22, 0, 0, 0, 0, 0, 0, 0, p7))
    assert rec.acks(22) == [DENIED]
    assert any("Takeoff denied" in t for t in sim.statustext)
    assert sim._takeoff_alt is None and sim.mode == control(personality)
    sim.step(1000)  # 20 s
    assert sim.position_enu[2] < 2.1
    # COMMAND_INT in the frames it takes
    frame = 3 if personality == "arducopter" else 6
    sim.handle(msg("command_int", 1, 1, frame, 22, 0, 0, 0, 0, 0, 0, 0, 0, p7))
    assert rec.acks(22) == [DENIED, DENIED]


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_a_takeoff_to_the_ceiling_is_flown_and_stops_there(personality):
    sim, rec = vehicle(personality)
    sim.handle(
        msg(
            "command_long",
            1,
            1,
            176,
            0,
            1,
            *((4, 0) if personality == "arducopter" else (4, 3)),
            0,
            0,
            0,
            0,
        )
    )
    sim.handle(msg("command_long", 1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    # ArduCopter: param7 above home; PX4 over COMMAND_LONG: AMSL (home is at 0 m AMSL)
    sim.handle(msg("command_long", 1, 1, 22, 0, 0, 0, 0, 0, 0, 0, 3.0))
    assert rec.acks(22) == [ACCEPTED]
    top = 0.0
    for _ in range(1000):
        sim.step()
        top = max(top, sim.position_enu[2])
    assert 2.9 < top <= 3.0 + TOLERANCE_M


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_reposition_change_speed_and_setpoints_beyond_the_envelope(personality):
    sim, rec = vehicle(personality, "GUIDED" if personality == "arducopter" else "AUTO.LOITER")
    lat, lon, _ = sim.origin.to_geodetic((0.0, 0.0, 0.0))
    far = lat + 30.0 / 111_320.0  # 30 m north: beyond the fence
    for args in ((far, lon, 1.5), (lat, lon, 1e38), (lat, lon, 4.0)):
        sim.handle(msg("command_long", 1, 1, 192, 0, -1, 1, 0, math.nan, *args))
    assert rec.acks(192) == [DENIED] * 3
    assert sum("Reposition denied" in t for t in sim.statustext) == 3
    sim.handle(msg("command_long", 1, 1, 192, 0, -1, 1, 0, math.nan, lat, lon, 2.0))
    assert rec.acks(192)[-1] == ACCEPTED
    # DO_CHANGE_SPEED: within the top speeds only
    for kind, speed in ((1, 1e38), (1, math.inf), (1, math.nan), (2, 10.0), (9, 1.0)):
        sim.handle(msg("command_long", 1, 1, 178, 0, kind, speed, -1, 0, 0, 0, 0))
    assert rec.acks(178) == [DENIED] * 5 and 1 not in sim._speed_cmd
    sim.handle(msg("command_long", 1, 1, 178, 0, 1, 1.5, -1, 0, 0, 0, 0))
    assert rec.acks(178)[-1] == ACCEPTED and sim._guidance_limits().speed_xy == 1.5
    # setpoints: positions beyond the envelope are dropped, every frame
    put_in_flight(sim, control(personality))
    n = sim.setpoints_received
    pos_only = 0b110111111000
    for frame, xyz in ((1, (0.0, 0.0, -5.0)), (1, (40.0, 0.0, -1.5)), (1, (0.0, 0.0, 1e38))):
        sim.handle(
            msg(
                "set_position_target_local_ned",
                0,
                1,
                1,
                frame,
                pos_only,
                *xyz,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
        )
    sim.handle(
        msg(
            "set_position_target_global_int",
            0,
            1,
            1,
            6,
            pos_only,
            int(lat * 1e7),
            int(lon * 1e7),
            50.0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )
    )
    assert sim.setpoints_received == n
    assert sum("setpoint dropped" in t for t in sim.statustext) == 4


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_param_set_out_of_range_is_refused_and_the_old_value_echoed(personality):
    sim, rec = vehicle(personality)
    name = "RTL_ALT" if personality == "arducopter" else "RTL_RETURN_ALT"
    old = sim.param(name)
    for value in (1e38, math.inf, math.nan, 1e4):
        sim.handle(msg("param_set", 1, 1, name.encode(), value, sim.param_table[name][1]))
        assert sim.param(name) == old
    echoes = [a for n, a in rec.sent if n == "param_value" and a[0] == name.encode()]
    assert len(echoes) == 4 and all(a[1] == pytest.approx(old) for a in echoes)
    assert sum(name in t and "refused" in t for t in sim.statustext) == 4
    ok = old / 2
    sim.handle(msg("param_set", 1, 1, name.encode(), ok, sim.param_table[name][1]))
    assert sim.param(name) == ok


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_mission_items_beyond_the_envelope_are_refused_at_upload(personality):
    sim, rec = vehicle(personality)
    lat, lon, _ = sim.origin.to_geodetic((0.0, 0.0, 0.0))
    first = 1 if personality == "arducopter" else 0

    def upload(command, north, alt, p2=0.0):
        la = int(round((lat + north / 111_320.0) * 1e7))
        items = [(16, 0.0, lat, 0.0)] * first + [(command, p2, la, alt)]
        sim.handle(msg("mission_count", 1, 1, len(items), 0))
        for seq, (cmd, q2, x, z) in enumerate(items):
            x = int(round(x * 1e7)) if seq < first else x
            sim.handle(
                msg(
                    "mission_item_int",
                    1,
                    1,
                    seq,
                    6,
                    cmd,
                    0,
                    1,
                    0,
                    q2,
                    0,
                    0,
                    x,
                    int(lon * 1e7),
                    z,
                    0,
                )
            )
        return [a[2] for n, a in rec.sent if n == "mission_ack"][-1]

    assert upload(16, 2.0, 4.0) == 12  # MAV_MISSION_INVALID_PARAM7: above the ceiling
    assert upload(16, 30.0, 1.5) == 10  # INVALID_PARAM5_X: north beyond the fence
    assert upload(22, 0.0, 1e38) == 12
    assert upload(178, 0.0, 0.0, p2=50.0) == 7  # INVALID_PARAM2: speed
    assert sum("Mission refused" in t for t in sim.statustext) == 4
    assert len(sim.missions.mission()) == 0
    assert upload(16, 2.0, 2.0) == 0 and len(sim.missions.mission()) == first + 1


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_an_attitude_target_never_carries_the_vehicle_out(personality):
    """Full thrust up, and full tilt toward each side: the attitude target is dropped
    before the stopping point passes a bound, and the vehicle holds inside."""
    if personality == "arducopter":
        cases = [((0.0, 0.0), 1.0)]  # thrust as a climb rate: 1 is WPNAV_SPEED_UP
    else:
        cases = [((0.0, 0.0), 1.0)] + [
            (rp, 0.6) for rp in ((0.39, 0.0), (-0.39, 0.0), (0.0, 0.39), (0.0, -0.39))
        ]
    for (roll, pitch), thrust in cases:
        sim, _ = vehicle(personality, control(personality), (0.0, 8.0, 1.0))
        q = [float(v) for v in quaternion_from_euler(roll, pitch, 0.0)]
        lo, hi, worst = sim.limits.low, sim.limits.high, -math.inf
        for i in range(1500):  # 30 s
            if i % 5 == 0:
                sim.handle(msg("set_attitude_target", 0, 1, 1, 0, q, 0, 0, 0, thrust))
            sim.step()
            p = sim.position_enu
            worst = max(worst, *(p - hi), *(lo[:2] - p[:2]))
        assert worst <= TOLERANCE_M, (roll, pitch, thrust, worst)
        assert any("attitude target dropped" in t for t in sim.statustext)


# ---------------------------------------------------------------- the property
_BAD = [math.nan, math.inf, -math.inf, 1e38, -1e38, 1e6, -1e6, 0.0, -1.0]
NUM = st.one_of(st.sampled_from(_BAD), st.floats(-40.0, 40.0, allow_nan=False))
SMALL = st.floats(-1.2, 1.2, allow_nan=False)
MASKS = [
    0b110111111000,
    0b110111000111,
    0b110000111111,
    0b110111000000,
    0,
    0b100111111011,
    0b010111000111,
]
ACTION = st.tuples(
    st.sampled_from(
        [
            "takeoff",
            "takeoff_int",
            "reposition",
            "reposition_int",
            "speed",
            "local",
            "global",
            "attitude",
            "param",
            "mission",
            "mode",
            "arm",
            "wait",
        ]
    ),
    st.lists(NUM, min_size=9, max_size=9),
    st.integers(0, 2**16),
    st.tuples(SMALL, SMALL, SMALL),
    st.integers(5, 150),
)
START = st.tuples(
    st.booleans(),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
    st.floats(0.3, 2.7),
    st.integers(0, 2**16),
)


def _f32(v: float) -> float:
    """``v`` as a float32 field can carry it (beyond its range: inf)."""
    return math.copysign(math.inf, v) if math.isfinite(v) and abs(v) > 3e38 else v


def _int32(v: float) -> int:
    if not math.isfinite(v):
        return 2**31 - 1 if v > 0 else -(2**31)
    return int(min(max(v, -(2**31)), 2**31 - 1))


def _message(sim, kind, n, pick, angles):
    """The MAVLink message of one random action (values from ``n``, choices from
    ``pick``): every kind the simulated vehicle reads an altitude, position or speed
    from."""
    ardu = sim.personality.value == "arducopter"
    lat0, lon0, _ = sim.origin.to_geodetic((0.0, 0.0, 0.0))
    deg = 1.0 / 111_320.0

    def lat(v):
        return lat0 + v * deg if math.isfinite(v) else v

    def lon(v):
        return lon0 + v * deg / math.cos(math.radians(lat0)) if math.isfinite(v) else v

    frames = [0, 3, 5, 6]
    if kind == "takeoff":
        return [msg("command_long", 1, 1, 22, 0, 0, 0, n[0], 0, n[1], n[2], n[3])]
    if kind == "takeoff_int":
        f = frames[pick % 4]
        return [msg("command_int", 1, 1, f, 22, 0, 0, 0, 0, 0, 0, 0, 0, n[3])]
    if kind in ("reposition", "reposition_int"):
        flags = pick % 2
        if kind == "reposition":
            return [
                msg("command_long", 1, 1, 192, 0, -1, flags, 0, n[4], lat(n[0]), lon(n[1]), n[2])
            ]
        x, y = _int32(lat(n[0]) * 1e7), _int32(lon(n[1]) * 1e7)
        return [
            msg("command_int", 1, 1, frames[pick % 4], 192, 0, 0, -1, flags, 0, n[4], x, y, n[2])
        ]
    if kind == "speed":
        return [msg("command_long", 1, 1, 178, 0, pick % 5, n[0], -1, 0, 0, 0, 0)]
    if kind == "local":
        frame = [1, 7, 8, 9][pick % 4]
        mask = MASKS[(pick >> 2) % len(MASKS)]
        return [msg("set_position_target_local_ned", 0, 1, 1, frame, mask, *n[:9], n[0], n[1])]
    if kind == "global":
        mask = MASKS[(pick >> 2) % len(MASKS)]
        return [
            msg(
                "set_position_target_global_int",
                0,
                1,
                1,
                frames[pick % 4],
                mask,
                _int32(lat(n[0]) * 1e7),
                _int32(lon(n[1]) * 1e7),
                n[2],
                *n[3:9],
                n[0],
                n[1],
            )
        ]
    if kind == "attitude":
        q = [float(v) for v in quaternion_from_euler(angles[0] / 3, angles[1] / 3, angles[2])]
        if pick % 7 == 0:
            q = n[:4]  # raw, maybe not finite
        mask = [0, 0b111, 64, 128][pick % 4]
        return [
            msg(
                "set_attitude_target",
                0,
                1,
                1,
                mask,
                q,
                n[4],
                n[5],
                n[6],
                n[7] if pick % 3 else abs(angles[2]),
            )
        ]
    if kind == "param":
        names = sorted(sim.param_table)
        name = names[pick % len(names)]
        value = _f32(n[0] if pick % 2 else n[0] * 100.0)
        return [msg("param_set", 1, 1, name.encode(), value, sim.param_table[name][1])]
    if kind == "mission":
        count = 1 + pick % 3
        first = 1 if ardu else 0
        out = [msg("mission_count", 1, 1, count + first, 0)]
        cmds = [16, 22, 21, 178]
        for seq in range(count + first):
            cmd = 16 if seq < first else cmds[(pick >> (2 * seq)) % 4]
            frame = 2 if cmd == 178 else frames[(pick >> seq) % 4]
            x, y = _int32(lat(n[3 + seq]) * 1e7), _int32(lon(n[6 + seq % 3]) * 1e7)
            out.append(
                msg(
                    "mission_item_int",
                    1,
                    1,
                    seq,
                    frame,
                    cmd,
                    0,
                    1,
                    n[seq],
                    n[seq + 1],
                    0,
                    0,
                    x,
                    y,
                    n[(seq + 2) % 9],
                    0,
                )
            )
        out.append(msg("command_long", 1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0))
        return out
    if kind == "mode":
        table = ARDUCOPTER_MODES if ardu else PX4_MODES
        name = sorted(table)[pick % len(table)]
        args = (table[name], 0) if ardu else table[name]
        return [msg("command_long", 1, 1, 176, 0, 1, *args, 0, 0, 0, 0)]
    if kind == "arm":
        return [msg("command_long", 1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)]
    return []


def _check_state(sim) -> None:
    """What the vehicle stores is inside the bounds (whatever it was sent)."""
    lim = sim.limits
    for name, (value, _) in sim.param_table.items():
        r = param_range(sim.personality, name, lim)
        assert r[0] <= value <= r[1], (name, value)
    if sim._takeoff_alt is not None:
        assert sim._takeoff_alt <= lim.ceiling_m
    for t in (sim.target, sim._reposition):
        if t is not None and t.has_position:
            assert position_problem(t.pos, lim) is None, t.pos
    for k, v in sim._speed_cmd.items():
        assert 0 < v <= (lim.max_speed_xy if k == 1 else lim.max_speed_z)


@settings(
    max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    personality=st.sampled_from(["arducopter", "px4"]),
    start=START,
    actions=st.lists(ACTION, min_size=1, max_size=12),
)
def test_no_message_takes_the_vehicle_out_of_the_envelope(personality, start, actions):
    """Random in-bounds and out-of-bounds takeoffs, repositions, speed changes, local and
    global setpoints of every frame and mask, attitude targets, parameters, missions,
    modes and arming, with NaN, inf, huge and negative values, on both personalities,
    flown in simulated time: the vehicle stays inside the arena fence and below the
    ceiling (within TOLERANCE_M), and nothing out of bounds is stored."""
    flying, fx, fy, z, pick = start
    sim, _ = vehicle(personality)
    if flying:
        table = ARDUCOPTER_MODES if personality == "arducopter" else PX4_MODES
        modes = [m for m in sorted(table) if m not in ("AUTO", "AUTO.MISSION")]
        lo, hi = sim.limits.low + 0.5, sim.limits.high - 0.5
        put_in_flight(
            sim,
            modes[pick % len(modes)],
            (lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1]), z),
        )
    lo, hi = sim.limits.low, sim.limits.high
    for kind, n, pick, angles, ticks in actions:
        for m in _message(sim, kind, n, pick, angles):
            sim.handle(m)
        for _ in range(ticks * (4 if kind == "wait" else 1)):
            sim.step()
            p = sim.position_enu
            assert np.isfinite(p).all()
            assert p[2] <= hi[2] + TOLERANCE_M, f"above the ceiling: {p}"
            inside = (lo[:2] - TOLERANCE_M <= p[:2]) & (p[:2] <= hi[:2] + TOLERANCE_M)
            assert inside.all(), f"outside the fence: {p}"
        _check_state(sim)
    assert sim.error is None
