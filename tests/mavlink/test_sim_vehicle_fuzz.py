"""No packet stops the simulated vehicle: 100,000 packets of random bytes, truncated
frames and every handled message (setpoints, attitude targets, the mission protocol,
TIMESYNC, MAVFTP ...) with NaN, inf and extreme fields; it reads every one of them and
answers a heartbeat and a command afterwards. Every wait is on a condition (the
vehicle's socket drained, an answer come) with a generous deadline, so a loaded machine
only makes it slower."""

from __future__ import annotations

import fcntl
import math
import termios
import time

import numpy as np
import pytest
from mavlink_helpers import DEADLINE, wait_until

from iarc_gym.mavlink._deps import mavutil

HANDLED = [
    "HEARTBEAT",
    "COMMAND_LONG",
    "COMMAND_INT",
    "SET_MODE",
    "REQUEST_DATA_STREAM",
    "SET_POSITION_TARGET_LOCAL_NED",
    "SET_POSITION_TARGET_GLOBAL_INT",
    "SET_ATTITUDE_TARGET",
    "RC_CHANNELS_OVERRIDE",
    "PARAM_REQUEST_LIST",
    "PARAM_REQUEST_READ",
    "PARAM_SET",
    "MISSION_REQUEST_LIST",
    "MISSION_COUNT",
    "MISSION_ITEM_INT",
    "MISSION_ITEM",
    "MISSION_REQUEST_INT",
    "MISSION_REQUEST",
    "MISSION_CLEAR_ALL",
    "MISSION_SET_CURRENT",
    "MISSION_ACK",
    "TIMESYNC",
    "FILE_TRANSFER_PROTOCOL",
    "SYSTEM_TIME",
]
FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e38, -1e38, 1e-45, 1.0, -1.0, 400.0]
INT_BOUNDS = {
    "uint8_t": (0, 255),
    "int8_t": (-128, 127),
    "uint16_t": (0, 65535),
    "int16_t": (-32768, 32767),
    "uint32_t": (0, 2**32 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
}
COMMANDS = [11, 20, 22, 21, 176, 178, 192, 300, 400, 410, 511, 512, 520, 0, 65535]
"""Modes, RTL, takeoff, land, change speed, reposition, mission start, arm, home,
intervals, ..."""
CHUNK = 25
"""Datagrams sent before waiting for the vehicle to read them all: far below what its
socket's receive buffer holds, so none is dropped however slowly it reads."""
SMALL = {
    "coordinate_frame": [0, 1, 3, 5, 6, 7, 8, 9, 11, 255],
    "frame": [0, 2, 3, 5, 6, 11],
    "mission_type": [0, 1, 2, 255],
    "seq": [0, 1, 2, 3, 65535],
    "count": [0, 1, 3, 65535],
}
"""Fields drawn from the values that reach the deeper paths (besides random ones)."""


def _value(rng, ftype, name, system_id):
    if ftype in ("float", "double"):
        return (
            FLOATS[rng.integers(len(FLOATS))] if rng.random() < 0.7 else float(rng.normal(0, 1e4))
        )
    lo, hi = INT_BOUNDS[ftype]
    if name == "target_system":
        return int(rng.choice([0, system_id, 255]))
    if name == "command":
        return int(rng.choice(COMMANDS))
    if name in SMALL and rng.random() < 0.7:
        return int(rng.choice(SMALL[name]))
    edge = rng.random()
    if edge < 0.3:
        return lo
    if edge < 0.6:
        return hi
    return int(rng.integers(lo, hi, endpoint=True, dtype=np.uint64 if lo >= 0 else np.int64))


def _message(rng, mav, name, system_id):
    msg_cls = getattr(
        __import__(type(mav).__module__, fromlist=["x"]), f"MAVLink_{name.lower()}_message"
    )
    args = []
    lengths = dict(zip(msg_cls.ordered_fieldnames, msg_cls.array_lengths, strict=True))
    for fname, ftype in zip(msg_cls.fieldnames, msg_cls.fieldtypes, strict=True):
        alen = lengths[fname]
        if ftype == "char":
            n = alen or 1
            args.append(bytes(rng.integers(0, 256, rng.integers(0, n + 1), dtype=np.uint8)))
        elif alen > 16 and ftype in INT_BOUNDS:  # a payload (MAVFTP): random bytes, fast
            lo, hi = INT_BOUNDS[ftype]
            args.append([int(v) for v in rng.integers(lo, hi, alen, endpoint=True)])
        elif alen:
            args.append([_value(rng, ftype, fname, system_id) for _ in range(alen)])
        else:
            args.append(_value(rng, ftype, fname, system_id))
    return getattr(mav, name.lower() + "_encode")(*args).pack(mav)


def _packets(mav, n, seed, system_id):
    """``n`` datagrams; each is (bytes, whether it is one whole valid message)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        r = rng.random()
        if r < 0.6:
            out.append((_message(rng, mav, HANDLED[rng.integers(len(HANDLED))], system_id), 1))
            continue
        elif r < 0.75:  # a valid frame cut short, or with bytes flipped
            f = bytearray(_message(rng, mav, HANDLED[rng.integers(len(HANDLED))], system_id))
            if rng.random() < 0.5:
                f = f[: rng.integers(1, len(f))]
            else:
                f[rng.integers(len(f))] ^= 0xFF
            out.append((bytes(f), 0))
        elif r < 0.8:
            out.append((bytes([0xFD, 0xFF]), 0))
        else:
            out.append((bytes(rng.integers(0, 256, rng.integers(1, 300), dtype=np.uint8)), 0))
    return out


def _waiting(sock) -> int:
    """Bytes of the next datagram waiting in ``sock`` (0: none)."""
    buf = bytearray(4)
    fcntl.ioctl(sock.fileno(), termios.FIONREAD, buf)
    return int.from_bytes(buf, "little")


@pytest.mark.parametrize("personality", ["arducopter", "px4"])
def test_no_packet_stops_the_vehicle(make_sim, personality):
    sim = make_sim(personality, time_scale=20.0)
    gcs = mavutil().mavlink_connection(
        f"udpout:127.0.0.1:{sim.port}", source_system=255, source_component=190
    )
    try:
        n = 50_000  # per personality: 100,000 in all
        packets = _packets(
            gcs.mav, n, seed=1 if personality == "px4" else 0, system_id=int(sim.p.system_id)
        )
        before = sum(sim.received_types.values())
        sock = sim.conn.port
        for i in range(0, n, CHUNK):
            for pkt, _ in packets[i : i + CHUNK]:
                gcs.write(pkt)
            # the vehicle reads what came before the next chunk goes out
            wait_until(lambda: _waiting(sock) == 0, interval=0.0005, what="the vehicle to read")
        assert sim.error is None and sim._thread.is_alive()
        # it still answers: a heartbeat, and an acknowledged command
        gcs.mav.heartbeat_send(6, 8, 0, 0, 4)
        end = time.monotonic() + DEADLINE
        hb = ack = None
        while time.monotonic() < end and (hb is None or ack is None):
            gcs.mav.command_long_send(int(sim.p.system_id), 1, 512, 0, 0.0, 0, 0, 0, 0, 0, 0)
            m = gcs.recv_match(blocking=True, timeout=0.1)
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == int(sim.p.system_id):
                hb = m
            if m.get_type() == "COMMAND_ACK" and m.command == 512:
                ack = m
        assert hb is not None and ack is not None
        assert sim.error is None
        # every valid message was read (the garbage may hold a few more by chance)
        assert sum(sim.received_types.values()) - before >= sum(v for _, v in packets)
        assert np.isfinite(sim.position_enu).all() and np.isfinite(sim.velocity_enu).all()
        assert len(sim.statustext) <= 200
    finally:
        gcs.close()


def _gcs(sim):
    return mavutil().mavlink_connection(
        f"udpout:127.0.0.1:{sim.port}", source_system=255, source_component=190
    )


def _ack(gcs, command, seen=None):
    """The COMMAND_ACK of ``command`` (None after DEADLINE); the commands of the acks
    that came before it are appended to ``seen``."""
    end = time.monotonic() + DEADLINE
    while time.monotonic() < end:
        m = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
        if m is not None and m.command == command:
            return m
        if m is not None and seen is not None:
            seen.append(m.command)
    return None


def test_nan_means_unused_where_mavlink_says_so_and_denied_elsewhere(make_sim):
    sim = make_sim("px4", time_scale=20.0)
    gcs = _gcs(sim)
    try:
        gcs.mav.heartbeat_send(6, 8, 0, 0, 4)
        # ARM with NaN in the unused force field (what MAVSDK sends): answered
        gcs.mav.command_long_send(
            1, 1, 400, 0, 1.0, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan
        )
        assert _ack(gcs, 400) is not None
        # a message id of inf: denied, with a STATUSTEXT, and the vehicle goes on
        gcs.mav.command_long_send(1, 1, 511, 0, math.inf, 1e6, 0, 0, 0, 0, 0)
        a = _ack(gcs, 511)
        assert a is not None and a.result == 2  # DENIED
        assert any("511" in t for t in sim.statustext)
        # a NaN velocity setpoint is dropped, with a STATUSTEXT
        n = sim.setpoints_received
        gcs.mav.set_position_target_local_ned_send(
            0, 1, 1, 1, 0b110111000111, 0, 0, 0, math.nan, 0, 0, 0, 0, 0, 0, 0
        )
        end = time.monotonic() + 5.0
        while time.monotonic() < end and not any("setpoint dropped" in t for t in sim.statustext):
            time.sleep(0.01)
        assert sim.setpoints_received == n and sim.error is None
    finally:
        gcs.close()


def test_a_truncated_frame_does_not_swallow_the_next_datagram(make_sim):
    sim = make_sim("arducopter", time_scale=20.0)
    gcs = _gcs(sim)
    try:
        gcs.mav.heartbeat_send(6, 8, 0, 0, 4)
        gcs.write(bytes([0xFD, 0xFF]))  # the start of a 255-byte frame that never comes
        gcs.mav.command_long_send(1, 1, 512, 0, 0.0, 0, 0, 0, 0, 0, 0)
        assert _ack(gcs, 512) is not None  # the command was not taken into that frame
    finally:
        gcs.close()


def test_command_int_and_the_target_component(make_sim):
    sim = make_sim("arducopter", time_scale=20.0)
    gcs = _gcs(sim)
    try:
        gcs.mav.heartbeat_send(6, 8, 0, 0, 4)
        # for another component: not executed, not answered (before the answer to the
        # command sent after it: the vehicle reads its link in order)
        gcs.mav.command_long_send(1, 99, 512, 0, 0.0, 0, 0, 0, 0, 0, 0)
        gcs.mav.command_long_send(1, 1, 520, 0, 1.0, 0, 0, 0, 0, 0, 0)
        before = []
        assert _ack(gcs, 520, before) is not None
        assert 512 not in before and [c for c, _ in sim.commands] == [520]
        # COMMAND_INT carries the commands it knows; the others are unsupported
        gcs.mav.command_int_send(
            1, 1, 0, 512, 0, 0, 33.0, 0, 0, 0, 0, 0, 0.0
        )  # GLOBAL_POSITION_INT
        a = _ack(gcs, 512)
        assert a is not None and a.result == 0
        gcs.mav.command_int_send(1, 0, 0, 183, 0, 0, 1, 1500, 0, 0, 0, 0, 0.0)  # DO_SET_SERVO
        a = _ack(gcs, 183)
        assert a is not None and a.result == 3  # UNSUPPORTED
    finally:
        gcs.close()
