"""The simulated vehicle flown by MAVSDK-Python (its gRPC API with the bundled
mavsdk_server): arm, take off, offboard velocity, land (docs/tutorials/mavlink.md).
Needs the `mavlink` and `clients` extras: pip install 'iarc-gym[mavlink,clients]'."""

import asyncio

import mavsdk_grpc as mavsdk
import pymavlink  # noqa: F401  (the simulated vehicle's MAVLink: the `mavlink` extra)
from mavsdk_grpc.offboard import VelocityNedYaw

from iarc_gym.mavlink.sim_vehicle import SimVehicle

WAIT_S = 120.0  # wall s: only bounds a wait that fails (a loaded machine is slow)


async def first(stream, pred=lambda x: True):
    """The first item of a telemetry stream that meets `pred`, within WAIT_S wall s."""

    async def get():
        async for x in stream:
            if pred(x):
                return x

    return await asyncio.wait_for(get(), WAIT_S)


# --8<-- [start:fly]
async def fly(port: int) -> None:
    drone = mavsdk.System()  # starts its bundled mavsdk_server
    await drone.connect(system_address=f"udpout://127.0.0.1:{port}")
    tel = drone.telemetry
    await first(drone.core.connection_state(), lambda s: s.is_connected)
    await first(tel.health(), lambda h: h.is_global_position_ok and h.is_armable)
    await drone.action.set_takeoff_altitude(1.5)
    await drone.action.arm()
    await drone.action.takeoff()
    p = await first(tel.position(), lambda p: p.relative_altitude_m > 1.4)
    print(f"airborne at {p.relative_altitude_m:.2f} m")

    # offboard (GUIDED on ArduCopter): 1 m/s north, resent every 0.1 s as a control loop
    north = VelocityNedYaw(1.0, 0.0, 0.0, 0.0)
    await drone.offboard.set_velocity_ned(north)
    await drone.offboard.start()

    async def until_north():
        async for pv in tel.position_velocity_ned():
            if pv.velocity.north_m_s > 0.9:
                return pv
            await drone.offboard.set_velocity_ned(north)

    pv = await asyncio.wait_for(until_north(), WAIT_S)
    print(f"flying north at {pv.velocity.north_m_s:.2f} m/s")
    await drone.offboard.stop()

    await drone.action.land()
    await first(tel.armed(), lambda armed: not armed)
    print("landed and disarmed")


sim = SimVehicle("udpin:127.0.0.1:0", personality="arducopter", time_scale=3.0)
try:
    asyncio.run(fly(sim.port))
finally:
    sim.stop()
# --8<-- [end:fly]
