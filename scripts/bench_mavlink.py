"""Figures of the MAVLink adapter against the simulated vehicle on loopback UDP.

python scripts/bench_mavlink.py [--personality arducopter] [--trials 200]

Prints (never asserts):

- the sustained velocity-setpoint rate the adapter sends through its safety layer, and
  the rate the vehicle receives;
- command-to-telemetry latency: COMMAND_LONG to its COMMAND_ACK, and a velocity step to
  the first LOCAL_POSITION_NED showing the vehicle moving (plant response included);
- parameter-fetch latency (PARAM_REQUEST_READ to PARAM_VALUE) for one and for six
  parameters, beside the thesis' table 5.1 (0.29 s on average over a 57600 baud radio,
  about 5.3 parameters received per fetch).

The simulated vehicle runs in real time (time scale 1) and handles messages once per
loop (``--physics-dt``, 20 ms by default), which bounds the latencies from below; a
real autopilot's scheduler and radio add their own delays.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from iarc_gym.mavlink.safety import SafetyParams
from iarc_gym.mavlink.sim_vehicle import SimVehicle, SimVehicleParams
from iarc_gym.mavlink.vehicle import LinkParams, MavlinkVehicle

THESIS_PARAM_FETCH_S = 0.293
"""Table 5.1, total average time to receive parameters, s (2150 trials)."""
SIX_PARAMS = ["RC1_MIN", "RC1_MAX", "RC3_MIN", "RC3_MAX", "RC1_TRIM", "RC3_TRIM"]


def summary(xs_s: list[float]) -> str:
    ms = [x * 1000 for x in xs_s]
    return (
        f"mean {statistics.fmean(ms):7.2f} ms  median {statistics.median(ms):7.2f} ms  "
        f"p95 {np.percentile(ms, 95):7.2f} ms  (n={len(ms)})"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--personality", default="arducopter", choices=["arducopter", "px4"])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--rate-seconds", type=float, default=3.0)
    ap.add_argument(
        "--physics-dt", type=float, default=0.02, help="the simulated vehicle's loop, s"
    )
    args = ap.parse_args()

    sim = SimVehicle(
        personality=args.personality, params=SimVehicleParams(physics_dt_s=args.physics_dt)
    )
    link = LinkParams(telemetry_rate_hz=50.0)
    safety = SafetyParams(max_delta_speed=10.0)
    v = MavlinkVehicle(
        f"udpout:127.0.0.1:{sim.port}", allow_actuation=True, link=link, safety=safety
    )
    try:
        print(
            f"personality {args.personality}, telemetry via {v.telemetry_method}, "
            f"vehicle loop {args.physics_dt * 1000:g} ms"
        )
        v.set_control_mode()
        v.arm()
        v.takeoff(1.5)

        # sustained setpoint rate
        n0, r0 = v.setpoints_sent, sim.setpoints_received
        t0 = time.monotonic()
        while time.monotonic() - t0 < args.rate_seconds:
            v.command_velocity([0.0, 0.0, 0.0])
        dt = time.monotonic() - t0
        time.sleep(0.1)
        sent = (v.setpoints_sent - n0) / dt
        got = (sim.setpoints_received - r0) / dt
        print(f"setpoints: sent {sent:9.0f} /s, received by the vehicle {got:9.0f} /s")

        # COMMAND_LONG -> COMMAND_ACK
        rtts = []
        for _ in range(args.trials):
            t = time.monotonic()
            v.command(511, 32, 1e6 / link.telemetry_rate_hz)
            rtts.append(time.monotonic() - t)
            v.command_velocity([0.0, 0.0, 0.0])
        print(f"command -> ack:             {summary(rtts)}")

        # velocity step -> telemetry shows motion
        steps = []
        for i in range(10):
            sign = 1.0 if i % 2 == 0 else -1.0
            for _ in range(20):  # settle at rest, 1 s
                v.command_velocity([0.0, 0.0, 0.0])
                time.sleep(0.05)
            t = time.monotonic()
            while time.monotonic() - t < 2.0:
                v.command_velocity([sign * 1.0, 0.0, 0.0])
                tel = v.telemetry
                if tel.velocity_enu is not None and sign * tel.velocity_enu[0] > 0.05:
                    steps.append(tel.position_time - t)
                    break
                time.sleep(0.002)
        print(f"setpoint -> moving in LPN:  {summary(steps)}")

        # parameter fetch (the thesis' appendix C fetch: requests first, then answers)
        one, six, counts = [], [], []
        for _ in range(args.trials):
            t = time.monotonic()
            v.get_params(["GUID_TIMEOUT" if args.personality == "arducopter" else "NAV_DLL_ACT"])
            one.append(time.monotonic() - t)
            t = time.monotonic()
            got = v.get_params(SIX_PARAMS)
            six.append(time.monotonic() - t)
            counts.append(sum(x is not None for x in got.values()))
            v.command_velocity([0.0, 0.0, 0.0])
        print(f"param fetch, 1 parameter:   {summary(one)}")
        print(
            f"param fetch, 6 parameters:  {summary(six)}, {statistics.fmean(counts):.2f} received"
        )
        print(
            f"thesis table 5.1 (57600 baud radio): mean {THESIS_PARAM_FETCH_S * 1000:.0f} ms, "
            "5.32 parameters received; loopback is "
            f"{THESIS_PARAM_FETCH_S / statistics.fmean(six):.0f}x faster"
        )
        v.land(wait=True)
    finally:
        v.close()
        sim.stop()


if __name__ == "__main__":
    main()
