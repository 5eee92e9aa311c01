"""The mission protocol's state machine and fence plans (iarc_gym/mavlink/mission.py)."""

from __future__ import annotations

import pytest

from iarc_gym.mavlink.frames import GeoOrigin
from iarc_gym.mavlink.mission import (
    ACCEPTED,
    FENCE,
    INVALID_SEQUENCE,
    MISSION,
    NO_SPACE,
    UNSUPPORTED,
    UNSUPPORTED_FRAME,
    MissionItem,
    MissionStore,
    fence_zones,
)
from iarc_gym.mavlink.safety import FenceZone, fence_zones_breach

PEER = (255, 190)
O = GeoOrigin(31.0, -97.0, 100.0)


def item(seq, command=16, frame=3, north=0.0, east=0.0, z=2.0, p1=0.0, mt=MISSION):
    lat, lon, _ = O.to_geodetic((north, east, 0.0))
    return MissionItem(
        seq, frame, command, 0, 1, (p1, 0.0, 0.0, 0.0), round(lat * 1e7), round(lon * 1e7), z, mt
    )


def names(out):
    return [n for n, _ in out]


def test_upload_asks_for_each_item_and_acks():
    s = MissionStore(home_is_item0=False)
    out = s.on_count(PEER, 2, MISSION, 0.0)
    assert out == [("mission_request_int", (255, 190, 0, MISSION))]
    assert s.on_item(PEER, item(1), 0.1) == [("mission_request_int", (255, 190, 0, MISSION))]
    assert names(s.on_item(PEER, item(0, 22), 0.1)) == ["mission_request_int"]
    assert s.mission() == []  # replaced only when complete
    out = s.on_item(PEER, item(1, north=3.0), 0.2)
    assert out == [("mission_ack", (255, 190, ACCEPTED, MISSION))]
    assert [i.command for i in s.mission()] == [22, 16] and s.current == 0


def test_upload_retries_then_gives_up_and_refusals():
    s = MissionStore(home_is_item0=True, retry_s=1.0, retries=2)
    s.on_count(PEER, 3, MISSION, 0.0)
    assert s.poll(0.5) == [] and names(s.poll(1.1)) == ["mission_request_int"]
    assert names(s.poll(2.2)) == ["mission_request_int"]
    assert s.poll(3.3) == [("mission_ack", (255, 190, 1, MISSION))] and not s.uploading()
    assert s.on_count(PEER, 10_000, MISSION, 0.0)[0][1][2] == NO_SPACE
    assert s.on_count(PEER, 1, 2, 0.0)[0][1][2] == UNSUPPORTED  # rally points
    s.on_count(PEER, 2, MISSION, 0.0)
    s.on_item(PEER, item(0, 999), 0.0)  # ArduPilot: item 0 is home, not checked
    assert s.on_item(PEER, item(1, 183), 0.0)[0][1][2] == UNSUPPORTED
    s.on_count(PEER, 2, MISSION, 0.0)
    s.on_item(PEER, item(0), 0.0)
    assert s.on_item(PEER, item(1, frame=11), 0.0)[0][1][2] == UNSUPPORTED_FRAME


def test_download_with_home_as_item0_clear_and_set_current():
    s = MissionStore(home_is_item0=True)
    s.on_count(PEER, 3, MISSION, 0.0)
    for i in range(3):
        s.on_item(PEER, item(i, 22 if i == 1 else 16, north=i), 0.0)
    home = item(0, north=-1.0, z=0.0)
    assert s.on_request_list(PEER, MISSION, home) == [("mission_count", (255, 190, 3, MISSION))]
    ((name, args),) = s.on_request(PEER, 0, MISSION, home)
    assert name == "mission_item_int" and args[-4] == home.x  # home, not the placeholder
    ((name, args),) = s.on_request(PEER, 1, MISSION, home, as_int=False)
    assert name == "mission_item" and args[4] == 22 and args[5] == 1  # current
    assert s.on_request(PEER, 9, MISSION, home)[0][1][2] == INVALID_SEQUENCE
    assert s.set_current(2) and s.current == 2 and not s.set_current(0)
    assert s.on_clear(PEER, MISSION)[0][1][2] == ACCEPTED and s.mission() == []


def test_fence_plan_becomes_zones():
    s = MissionStore(home_is_item0=False)
    square = [(-5, -5), (-5, 5), (5, 5), (5, -5)]  # north, east
    fence = [item(i, 5001, north=n, east=e, p1=4, mt=FENCE) for i, (n, e) in enumerate(square)]
    fence.append(item(4, 5004, north=2.0, east=2.0, p1=1.0, mt=FENCE))  # keep-out circle
    s.on_count(PEER, len(fence), FENCE, 0.0)
    for it in fence:
        out = s.on_item(PEER, it, 0.0)
    assert out[0][1][2] == ACCEPTED
    zones = fence_zones(s.plans[FENCE], O)
    assert [z.inclusion for z in zones] == [True, False]
    assert fence_zones_breach((0.0, 0.0, 1.0), zones) is None
    assert "outside" in fence_zones_breach((6.0, 0.0, 1.0), zones)
    assert "exclusion" in fence_zones_breach((2.0, 2.0, 1.0), zones)  # ENU (east 2, north 2)
    with pytest.raises(ValueError):
        fence_zones(fence[:2], O)  # a polygon cut short


def test_fence_zone_checks():
    with pytest.raises(ValueError):
        FenceZone(True, vertices=((0, 0), (1, 1)))
    with pytest.raises(ValueError):
        FenceZone(True, centre=(0.0, 0.0), radius=0.0)
    assert FenceZone(True, centre=(1.0, 1.0), radius=1.0).contains((1.5, 1.0))
