"""The ``fly`` and ``sim-vehicle`` subcommands of ``iarc-gym``.

iarc-gym sim-vehicle --personality arducopter --port 14550
iarc-gym fly --connect udpin:127.0.0.1:14550 --policy greedy_touch --hil --allow-actuation

:func:`add_parsers` adds both to an ``argparse`` subparsers object. Every argument is
checked before anything starts (a bad one is one line and exit status 2, docs/mavlink.md,
"Try it against the simulated vehicle"): the bounds below are data, not literals in the
handlers.
"""

from __future__ import annotations

import argparse
import ipaddress
import re
import time

from iarc_gym.checks import UsageError, arg_count, arg_number

__all__ = ["add_parsers", "cmd_fly", "cmd_sim_vehicle", "connect_url", "host_name"]

MAX_TIME_SCALE = 100.0
"""Simulated s per wall s, at most: beyond it a tick (20 ms simulated) would have to
run in under 0.2 ms of wall time."""
MAX_DURATION_S = 7 * 24 * 3600.0
"""s, the longest run of ``sim-vehicle`` (a week)."""
MAX_EPISODE_S = 3600.0
"""s, the longest episode ``fly`` flies (Mission 7a lasts 10 minutes)."""
MAX_SPEED = 10.0
"""m/s, the largest horizontal clamp ``fly --max-speed`` takes (an indoor arena)."""
MAX_CONNECT_TIMEOUT_S = 600.0
BAUD_RANGE = (300, 4_000_000)
"""Serial baud rates ``fly --baud`` takes."""
UDP_TCP_SCHEMES = ("udp", "udpin", "udpout", "udpbcast", "tcp", "tcpin")
_HOST_LABEL = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?$")
_SERIAL = re.compile(r"^(/dev/[A-Za-z0-9._/+-]+|COM[0-9]{1,3})$")


def host_name(text: str) -> str:
    """An argparse ``type``: an IPv4 or IPv6 address, or a host name of DNS labels."""
    t = text.strip()
    try:
        ipaddress.ip_address(t)
        return t
    except ValueError:
        pass
    labels = t.split(".")
    if not t or len(t) > 253 or not all(_HOST_LABEL.match(lb) for lb in labels):
        raise argparse.ArgumentTypeError(f"must be an IP address or a host name, got {text!r}")
    return t


def _port(text: str, low: int = 1) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port must be an integer, got {text!r}") from None
    if not low <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in [{low}, 65535], got {port}")
    return port


def port_number(text: str) -> int:
    """An argparse ``type``: a UDP port in [0, 65535] (0: a free port, with --listen)."""
    return _port(text, low=0)


def connect_url(text: str) -> str:
    """An argparse ``type``: a pymavlink connection string ``fly`` can open:
    ``udp|udpin|udpout|udpbcast|tcp|tcpin:HOST:PORT`` (port in [1, 65535]) or a serial
    device (``/dev/...``, ``COMn``)."""
    t = text.strip()
    scheme, sep, rest = t.partition(":")
    if sep and scheme in UDP_TCP_SCHEMES:
        host, sep, port = rest.rpartition(":")
        if not sep:
            raise argparse.ArgumentTypeError(f"{scheme}: needs HOST:PORT, got {text!r}")
        host_name(host.strip("[]"))
        _port(port)
        return t
    if _SERIAL.match(t):
        return t
    raise argparse.ArgumentTypeError(
        f"must be {'|'.join(UDP_TCP_SCHEMES)}:HOST:PORT or a serial device, got {text!r}"
    )


def cmd_sim_vehicle(args: argparse.Namespace) -> int:
    """Run a simulated vehicle until interrupted (or for ``--duration`` s)."""
    from .sim_vehicle import SimVehicle

    if args.port == 0 and not args.listen:
        raise UsageError("--port 0 (a free port) needs --listen: a ground station's port is known")
    kind = "udpin" if args.listen else "udpout"
    url = f"{kind}:{args.host}:{args.port}"
    try:
        sim = SimVehicle(url, personality=args.personality, time_scale=args.time_scale)
    except OSError as e:
        raise UsageError(f"cannot open {url}: {e}") from None
    port = sim.port if args.listen else args.port
    where = "listening on" if args.listen else "sending to a ground station at"
    print(f"simulated {args.personality} vehicle {where} {args.host}:{port} (Ctrl-C stops)")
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
        raise UsageError(
            "fly needs ground robots: --hil flies over virtual robots; for perceived "
            "robots build RealVehicleEnv(vehicle, robots=callback) in Python"
        )
    if not args.allow_actuation:
        raise UsageError("fly moves the vehicle: pass --allow-actuation to let it")
    from iarc_gym.rules import get_rules

    ceiling = get_rules(args.rules).ceiling
    if not args.takeoff_altitude < ceiling:
        raise UsageError(
            f"--takeoff-altitude must be below the {ceiling:g} m ceiling, "
            f"got {args.takeoff_altitude:g}"
        )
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
    except SafetyError as e:
        raise UsageError(str(e)) from None
    except (TimeoutError, OSError) as e:
        print(f"not connected: {e}")
        return 1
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
    _add_fly(subparsers)
    _add_sim_vehicle(subparsers)


def _add_fly(subparsers) -> None:
    """The ``fly`` subcommand: a policy flown on a MAVLink vehicle (:func:`cmd_fly`)."""
    from iarc_gym import agents
    from iarc_gym.rules import get_rules, preset_names

    f = subparsers.add_parser("fly", help="fly a policy on a MAVLink vehicle (docs/mavlink.md)")
    f.add_argument(
        "--connect",
        required=True,
        type=connect_url,
        help="pymavlink link, e.g. udpin:127.0.0.1:14550 or /dev/ttyUSB0",
    )
    f.add_argument("--policy", default="greedy_touch", choices=agents.names())
    f.add_argument("--hil", action="store_true", help="virtual ground robots (hardware in loop)")
    f.add_argument("--allow-actuation", action="store_true", help="let the command move it")
    f.add_argument(
        "--allow-non-loopback",
        action="store_true",
        help="also allow a serial or remote link (the second safety flag)",
    )
    f.add_argument(
        "--baud",
        type=arg_count(BAUD_RANGE[1], BAUD_RANGE[0]),
        default=57600,
        help="serial baud rate",
    )
    f.add_argument("--rules", default="firmware", choices=preset_names())
    f.add_argument("--seed", type=arg_count(2**32 - 1, 0), default=0)
    f.add_argument(
        "--duration",
        type=arg_number(0.0, MAX_EPISODE_S, low_open=True),
        default=60.0,
        help="longest episode, s",
    )
    f.add_argument(
        "--takeoff-altitude",
        type=arg_number(0.0, max(get_rules(p).ceiling for p in preset_names()), low_open=True),
        default=1.5,
        help="m, below the rules' ceiling",
    )
    f.add_argument(
        "--max-speed",
        type=arg_number(0.0, MAX_SPEED, low_open=True),
        default=2.0,
        help="horizontal clamp, m/s",
    )
    f.add_argument(
        "--connect-timeout",
        type=arg_number(0.0, MAX_CONNECT_TIMEOUT_S, low_open=True),
        default=10.0,
        help="s",
    )
    f.add_argument(
        "--time-scale",
        type=arg_number(0.0, MAX_TIME_SCALE, low_open=True),
        default=1.0,
        help="only for a faster simulated vehicle",
    )
    f.set_defaults(func=cmd_fly)


def _add_sim_vehicle(subparsers) -> None:
    """The ``sim-vehicle`` subcommand: a simulated vehicle on UDP (:func:`cmd_sim_vehicle`)."""
    s = subparsers.add_parser("sim-vehicle", help="a simulated MAVLink vehicle on UDP")
    s.add_argument("--personality", default="arducopter", choices=["arducopter", "px4"])
    s.add_argument(
        "--port",
        type=port_number,
        default=14550,
        help="ground station's UDP port (with --listen: its own; 0 a free one)",
    )
    s.add_argument("--host", type=host_name, default="127.0.0.1")
    s.add_argument("--listen", action="store_true", help="listen on --port instead of sending")
    s.add_argument(
        "--time-scale",
        type=arg_number(0.0, MAX_TIME_SCALE, low_open=True),
        default=1.0,
        help="simulated s per wall s",
    )
    s.add_argument(
        "--duration",
        type=arg_number(0.0, MAX_DURATION_S, low_open=True),
        default=None,
        help="stop after this many s",
    )
    s.set_defaults(func=cmd_sim_vehicle)
