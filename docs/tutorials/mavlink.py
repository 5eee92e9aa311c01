"""Flying the simulated MAVLink vehicle: start the suite's simulated ArduCopter on a
loopback UDP port, then fly it as a ground station does, with pymavlink: GUIDED, arm,
take off to 1.5 m, a velocity setpoint, land (docs/tutorials/mavlink.md, docs/mavlink.md).
Needs the `mavlink` extra: pip install 'iarc-gym[mavlink]'."""

import os
import time

os.environ.setdefault("MAVLINK20", "1")  # MAVLink 2, as both autopilots speak: before pymavlink

from pymavlink import mavutil  # noqa: E402

from iarc_gym.mavlink.sim_vehicle import SimVehicle  # noqa: E402

SMALL = os.environ.get("IARC_GYM_TUTORIAL_SMALL") == "1"  # the tests' small budget
DEADLINE_S = 120.0  # wall s: only bounds a wait that fails (a loaded machine is slow)

# --8<-- [start:sim]
# the same vehicle as `iarc-gym sim-vehicle --personality arducopter --listen --port 0`,
# here in this process, 5 simulated seconds per wall second
sim = SimVehicle("udpin:127.0.0.1:0", personality="arducopter", time_scale=5.0)
print("simulated ArduCopter listening on UDP port", sim.port)
# --8<-- [end:sim]

# --8<-- [start:connect]
gcs = mavutil.mavlink_connection(
    f"udpout:127.0.0.1:{sim.port}", source_system=255, source_component=190
)
gcs.mav.heartbeat_send(6, 8, 0, 0, 4)  # a GCS heartbeat: the vehicle now knows our port
hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=DEADLINE_S)
print("vehicle heartbeat: autopilot", hb.autopilot, "mode number", hb.custom_mode)


def wait_for(kind, cond=lambda m: True, what=""):
    """The next `kind` message meeting `cond`, failing after DEADLINE_S wall s."""
    end = time.monotonic() + DEADLINE_S
    while time.monotonic() < end:
        m = gcs.recv_match(type=kind, blocking=True, timeout=0.1)
        if m is not None and cond(m):
            return m
    raise TimeoutError(f"no {what or kind} within {DEADLINE_S:g} s")


def command(cmd, *params):
    """COMMAND_LONG `cmd` with up to 7 params; its COMMAND_ACK's result (0: accepted)."""
    p = list(params) + [0.0] * (7 - len(params))
    gcs.mav.command_long_send(1, 1, cmd, 0, *p)
    return wait_for("COMMAND_ACK", lambda m: m.command == cmd).result


# --8<-- [end:connect]

# --8<-- [start:fly]
C = mavutil.mavlink
# wait for the position estimate (the EKF's boot, as on a real ArduCopter)
while command(C.MAV_CMD_COMPONENT_ARM_DISARM, 1) != C.MAV_RESULT_ACCEPTED:
    gcs.mav.heartbeat_send(6, 8, 0, 0, 4)
    time.sleep(0.2)
GUIDED, LAND = 4, 9  # ArduCopter's mode numbers
assert command(C.MAV_CMD_DO_SET_MODE, 1, GUIDED) == C.MAV_RESULT_ACCEPTED
assert command(C.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.5) == C.MAV_RESULT_ACCEPTED
up = wait_for("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 1400, "1.4 m of altitude")
print("airborne at", up.relative_alt / 1000, "m")

# 1 m/s north in the local NED frame (type mask 3527: velocities only), streamed
# as a control loop does, until the vehicle flies it
end = time.monotonic() + DEADLINE_S
while True:
    gcs.mav.set_position_target_local_ned_send(
        0, 1, 1, C.MAV_FRAME_LOCAL_NED, 3527, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0
    )
    m = gcs.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.1)
    if m is not None and m.vx > 0.9:
        print(f"flying north at {m.vx:.2f} m/s")
        break
    assert time.monotonic() < end, "the vehicle did not take the velocity setpoint"

assert command(C.MAV_CMD_DO_SET_MODE, 1, LAND) == C.MAV_RESULT_ACCEPTED
wait_for("HEARTBEAT", lambda m: not m.base_mode & C.MAV_MODE_FLAG_SAFETY_ARMED, "disarm")
print("landed and disarmed at", sim.position_enu.round(2), "(local ENU, m)")
gcs.close()
sim.stop()
# --8<-- [end:fly]
