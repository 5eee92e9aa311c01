"""Setpoint messages read as each autopilot reads them (iarc_gym/mavlink/setpoints.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.mavlink.frames import GeoOrigin, quaternion_from_euler
from iarc_gym.mavlink.modes import Autopilot
from iarc_gym.mavlink.setpoints import (
    GuidanceLimits,
    SetpointError,
    Target,
    attitude_target,
    global_int_target,
    guidance_velocity,
    local_ned_target,
)

ARDU, PX4 = Autopilot.ARDUPILOT, Autopilot.PX4
POS_ONLY = 0b110111111000  # x, y, z used (and nothing else)
VEL_ONLY = 0b110111000111
ACC_ONLY = 0b110000111111
POS_YAW = 0b100111111000
NAN3 = (math.nan,) * 3
LIM = GuidanceLimits(5.0, 2.5, 1.5, 1.5, 2.0, 3.0, 2.0, 1.0)


def local(
    ap,
    frame,
    mask,
    p=(0, 0, 0),
    v=(0, 0, 0),
    a=(0, 0, 0),
    yaw=0.0,
    rate=0.0,
    here=(0.0, 0.0, 0.0),
    heading=math.pi / 2,
):
    return local_ned_target(
        ap,
        frame,
        mask,
        xyz=p,
        vxyz=v,
        axyz=a,
        yaw=yaw,
        yaw_rate=rate,
        pos_enu=here,
        yaw_enu=heading,
    )


@pytest.mark.parametrize("ap", [ARDU, PX4])
def test_local_ned_position_velocity_and_acceleration(ap):
    t = local(ap, 1, POS_ONLY, p=(3.0, 1.0, -2.0))  # 3 m north, 1 m east, 2 m up
    np.testing.assert_allclose(t.pos, (1.0, 3.0, 2.0))  # ENU
    assert np.isnan(t.vel).all() and np.isnan(t.acc).all() and math.isnan(t.yaw)
    t = local(ap, 1, VEL_ONLY, v=(1.0, 0.0, -0.5))
    np.testing.assert_allclose(t.vel, (0.0, 1.0, 0.5)) and np.isnan(t.pos).all()
    t = local(ap, 1, ACC_ONLY, a=(0.0, 2.0, 0.0))
    np.testing.assert_allclose(t.acc, (2.0, 0.0, -0.0))
    t = local(ap, 1, POS_YAW, p=(0, 0, -1), yaw=0.0)  # face north
    assert t.yaw == pytest.approx(math.pi / 2)


def test_offset_and_body_frames_on_arducopter():
    here, heading = (10.0, 20.0, 1.0), 0.0  # ENU, facing east (NED yaw pi/2)
    t = local(ARDU, 7, POS_ONLY, p=(1.0, 0.0, 0.0), here=here, heading=heading)
    np.testing.assert_allclose(t.pos, (10.0, 21.0, 1.0))  # 1 m north of the vehicle
    t = local(ARDU, 9, POS_ONLY, p=(1.0, 0.0, 0.0), here=here, heading=heading)
    np.testing.assert_allclose(t.pos, (11.0, 20.0, 1.0), atol=1e-12)  # 1 m ahead: east
    t = local(ARDU, 8, VEL_ONLY, v=(2.0, 0.0, 0.0), here=here, heading=heading)
    np.testing.assert_allclose(t.vel, (2.0, 0.0, 0.0), atol=1e-12)  # forward = east
    t = local(ARDU, 8, 0b100111000111, v=(0, 0, 0), yaw=math.pi / 2, heading=heading)
    assert t.yaw == pytest.approx(-math.pi / 2)  # 90 deg right of east: south


def test_px4_reads_axes_on_their_own_and_body_velocity():
    t = local(PX4, 1, 0b110111110011, p=(0, 0, -2.0), v=(1.0, 0, 0))  # z position, vx
    assert np.isnan(t.pos[:2]).all() and t.pos[2] == 2.0
    assert t.vel[1] == 1.0 and np.isnan([t.vel[0], t.vel[2]]).all()
    t = local(PX4, 8, VEL_ONLY, v=(1.0, 0, 0), heading=0.0)  # forward, facing east
    np.testing.assert_allclose(t.vel, (1.0, 0.0, -0.0), atol=1e-12)


@pytest.mark.parametrize(
    "ap, frame, mask, why",
    [
        (ARDU, 5, VEL_ONLY, "frame 5 unsupported"),
        (PX4, 7, VEL_ONLY, "frame 7 unsupported"),
        (ARDU, 1, 0b110000111000, "unsupported"),  # position + acceleration
        (ARDU, 1, 0xFFFF, "unsupported"),  # nothing
        (PX4, 1, 0xFFFF, "nothing used"),
        (ARDU, 1, ACC_ONLY | (1 << 9), "force"),
        (PX4, 1, ACC_ONLY | (1 << 9), "force"),
    ],
)
def test_what_is_refused(ap, frame, mask, why):
    with pytest.raises(SetpointError, match=why):
        local(ap, frame, mask)


@pytest.mark.parametrize("ap", [ARDU, PX4])
@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e4])
def test_bad_numbers_in_used_fields_are_refused(ap, bad):
    with pytest.raises(SetpointError):
        local(ap, 1, VEL_ONLY, v=(bad, 0, 0))
    local(ap, 1, VEL_ONLY, p=(bad, bad, bad))  # ignored fields may hold anything


def test_global_int_relative_and_amsl():
    o = GeoOrigin(31.0, -97.0, 100.0)
    lat, lon, _ = o.to_geodetic((4.0, -3.0, 0.0))  # 4 m north, 3 m west
    at = dict(lat_int=round(lat * 1e7), lon_int=round(lon * 1e7), vxyz=(0, 0, 0), axyz=(0, 0, 0))
    unused = dict(vxyz=NAN3, axyz=NAN3, alt=1)  # velocity and acceleration are not read
    rest = dict(yaw=0, yaw_rate=0, origin=o, home_alt_m=100.0)

    def target(ap, frame, **kw):
        return global_int_target(ap, frame, POS_ONLY, **kw, **rest)

    for ap in (ARDU, PX4):
        t = target(ap, 6, alt=2.0, **at)  # relative to home
        np.testing.assert_allclose(t.pos, (-3.0, 4.0, 2.0), atol=0.02)
        t = target(ap, 5, alt=102.5, **at)  # above mean sea level
        assert t.pos[2] == pytest.approx(2.5)
        with pytest.raises(SetpointError, match="terrain"):
            target(ap, 11, lat_int=0, lon_int=0, **unused)
    with pytest.raises(SetpointError, match="unsupported"):
        target(PX4, 3, lat_int=0, lon_int=0, **unused)  # PX4: INT only
    with pytest.raises(SetpointError, match="range"):
        target(ARDU, 6, lat_int=2**31 - 1, lon_int=0, **unused)


def test_attitude_target_thrust_and_climb_rate():
    def target(ap, mask, *, q, thrust, use_thrust, body_rates=(0, 0, 0)):
        # climb rates: thrust 1 is 2.5 m/s up, thrust 0 is 1.5 m/s down
        return attitude_target(
            ap,
            mask,
            q=q,
            body_rates=body_rates,
            thrust=thrust,
            use_thrust=use_thrust,
            speed_up=2.5,
            speed_down=1.5,
        )

    q = quaternion_from_euler(0.1, -0.2, 0.0)  # roll right, pitch down (nose forward)
    t = target(PX4, 0b111, q=q, thrust=0.6, use_thrust=True)
    assert (t.roll, t.pitch) == pytest.approx((0.1, 0.2)) and t.thrust == 0.6
    assert t.yaw == pytest.approx(math.pi / 2)  # NED yaw 0 (north) is ENU pi/2
    a = target(ARDU, 0b111, q=q, thrust=1.0, use_thrust=False)
    assert math.isnan(a.thrust) and a.climb_rate == pytest.approx(2.5)
    a = target(ARDU, 0b111, q=q, thrust=0.25, use_thrust=False)
    assert a.climb_rate == pytest.approx(-0.75)
    assert target(ARDU, 0b111, q=q, thrust=0.7, use_thrust=True).thrust == 0.7
    with pytest.raises(SetpointError, match="unit length"):
        target(ARDU, 0b111, q=2 * q, thrust=0.5, use_thrust=False)
    with pytest.raises(SetpointError, match="body-rate"):
        target(PX4, 0b10000000, q=q, thrust=0.5, use_thrust=True, body_rates=(0, 0, 1.0))
    with pytest.raises(SetpointError):
        target(PX4, 0b111, q=(math.nan, 0, 0, 0), thrust=0.5, use_thrust=True)


def test_guidance_follows_position_velocity_and_acceleration():
    here, v0 = np.zeros(3), np.zeros(3)
    cmd = guidance_velocity(Target(pos=(10.0, 0.0, 0.0)), here, v0, 0.0, hold_enu=here, lim=LIM)
    assert cmd[0] == pytest.approx(5.0) and cmd[1] == 0  # saturated at speed_xy
    cmd = guidance_velocity(Target(pos=(0.0, 0.0, 10.0)), here, v0, 0.0, hold_enu=here, lim=LIM)
    assert cmd[2] == pytest.approx(2.5)  # climb limit
    cmd = guidance_velocity(Target(vel=(1.0, 0.0, -0.5)), here, v0, 0.0, hold_enu=here, lim=LIM)
    np.testing.assert_allclose(cmd, (1.0, 0.0, -0.5, 0.0))
    cmd = guidance_velocity(
        Target(acc=(1.0, math.nan, math.nan)),
        here,
        np.array([0.5, 0, 0]),
        0.0,
        hold_enu=here,
        lim=LIM,
    )
    assert cmd[0] == pytest.approx(0.5 + 1.0 / LIM.vel_gain)
    cmd = guidance_velocity(Target(yaw=1.0), here, v0, 0.0, hold_enu=here, lim=LIM)
    assert cmd[3] == pytest.approx(LIM.yaw_rate_max)
