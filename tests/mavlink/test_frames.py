"""ENU <-> NED at the adapter's boundary, mode encodings and parameter wire formats."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from iarc_gym.mavlink.frames import enu_to_ned, ned_to_enu
from iarc_gym.mavlink.modes import (
    ARDUCOPTER_MODES,
    PX4_MODES,
    Autopilot,
    mode_name,
    mode_number,
    param_from_wire,
    param_to_wire,
)

finite = st.floats(-1e6, 1e6, allow_nan=False)
angle = st.floats(-10.0, 10.0, allow_nan=False)


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@given(st.lists(finite, min_size=3, max_size=3), angle, angle)
def test_round_trip(v, yaw, rate):
    back, yaw_back, rate_back = ned_to_enu(*enu_to_ned(v, yaw=yaw, yaw_rate=rate))
    np.testing.assert_array_equal(back, v)
    assert abs(wrap(yaw_back - yaw)) < 1e-9
    assert rate_back == rate
    np.testing.assert_array_equal(enu_to_ned(ned_to_enu(v)), v)


@given(st.lists(st.lists(finite, min_size=3, max_size=3), min_size=1, max_size=5))
def test_batches(vs):
    a = np.array(vs)
    np.testing.assert_array_equal(ned_to_enu(enu_to_ned(a)), a)


def test_axes():
    np.testing.assert_array_equal(enu_to_ned([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])  # east, north, up
    _, yaw = enu_to_ned([0, 0, 0], yaw=0.0)  # facing east
    assert yaw == pytest.approx(math.pi / 2)
    _, yaw = ned_to_enu([0, 0, 0], yaw=0.0)  # facing north
    assert yaw == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError):
        enu_to_ned([1.0, 2.0])


@pytest.mark.parametrize("ap", list(Autopilot))
def test_mode_round_trip(ap):
    for name in ARDUCOPTER_MODES if ap is Autopilot.ARDUPILOT else PX4_MODES:
        assert mode_name(ap, mode_number(ap, name)) == name
    with pytest.raises(ValueError):
        mode_number(ap, "NOPE")
    assert mode_name(Autopilot.ARDUPILOT, 99) == "MODE(99)"
    with pytest.raises(ValueError):
        Autopilot.from_heartbeat(0)


@given(st.integers(-(2**22), 2**30))
def test_px4_int_params_are_bytewise(n):
    # (integers whose bytes form a signalling NaN, -8388607 to -4194305 and near 2**31,
    # do not survive a Python float: no parameter takes such values)
    wire = param_to_wire(n, 6, Autopilot.PX4)
    assert param_from_wire(wire, 6, Autopilot.PX4) == n
    assert param_to_wire(3, 6, Autopilot.ARDUPILOT) == 3.0


def test_quaternions_and_x8_attitudes_round_trip():
    from iarc_gym.mavlink.frames import (
        euler_from_quaternion,
        ned_attitude_from_x8,
        quaternion_from_euler,
        x8_attitude_from_ned,
    )

    for rpy in [(0.1, -0.2, 0.3), (0.0, 0.0, -3.0), (-0.5, 0.4, 2.0)]:
        q = quaternion_from_euler(*rpy)
        assert np.linalg.norm(q) == pytest.approx(1.0)
        np.testing.assert_allclose(euler_from_quaternion(q), rpy, atol=1e-12)
        back = ned_attitude_from_x8(*x8_attitude_from_ned(*rpy))
        np.testing.assert_allclose(back, rpy, atol=1e-12)
    with pytest.raises(ValueError):
        euler_from_quaternion([0.0, 0.0, 0.0, 0.0])


def test_geodetic_origin_round_trip():
    from iarc_gym.mavlink.frames import GeoOrigin

    o = GeoOrigin(31.5497, -97.1143, 150.0)
    lat, lon, alt = o.to_geodetic((12.0, -7.0, -2.5))
    assert alt == pytest.approx(152.5) and lat > o.lat_deg and lon < o.lon_deg
    np.testing.assert_allclose(o.to_local_ned(lat, lon, alt), (12.0, -7.0, -2.5), atol=1e-9)
    with pytest.raises(ValueError):
        GeoOrigin(math.nan, 0.0, 0.0)
