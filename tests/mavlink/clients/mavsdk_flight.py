"""A MAVSDK-Python flight (the gRPC API with its bundled mavsdk_server), run as a
subprocess by tests/mavlink/test_real_clients.py against a simulated vehicle.

    python mavsdk_flight.py URL PERSONALITY [MODULE]

URL is MAVSDK's connection (``udpout://127.0.0.1:PORT``), PERSONALITY ``arducopter`` or
``px4``, MODULE the package to import (``mavsdk_grpc``, the default, or ``mavsdk`` 3.x:
the same API). Every step prints one JSON line, ``{"step": ..., ...}``; an exception
prints ``{"error": ...}`` and exits 1. Every wait is on a condition (the telemetry
reaching what was asked) with a generous timeout, never a fixed time. This script
imports nothing of iarc_gym: it is the client's side only.

The flight: health ok; the telemetry rates asked for as ArduPilot needs them
(set_rate_attitude_quaternion, set_rate_landed_state, set_rate_home: ArduCopter streams
none of ATTITUDE_QUATERNION, EXTENDED_SYS_STATE and HOME_POSITION by itself; PX4 does) and
the quaternion, home, landed state and in-air flag on the ground; arm, takeoff to 2 m, the
landed state and in-air flag in the air; offboard (ArduCopter: GUIDED) velocity in NED
with the nose turned east, velocity in the body frame, a position target, back to Hold, a
two-waypoint mission with a speed (PX4: the Mission plugin; ArduPilot: MissionRaw with home
as item 0, as MAVSDK advises for ArduPilot), land, disarmed, the landed state on the
ground.
"""

from __future__ import annotations

import asyncio
import importlib
import json
import math
import sys
import time

TAKEOFF_M = 2.0
MISSION_SPEED = 0.8  # m/s, the mission items' speed (a DO_CHANGE_SPEED item)
WAIT_S = 60.0
"""Wall s, the longest wait for one condition (it only bounds a failing wait)."""
TOTAL_S = 500.0
"""Wall s, the longest whole flight."""
SETPOINT_PERIOD_S = 0.1


def report(step: str, **data) -> None:
    print(json.dumps({"step": step, **data}), flush=True)


async def first(stream, pred=lambda x: True, timeout=WAIT_S):
    """The first item of an async telemetry stream that meets ``pred``, within
    ``timeout`` wall s (``asyncio.TimeoutError`` otherwise)."""

    async def get():
        async for x in stream:
            if pred(x):
                return x

    return await asyncio.wait_for(get(), timeout)


class Latest:
    """The latest position/velocity (NED) and heading, kept by background tasks."""

    def __init__(self, drone):
        self.pv = self.heading = None
        tel = drone.telemetry
        self._tasks = [
            asyncio.ensure_future(self._keep("pv", tel.position_velocity_ned())),
            asyncio.ensure_future(self._keep("heading", tel.heading())),
        ]

    async def _keep(self, name, stream):
        async for x in stream:
            setattr(self, name, x)

    def close(self):
        for t in self._tasks:
            t.cancel()


async def stream_until(setter, setpoint, done, what, timeout=WAIT_S):
    """Send ``setpoint`` every SETPOINT_PERIOD_S wall s (a control loop; MAVSDK stops its
    own resending when it does not see PX4's offboard mode, as on ArduPilot) until
    ``done()`` holds; ``TimeoutError`` naming ``what`` after ``timeout``."""
    end = time.monotonic() + timeout
    while not done():
        if time.monotonic() > end:
            raise TimeoutError(f"{what} not reached within {timeout:g} s")
        await setter(setpoint)
        await asyncio.sleep(SETPOINT_PERIOD_S)


def raw_item(mission_raw, seq, lat, lon, alt, hold=0.0):
    """A NAV_WAYPOINT for MissionRaw (frame GLOBAL_RELATIVE_ALT_INT)."""
    return mission_raw.MissionItem(
        seq,
        6,
        16,
        int(seq == 0),
        1,
        hold,
        0.5,
        0.0,
        float("nan"),
        round(lat * 1e7),
        round(lon * 1e7),
        alt,
        0,
    )


def speed_item(mission_raw, seq, speed):
    """A DO_CHANGE_SPEED for MissionRaw (frame MISSION): ground speed ``speed`` m/s."""
    return mission_raw.MissionItem(seq, 2, 178, 0, 1, 1.0, speed, -1.0, 0.0, 0, 0, 0.0, 0)


def item(mission, lat, lon, alt, speed):
    nan = float("nan")
    cls = mission.MissionItem
    return cls(
        lat,
        lon,
        alt,
        speed,
        True,
        nan,
        nan,
        cls.CameraAction.NONE,
        nan,
        nan,
        0.5,
        nan,
        nan,
        cls.VehicleAction.NONE,
    )


async def telemetry_state(drone, step, landed):
    """One step's report of the landed state and in-air flag, once they read ``landed``
    (``ON_GROUND`` or ``IN_AIR``)."""
    tel = drone.telemetry
    state = await first(tel.landed_state(), lambda s: s.name == landed)
    air = await first(tel.in_air(), lambda a: a == (landed != "ON_GROUND"))
    report(step, landed_state=state.name, in_air=air)


async def fly(url: str, ardupilot: bool, module: str) -> None:
    mavsdk = importlib.import_module(module)
    mission = importlib.import_module(module + ".mission")
    mission_raw = importlib.import_module(module + ".mission_raw")
    offboard = importlib.import_module(module + ".offboard")
    drone = mavsdk.System()
    await drone.connect(system_address=url)
    latest = None
    try:
        await first(drone.core.connection_state(), lambda s: s.is_connected)
        report("connected", module=module)
        tel = drone.telemetry
        h = await first(
            tel.health(),
            lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
        )
        report("health", local=h.is_local_position_ok, armable=h.is_armable)

        # ArduPilot streams none of these by itself: a client asks for them
        await tel.set_rate_attitude_quaternion(10.0)
        await tel.set_rate_landed_state(2.0)
        await tel.set_rate_home(1.0)
        report("telemetry_rates", ok=True)
        q = await first(tel.attitude_quaternion())
        home = await first(tel.home())
        report("quaternion", w=q.w, x=q.x, y=q.y, z=q.z)
        report("home", lat=home.latitude_deg, lon=home.longitude_deg, alt=home.absolute_altitude_m)
        await telemetry_state(drone, "on_ground", "ON_GROUND")
        latest = Latest(drone)

        await drone.action.set_takeoff_altitude(TAKEOFF_M)
        await drone.action.arm()
        await first(tel.armed(), bool)
        report("armed")
        await drone.action.takeoff()
        p = await first(tel.position(), lambda p: p.relative_altitude_m > 1.8)
        report("takeoff", alt=p.relative_altitude_m)
        await telemetry_state(drone, "in_air", "IN_AIR")

        off = drone.offboard
        hold_east = offboard.VelocityNedYaw(0.0, 0.0, 0.0, 90.0)
        await off.set_velocity_ned(hold_east)
        await off.start()

        def turned():
            hd = latest.heading
            return hd is not None and abs((hd.heading_deg - 90.0 + 180.0) % 360.0 - 180.0) < 2

        await stream_until(off.set_velocity_ned, hold_east, turned, "the nose east")

        def moving(vn, ve):
            def done():
                pv = latest.pv
                v = None if pv is None else pv.velocity
                return (
                    v is not None and abs(v.north_m_s - vn) < 0.03 and abs(v.east_m_s - ve) < 0.03
                )

            return done

        north = offboard.VelocityNedYaw(1.0, 0.0, 0.0, 90.0)
        await stream_until(off.set_velocity_ned, north, moving(1.0, 0.0), "1 m/s north")
        pv, hd = latest.pv, latest.heading
        report(
            "velocity_ned",
            vn=pv.velocity.north_m_s,
            ve=pv.velocity.east_m_s,
            heading=hd.heading_deg,
        )
        body = offboard.VelocityBodyYawspeed(1.0, 0.0, 0.0, 0.0)  # forward, the nose east
        await stream_until(off.set_velocity_body, body, moving(0.0, 1.0), "1 m/s forward")
        pv = latest.pv
        report("velocity_body", vn=pv.velocity.north_m_s, ve=pv.velocity.east_m_s)
        target = offboard.PositionNedYaw(1.0, -1.0, -TAKEOFF_M, 90.0)

        def there():
            pv = latest.pv
            if pv is None:
                return False
            p, v = pv.position, pv.velocity
            off_m = math.dist((p.north_m, p.east_m, p.down_m), (1.0, -1.0, -TAKEOFF_M))
            return off_m < 0.05 and math.hypot(v.north_m_s, v.east_m_s, v.down_m_s) < 0.05

        await stream_until(off.set_position_ned, target, there, "the position target")
        pv = latest.pv
        report("position", n=pv.position.north_m, e=pv.position.east_m, d=pv.position.down_m)
        await off.stop()
        fm = await first(tel.flight_mode(), lambda m: str(m) == "HOLD")
        report("hold", mode=str(fm))

        here = await first(tel.position())
        dlat = 3.0 / 111_320.0  # 3 m north
        dlon = 3.0 / (111_320.0 * math.cos(math.radians(here.latitude_deg)))
        wps = [
            (here.latitude_deg + dlat, here.longitude_deg),
            (here.latitude_deg + dlat, here.longitude_deg + dlon),
        ]
        if ardupilot:  # MAVSDK's own advice: MissionRaw, with ArduPilot's home as item 0
            raw = drone.mission_raw
            items = [raw_item(mission_raw, 0, here.latitude_deg, here.longitude_deg, 0.0, 0.0)]
            items.append(speed_item(mission_raw, 1, MISSION_SPEED))
            items += [
                raw_item(mission_raw, i + 2, lat, lon, TAKEOFF_M)
                for i, (lat, lon) in enumerate(wps)
            ]
            await raw.upload_mission(items)
            report("mission_uploaded", items=len(items))
            await raw.start_mission()
            prog = await first(raw.mission_progress(), lambda m: m.current == m.total, 2 * WAIT_S)
            finished = await raw.is_mission_finished()
        else:
            plan = mission.MissionPlan(
                [item(mission, lat, lon, TAKEOFF_M, MISSION_SPEED) for lat, lon in wps]
            )
            await drone.mission.upload_mission(plan)
            report("mission_uploaded", items=len(plan.mission_items))
            await drone.mission.start_mission()
            prog = await first(
                drone.mission.mission_progress(), lambda m: m.current == m.total, 2 * WAIT_S
            )
            finished = await drone.mission.is_mission_finished()
        pv = await first(tel.position_velocity_ned())
        report(
            "mission",
            current=prog.current,
            total=prog.total,
            finished=finished,
            n=pv.position.north_m,
            e=pv.position.east_m,
        )

        await drone.action.land()
        await first(tel.armed(), lambda a: not a, 2 * WAIT_S)
        p = await first(tel.position())
        report("landed", alt=p.relative_altitude_m)
        await telemetry_state(drone, "on_ground_again", "ON_GROUND")
    finally:
        if latest is not None:
            latest.close()
        drone._stop_mavsdk_server()


def main() -> int:
    url, ardupilot = sys.argv[1], sys.argv[2] == "arducopter"
    module = sys.argv[3] if len(sys.argv) > 3 else "mavsdk_grpc"
    try:
        asyncio.run(asyncio.wait_for(fly(url, ardupilot, module), TOTAL_S))
    except BaseException as e:  # noqa: BLE001 - reported to the test, which fails on it
        print(json.dumps({"error": f"{type(e).__name__}: {e}"}), flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
