"""Missions and fences on the simulated vehicle over the MAVLink mission protocol: upload,
download, clear, set current, a waypoint mission flown in AUTO / AUTO.MISSION, and an
uploaded fence enforced in flight."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from mavlink_helpers import put_in_flight, wait_until

FAST = 20.0
MISSION, FENCE = 0, 1
ACCEPTED = 0


def plan(sim, personality, points, land=True):
    """Mission items (command, frame, north, east, alt) for ``points`` (north, east, alt m
    relative to home), after a takeoff to the first altitude, then a landing at the last
    point (or a return to launch); ArduPilot's item 0 is home."""
    items = [(16, 0, 0.0, 0.0, 0.0)] if personality == "arducopter" else []
    items.append((22, 3, 0.0, 0.0, points[0][2]))
    items += [(16, 3, n, e, a) for n, e, a in points]
    n, e, _ = points[-1]
    items.append((21, 3, n, e, 0.0) if land else (20, 2, 0.0, 0.0, 0.0))
    return items


def patient(sim):
    """The vehicle asks again for a missing item only after far longer than a loaded
    machine takes to answer (its resends: tests/mavlink/test_mission.py)."""
    sim.missions.retry_s = 1e6


def upload(g, sim, items, mission_type=MISSION):
    """Upload ``items`` (command, frame, north, east, alt[, param1]) as the mission
    protocol does; the final MISSION_ACK."""
    patient(sim)
    g.mav.mission_count_send(1, 1, len(items), mission_type)
    while True:
        m = g.recv("MISSION_REQUEST_INT")
        ack = next((x for x in g.seen if x.get_type() == "MISSION_ACK"), None)
        if ack is not None:
            g.seen.remove(ack)
            return ack
        assert m is not None, "the vehicle asked for no item"
        g.seen.remove(m)
        cmd, frame, n, e, alt, *p1 = items[m.seq]
        lat, lon, _ = sim.origin.to_geodetic((n, e, 0.0))
        g.mav.mission_item_int_send(
            1,
            1,
            m.seq,
            frame,
            cmd,
            0,
            1,
            (p1 or [0.0])[0],
            0,
            0,
            0,
            round(lat * 1e7),
            round(lon * 1e7),
            alt,
            mission_type,
        )
        if m.seq == len(items) - 1:
            ack = g.recv("MISSION_ACK")
            assert ack is not None
            return ack


def download(g, mission_type=MISSION):
    g.mav.mission_request_list_send(1, 1, mission_type)
    count = g.recv("MISSION_COUNT").count
    items = []
    for seq in range(count):
        g.mav.mission_request_int_send(1, 1, seq, mission_type)
        items.append(g.recv("MISSION_ITEM_INT", cond=lambda m, s=seq: m.seq == s))
    g.mav.mission_ack_send(1, 1, ACCEPTED, mission_type)
    return items


def test_upload_download_clear_and_set_current(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    items = plan(sim, personality, [(3.0, 0.0, 1.5), (3.0, 3.0, 1.5)])
    assert upload(g, sim, items).type == ACCEPTED
    got = download(g)
    assert [m.command for m in got] == [it[0] for it in items]
    home_lat, _, _ = sim.origin.to_geodetic((0.0, 0.0, 0.0))
    assert got[-2].z == 1.5 and got[-2].x > round(home_lat * 1e7)  # 3 m north
    first = 1 if personality == "arducopter" else 0
    assert got[first].current == 1  # flown next
    g.mav.mission_set_current_send(1, 1, first + 2)
    assert g.recv("MISSION_CURRENT", cond=lambda m: m.seq == first + 2) is not None
    g.mav.mission_clear_all_send(1, 1, MISSION)
    assert g.recv("MISSION_ACK").type == ACCEPTED
    assert len(download(g)) == first  # ArduPilot still reports home as item 0


def test_auto_needs_a_mission(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    assert g.command(300).result == 4  # MISSION_START: FAILED
    assert any("mission" in t.lower() for t in g.texts())  # sent before the ack


def test_a_waypoint_mission_is_flown_and_lands(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    points = [(3.0, 0.0, 1.5), (3.0, 3.0, 1.5)]
    assert upload(g, sim, plan(sim, personality, points)).type == ACCEPTED
    if personality == "arducopter":  # arm in GUIDED, then MISSION_START: AUTO
        assert g.command(176, 1, 4).result == ACCEPTED
        assert g.command(400, 1).result == ACCEPTED
        assert g.command(300).result == ACCEPTED and sim.mode == "AUTO"
    else:  # PX4 arms in AUTO.MISSION and takes off
        assert g.command(176, 1, 4, 4).result == ACCEPTED
        assert g.command(400, 1).result == ACCEPTED
    visited, reached = [], []

    def landed():
        g.heartbeat()
        while (m := g.conn.recv_match(blocking=False)) is not None:  # keep up with it
            if m.get_type() == "MISSION_ITEM_REACHED":
                reached.append(m.seq)
        p = sim.position_enu
        for i, (n, e, a) in enumerate(points):
            if np.linalg.norm(p - (e, n, a)) < 0.6 and i not in visited:
                visited.append(i)
        return sim.t > 1.0 and not sim.armed

    wait_until(landed, what="the mission to end on the floor")
    assert visited == [0, 1]
    reached += [m.seq for m in g.seen if m.get_type() == "MISSION_ITEM_REACHED"]
    wait_until(lambda: landed() or len(set(reached)) == 4, what="the last reach")
    first = 1 if personality == "arducopter" else 0
    assert sorted(set(reached)) == list(range(first, first + 4))  # takeoff, 2 wp, land
    assert np.linalg.norm(sim.position_enu[:2] - (3.0, 3.0)) < 0.5  # landed at the last


def test_an_uploaded_fence_drops_targets_beyond_it_and_acts_on_a_breach(make_sim, gcs, personality):
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    square = [(-3.0, -3.0), (-3.0, 3.0), (3.0, 3.0), (3.0, -3.0)]  # north, east
    fence = [(5001, 3, n, e, 0.0, 4.0) for n, e in square]
    assert upload(g, sim, fence, FENCE).type == ACCEPTED
    assert len(sim._fence) == 1
    control = "GUIDED" if personality == "arducopter" else "OFFBOARD"
    put_in_flight(sim, control)
    # a position target beyond the fence: dropped with a STATUSTEXT
    g.mav.set_position_target_local_ned_send(
        0, 1, 1, 1, 0b110111111000, 5.0, 0, -1.5, 0, 0, 0, 0, 0, 0, 0, 0
    )

    def dropped():
        g.velocity()  # PX4 wants the stream to go on
        return g.recv("STATUSTEXT", timeout=0.01, cond=lambda m: "fence" in m.text)

    wait_until(dropped, what="the STATUSTEXT of the dropped target")
    assert sim.target is None or not sim.target.has_position  # not the position beyond

    def fly_out():
        if sim.mode == control:
            g.velocity(vx=2.0)  # north, out of the fence
        return sim.mode != control

    wait_until(fly_out, interval=0.01, what="the fence breach")
    assert sim.mode == ("RTL" if personality == "arducopter" else "AUTO.LOITER")
    assert sim.position_enu[1] > 3.0
    if personality == "arducopter":  # FENCE_ENABLE 0: the same target is taken
        with sim._lock:
            sim.param_table["FENCE_ENABLE"] = (0, 6)
            sim._enter_mode("GUIDED")
        g.mav.set_position_target_local_ned_send(
            0, 1, 1, 1, 0b110111111000, 5.0, 0, -1.5, 0, 0, 0, 0, 0, 0, 0, 0
        )
        wait_until(lambda: sim.target is not None and sim.target.has_position, what="taken")


def test_a_finished_mission_starts_again(make_sim, gcs):
    sim = make_sim("arducopter", time_scale=FAST)
    g = gcs(sim)
    with sim._lock:
        sim.missions.on_count((255, 190), 2, 0, sim.t)
        for seq in (0, 1):
            sim.missions.on_item((255, 190), replace(sim._home_item(), seq=seq), sim.t)
        sim.missions.current = 2  # done
    assert g.command(176, 1, 3).result == ACCEPTED and sim.missions.current == 1


def test_a_mission_ending_in_return_to_launch_lands_at_home(make_sim, gcs):
    sim = make_sim("px4", time_scale=FAST)
    g = gcs(sim)
    with sim._lock:
        sim.param_table["RTL_RETURN_ALT"] = (2.0, 9)
    items = plan(sim, "px4", [(2.0, 2.0, 1.0)], land=False)
    assert upload(g, sim, items).type == ACCEPTED
    assert g.command(176, 1, 4, 4).result == ACCEPTED and g.command(400, 1).result == ACCEPTED
    top = [0.0]

    def landed():
        g.heartbeat()
        g.conn.recv_match(blocking=False)
        top[0] = max(top[0], sim.position_enu[2])
        return sim.t > 1.0 and not sim.armed

    wait_until(landed, what="the return and landing")
    assert top[0] > 1.9  # climbed to RTL_RETURN_ALT on the way home
    assert np.linalg.norm(sim.position_enu[:2]) < 0.5  # home: where it armed


def test_do_change_speed_sets_the_speed_of_the_next_waypoints(make_sim, gcs, personality):
    """MAV_CMD_DO_CHANGE_SPEED (178, frame MISSION, as MAVSDK sends it) is taken at
    upload and flies the waypoints after it at its param2 (m/s)."""
    sim = make_sim(personality, time_scale=FAST)
    g = gcs(sim)
    items = plan(sim, personality, [(0.0, 0.0, 1.5), (8.0, 0.0, 1.5)])
    wp = len(items) - 2  # the far waypoint
    items.insert(wp, (178, 2, 0.0, 0.0, 0.0))
    patient(sim)
    g.mav.mission_count_send(1, 1, len(items), MISSION)
    while (m := g.recv("MISSION_REQUEST_INT")) is not None:
        cmd, frame, n, e, alt = items[m.seq]
        lat, lon, _ = sim.origin.to_geodetic((n, e, 0.0))
        p2 = 0.4 if cmd == 178 else 0.0  # m/s
        g.mav.mission_item_int_send(
            1,
            1,
            m.seq,
            frame,
            cmd,
            0,
            1,
            1.0 if cmd == 178 else 0,
            p2,
            -1 if cmd == 178 else 0,
            0,
            round(lat * 1e7),
            round(lon * 1e7),
            alt,
            MISSION,
        )
        if m.seq == len(items) - 1:
            break
    ack = g.recv("MISSION_ACK")
    assert ack is not None and ack.type == ACCEPTED
    assert [it.command for it in sim.missions.mission()][-3:] == [178, 16, 21]
    if personality == "arducopter":
        assert g.command(176, 1, 4).result == ACCEPTED
        assert g.command(400, 1).result == ACCEPTED
        assert g.command(300).result == ACCEPTED
    else:
        assert g.command(176, 1, 4, 4).result == ACCEPTED
        assert g.command(400, 1).result == ACCEPTED
    speeds = []

    def cruising():
        g.heartbeat()
        if sim.missions.current == wp + 1 and 2.0 < sim.position_enu[1] < 6.0:
            speeds.append(float(np.hypot(*sim.velocity_enu[:2])))
        return len(speeds) >= 20

    wait_until(cruising, what="the leg flown after DO_CHANGE_SPEED")
    assert max(speeds) < 0.45  # the cruise speed is 5 m/s and the hold speed 1 m/s
    assert min(speeds) > 0.3
