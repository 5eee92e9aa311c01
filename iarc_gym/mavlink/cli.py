"""The ``fly`` and ``sim-vehicle`` subcommands of ``iarc-gym``.

iarc-gym sim-vehicle --personality arducopter --port 14550
iarc-gym fly --connect udpin:127.0.0.1:14550 --policy greedy_touch --hil --allow-actuation

:func:`add_parsers` adds both to an ``argparse`` subparsers object.
"""

from __future__ import annotations

import argparse
import time

__all__ = ["add_parsers", "cmd_fly", "cmd_sim_vehicle"]


def cmd_sim_vehicle(args: argparse.Namespace) -> int:
    """Run a simulated vehicle until interrupted (or for ``--duration`` s)."""
    from .sim_vehicle import SimVehicle

    kind = "udpin" if args.listen else "udpout"
    url = f"{kind}:{args.host}:{args.port}"
    sim = SimVehicle(url, personality=args.personality, time_scale=args.time_scale)
    where = "listening on" if args.listen else "sending to a ground station at"
    print(f"simulated {args.personality} vehicle {where} {args.host}:{args.port} (Ctrl-C stops)")
    end = None if args.duration is None else time.monotonic() + args.duration
    try:
        while end is None or time.monotonic() < end:
            time.sleep(0.2)
            if sim.error is not None:
                print(f"the simulation stopped: {sim.error!r}")
                return 1
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0


def cmd_fly(args: argparse.Namespace) -> int:
    """Fly one Mission 7a episode with a policy on a MAVLink vehicle."""
    from iarc_gym import agents

    from .real_env import RealVehicleEnv, arena_start
    from .safety import SafetyError, SafetyEvent, SafetyParams
    from .vehicle import LinkParams, MavlinkVehicle

    if not args.hil:
        print(
            "fly needs ground robots: --hil flies over virtual robots; for perceived "
            "robots build RealVehicleEnv(vehicle, robots=callback) in Python"
        )
        return 2
    if not args.allow_actuation:
        print("fly moves the vehicle: pass --allow-actuation to let it")
        return 2
    k = args.time_scale
    try:
        vehicle = MavlinkVehicle(
            args.connect,
            allow_actuation=True,
            allow_non_loopback=args.allow_non_loopback,
            baud=args.baud,
            link=LinkParams(connect_timeout_s=args.connect_timeout).scaled(k),
            safety=SafetyParams(max_speed_xy=args.max_speed).scaled(k),
            origin_enu=arena_start(args.rules),
        )
    except (SafetyError, TimeoutError) as e:
        print(f"not connected: {e}")
        return 2
    env = RealVehicleEnv(
        vehicle, rules=args.rules, time_scale=k, takeoff_altitude=args.takeoff_altitude
    )
    policy = agents.make(args.policy, env)
    code = 0
    try:
        obs, info = env.reset(seed=args.seed)
        print(f"{vehicle.autopilot.value}: airborne at {vehicle.telemetry.position_enu} m")
        steps = round(args.duration / env.dt)
        for _ in range(steps):
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                break
        print(
            f"score {info['score']:+.0f}  touches {info['touches']}  time {info['time']:.1f} s  "
            f"overruns {info['overruns']}  safety {info['safety_event']}"
        )
        if info["safety_event"] is not None:
            code = 1
    except KeyboardInterrupt:
        print("interrupted: landing")
    finally:
        try:
            taken = vehicle.halted in (SafetyEvent.MODE_CHANGED, SafetyEvent.LINK_LOST)
            if vehicle.telemetry.armed and vehicle.link_ok and not taken:
                vehicle.land(wait=True)
        finally:
            vehicle.close()
    return code


def add_parsers(subparsers) -> None:
    """Add ``fly`` and ``sim-vehicle`` to ``subparsers`` (``add_subparsers()``'s result);
    each sets ``func`` to a handler returning the exit code."""
    from iarc_gym import agents
    from iarc_gym.rules import preset_names

    f = subparsers.add_parser("fly", help="fly a policy on a MAVLink vehicle (docs/mavlink.md)")
    f.add_argument("--connect", required=True, help="pymavlink link, e.g. udpin:127.0.0.1:14550")
    f.add_argument("--policy", default="greedy_touch", choices=agents.names())
    f.add_argument("--hil", action="store_true", help="virtual ground robots (hardware in loop)")
    f.add_argument("--allow-actuation", action="store_true", help="let the command move it")
    f.add_argument(
        "--allow-non-loopback",
        action="store_true",
        help="also allow a serial or remote link (the second safety flag)",
    )
    f.add_argument("--baud", type=int, default=57600, help="serial baud rate")
    f.add_argument("--rules", default="firmware", choices=preset_names())
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--duration", type=float, default=60.0, help="longest episode, s")
    f.add_argument("--takeoff-altitude", type=float, default=1.5, help="m")
    f.add_argument("--max-speed", type=float, default=2.0, help="horizontal clamp, m/s")
    f.add_argument("--connect-timeout", type=float, default=10.0, help="s")
    f.add_argument(
        "--time-scale", type=float, default=1.0, help="only for a faster simulated vehicle"
    )
    f.set_defaults(func=cmd_fly)

    s = subparsers.add_parser("sim-vehicle", help="a simulated MAVLink vehicle on UDP")
    s.add_argument("--personality", default="arducopter", choices=["arducopter", "px4"])
    s.add_argument("--port", type=int, default=14550, help="ground station's UDP port")
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--listen", action="store_true", help="listen on --port instead of sending")
    s.add_argument("--time-scale", type=float, default=1.0, help="simulated s per wall s")
    s.add_argument("--duration", type=float, default=None, help="stop after this many s")
    s.set_defaults(func=cmd_sim_vehicle)
