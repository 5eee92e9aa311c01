"""A MAVSDK-Python flight (mavsdk-grpc, gRPC with its bundled mavsdk_server), run as a
subprocess by tests/mavlink/test_real_clients.py against a simulated vehicle.

    python mavsdk_flight.py URL SPEED_UP PERSONALITY

URL is MAVSDK's connection (``udpout://127.0.0.1:PORT``), SPEED_UP the vehicle's time
scale (simulated s per wall s; the waits below are in vehicle seconds), PERSONALITY
``arducopter`` or ``px4``. Every step
prints one JSON line, ``{"step": ..., ...}``; an exception prints ``{"error": ...}`` and
exits 1. Every wait has a timeout. This script imports nothing of iarc_gym: it is the
client's side only.

The flight: health ok, arm, takeoff to 2 m, offboard (ArduCopter: GUIDED) velocity in
NED with the nose turned east, velocity in the body frame, a position target, back to
Hold, a two-waypoint mission with a speed (PX4: the Mission plugin; ArduPilot: MissionRaw
with home as item 0, as MAVSDK advises for ArduPilot), land, disarmed.
"""

from __future__ import annotations

import asyncio
import json
import math
import sys
import time

from mavsdk_grpc import System, mission_raw
from mavsdk_grpc.mission import MissionItem, MissionPlan
from mavsdk_grpc.offboard import PositionNedYaw, VelocityBodyYawspeed, VelocityNedYaw

TAKEOFF_M = 2.0
MISSION_SPEED = 0.8  # m/s, the mission items' speed (a DO_CHANGE_SPEED item)


def report(step: str, **data) -> None:
    print(json.dumps({"step": step, **data}), flush=True)


async def first(stream, pred=lambda x: True, timeout=10.0):
    """The first item of an async telemetry stream that meets ``pred``, within
    ``timeout`` wall s (``asyncio.TimeoutError`` otherwise)."""

    async def get():
        async for x in stream:
            if pred(x):
                return x

    return await asyncio.wait_for(get(), timeout)


async def stream_for(drone, setter, setpoint, seconds):
    """Send ``setpoint`` every 0.1 s for ``seconds`` wall s (a control loop; MAVSDK
    stops its own resending when it does not see PX4's offboard mode, as on ArduPilot)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        await setter(setpoint)
        await asyncio.sleep(0.1)


def raw_item(seq, lat, lon, alt, hold=0.0):
    """A NAV_WAYPOINT for MissionRaw (frame GLOBAL_RELATIVE_ALT_INT)."""
    return mission_raw.MissionItem(seq, 6, 16, int(seq == 0), 1, hold, 0.5, 0.0, float("nan"),
                                   round(lat * 1e7), round(lon * 1e7), alt, 0)  # fmt: skip


def speed_item(seq, speed):
    """A DO_CHANGE_SPEED for MissionRaw (frame MISSION): ground speed ``speed`` m/s."""
    return mission_raw.MissionItem(seq, 2, 178, 0, 1, 1.0, speed, -1.0, 0.0, 0, 0, 0.0, 0)


def item(lat, lon, alt, speed):
    nan = float("nan")
    return MissionItem(lat, lon, alt, speed, True, nan, nan, MissionItem.CameraAction.NONE,
                       nan, nan, 0.5, nan, nan, MissionItem.VehicleAction.NONE)  # fmt: skip


async def fly(url: str, k: float, ardupilot: bool) -> None:
    drone = System()
    await drone.connect(system_address=url)
    try:
        await first(drone.core.connection_state(), lambda s: s.is_connected, 20.0)
        report("connected")
        h = await first(
            drone.telemetry.health(),
            lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
        )
        report("health", local=h.is_local_position_ok, armable=h.is_armable)
        await drone.action.set_takeoff_altitude(TAKEOFF_M)
        await drone.action.arm()
        await first(drone.telemetry.armed(), bool)
        report("armed")
        await drone.action.takeoff()
        p = await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 1.8, 20.0)
        report("takeoff", alt=p.relative_altitude_m)

        off = drone.offboard
        await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 90.0))
        await off.start()
        await stream_for(drone, off.set_velocity_ned, VelocityNedYaw(0.0, 0.0, 0.0, 90.0), 4 / k)
        await stream_for(drone, off.set_velocity_ned, VelocityNedYaw(1.0, 0.0, 0.0, 90.0), 3 / k)
        pv = await first(drone.telemetry.position_velocity_ned())
        hd = await first(drone.telemetry.heading())
        report("velocity_ned", vn=pv.velocity.north_m_s, ve=pv.velocity.east_m_s,
               heading=hd.heading_deg)  # fmt: skip
        body = VelocityBodyYawspeed(1.0, 0.0, 0.0, 0.0)  # forward, the nose east
        await stream_for(drone, off.set_velocity_body, body, 3 / k)
        pv = await first(drone.telemetry.position_velocity_ned())
        report("velocity_body", vn=pv.velocity.north_m_s, ve=pv.velocity.east_m_s)
        target = PositionNedYaw(1.0, -1.0, -TAKEOFF_M, 90.0)
        await stream_for(drone, off.set_position_ned, target, 8 / k)
        pv = await first(drone.telemetry.position_velocity_ned())
        report("position", n=pv.position.north_m, e=pv.position.east_m, d=pv.position.down_m)
        await off.stop()
        fm = await first(drone.telemetry.flight_mode(), lambda m: str(m) == "HOLD")
        report("hold", mode=str(fm))

        here = await first(drone.telemetry.position())
        dlat = 3.0 / 111_320.0  # 3 m north
        dlon = 3.0 / (111_320.0 * math.cos(math.radians(here.latitude_deg)))
        wps = [(here.latitude_deg + dlat, here.longitude_deg),
               (here.latitude_deg + dlat, here.longitude_deg + dlon)]  # fmt: skip
        if ardupilot:  # MAVSDK's own advice: MissionRaw, with ArduPilot's home as item 0
            raw = drone.mission_raw
            items = [raw_item(0, here.latitude_deg, here.longitude_deg, 0.0, 0.0)]
            items.append(speed_item(1, MISSION_SPEED))
            items += [raw_item(i + 2, lat, lon, TAKEOFF_M) for i, (lat, lon) in enumerate(wps)]
            await raw.upload_mission(items)
            report("mission_uploaded", items=len(items))
            await raw.start_mission()
            prog = await first(raw.mission_progress(), lambda m: m.current == m.total, 60.0)
            finished = await raw.is_mission_finished()
        else:
            plan = MissionPlan([item(lat, lon, TAKEOFF_M, MISSION_SPEED) for lat, lon in wps])
            await drone.mission.upload_mission(plan)
            report("mission_uploaded", items=len(plan.mission_items))
            await drone.mission.start_mission()
            prog = await first(drone.mission.mission_progress(), lambda m: m.current == m.total,
                               60.0)  # fmt: skip
            finished = await drone.mission.is_mission_finished()
        pv = await first(drone.telemetry.position_velocity_ned())
        report("mission", current=prog.current, total=prog.total, finished=finished,
               n=pv.position.north_m, e=pv.position.east_m)  # fmt: skip

        await drone.action.land()
        await first(drone.telemetry.armed(), lambda a: not a, 60.0)
        p = await first(drone.telemetry.position())
        report("landed", alt=p.relative_altitude_m)
    finally:
        drone._stop_mavsdk_server()


def main() -> int:
    url, k, ardupilot = sys.argv[1], float(sys.argv[2]), sys.argv[3] == "arducopter"
    try:
        asyncio.run(asyncio.wait_for(fly(url, k, ardupilot), 150.0))
    except BaseException as e:  # noqa: BLE001 - reported to the test, which fails on it
        print(json.dumps({"error": f"{type(e).__name__}: {e}"}), flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
