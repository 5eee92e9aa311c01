"""Helpers shared by the MAVLink tests (imported by name; conftest holds the fixtures)."""

from __future__ import annotations

import time

import numpy as np

TIME_SCALE = 5.0
"""Simulated seconds per wall second in these tests."""

CONTROL_PERIOD = 0.05 / TIME_SCALE
"""Wall s between two commands of a 20 Hz (vehicle time) control loop."""

DEADLINE = 120.0
"""Wall s, the longest wait for any condition in these tests. It only bounds a wait that
fails: a condition that comes true ends the wait at once, so it is generous (a loaded
machine runs the simulated vehicle far slower than its time scale)."""


def wait_until(predicate, timeout=DEADLINE, interval=0.005, what=None, vehicle=None):
    """Poll ``predicate()`` every ``interval`` wall s and return its first true value as
    soon as there is one; ``AssertionError`` naming ``what`` after ``timeout`` wall s.
    ``vehicle.tick()`` runs before each poll when a vehicle is given. The timeout only
    bounds a failing wait: keep it generous (a loaded machine is slow), it costs nothing
    when the condition comes true."""
    end = time.monotonic() + timeout
    while True:
        if vehicle is not None:
            vehicle.tick()
        value = predicate()
        if value:
            return value
        if time.monotonic() >= end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what or predicate}")
        time.sleep(interval)


def repeat_until(action, predicate, timeout=DEADLINE, interval=CONTROL_PERIOD, what=None):
    """Run ``action()`` every ``interval`` wall s (a control loop streaming commands)
    until ``predicate()`` holds; returns its value, ``AssertionError`` after ``timeout``."""

    def step():
        value = predicate()
        if not value:
            action()
        return value

    return wait_until(step, timeout, interval, what or predicate)


def stays_true(predicate, until, timeout=DEADLINE, interval=0.005, what=None):
    """Poll until ``until()`` holds, failing as soon as ``predicate()`` is false: that
    something does not happen over a span (of vehicle time, with :func:`sim_time_after`)."""
    end = time.monotonic() + timeout
    while not until():
        if not predicate():
            raise AssertionError(f"no longer true: {what or predicate}")
        if time.monotonic() >= end:
            raise AssertionError(f"timed out after {timeout:g} s before the end of {what}")
        time.sleep(interval)
    if not predicate():
        raise AssertionError(f"no longer true: {what or predicate}")


def sim_time_after(sim, seconds):
    """A predicate: ``seconds`` of the simulated vehicle's time have passed from now."""
    end = sim.t + seconds
    return lambda: sim.t >= end


def patient_offboard(sim):
    """PX4's COM_OF_LOSS_T becomes 10 s: the adapter streams at 20 Hz of the vehicle's
    time, but a loaded machine may pause that stream for more than PX4's 1 s of it at a
    high time scale (the offboard-loss failsafe itself is tested in test_sim_vehicle.py)."""
    if "COM_OF_LOSS_T" in sim.param_table:
        with sim._lock:
            sim.param_table["COM_OF_LOSS_T"] = (10.0, sim.param_table["COM_OF_LOSS_T"][1])


def airborne(sim, connect, altitude=1.5, **kw):
    """An adapter on ``sim`` in GUIDED/OFFBOARD, armed, at ``altitude`` m
    (:func:`patient_offboard`)."""
    patient_offboard(sim)
    v = connect(sim, **kw)
    v.set_control_mode()
    v.arm()
    v.takeoff(altitude)
    return v


class Gcs:
    """A bare pymavlink ground station (system 255, component 190) on a simulated
    vehicle's port; :attr:`seen` keeps every message it received."""

    def __init__(self, sim):
        from iarc_gym.mavlink._deps import mavutil

        self.conn = mavutil().mavlink_connection(
            f"udpout:127.0.0.1:{sim.port}", source_system=255, source_component=190
        )
        self.mav = self.conn.mav
        self.seen = []  # every message received

    def heartbeat(self):
        self.mav.heartbeat_send(6, 8, 0, 0, 4)

    def recv(self, kind, timeout=DEADLINE, cond=lambda m: True):
        """The next message of type ``kind`` meeting ``cond`` within ``timeout`` wall s,
        or None (that nothing comes is shown with :meth:`nothing_before`, not a short
        timeout)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.05)
            if m is None:
                continue
            self.seen.append(m)
            if m.get_type() == kind and cond(m):
                return m
        return None

    def nothing_before(self, kind, cond, probe, answer):
        """True when no ``kind`` message meeting ``cond`` comes before the ``answer``
        (a predicate) to ``probe()``, a message sent now that the vehicle answers: it
        reads its link in order, so what it did not answer before the probe's answer it
        does not answer at all. ``AssertionError`` when the probe's answer never comes."""
        probe()
        end = time.monotonic() + DEADLINE
        while time.monotonic() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.05)
            if m is None:
                continue
            self.seen.append(m)
            if m.get_type() == kind and cond(m):
                return False
            if answer(m):
                return True
        raise AssertionError(f"no answer to the probe within {DEADLINE:g} s")

    def interval_s(self, kind, n=12):
        """s of the vehicle's time between two ``kind`` messages (a stream), the median
        over ``n`` received, from their time_boot_ms: what the vehicle sends, whatever
        the machine's load (a lost datagram only lengthens one interval)."""
        times = []
        while len(times) < n:
            m = self.recv(kind)
            assert m is not None, f"no {kind}"
            times.append(m.time_boot_ms / 1000.0)
        return float(np.median(np.diff(times)))

    def texts(self):
        """The STATUSTEXTs received so far."""
        return [m.text for m in self.seen if m.get_type() == "STATUSTEXT"]

    def command(self, cmd, *p):
        """COMMAND_LONG ``cmd`` with params ``p`` (zeros after them); its COMMAND_ACK."""
        p = list(p) + [0.0] * (7 - len(p))
        self.mav.command_long_send(1, 1, cmd, 0, *p)
        return self.recv("COMMAND_ACK", cond=lambda m: m.command == cmd)

    def command_int(self, cmd, frame, *p, x=0, y=0, z=0.0):
        """COMMAND_INT ``cmd`` in ``frame`` with param1-4 ``p``, x, y, z; its ack."""
        p = list(p) + [0.0] * (4 - len(p))
        self.mav.command_int_send(1, 1, frame, cmd, 0, 0, *p, int(x), int(y), float(z))
        return self.recv("COMMAND_ACK", cond=lambda m: m.command == cmd)

    def velocity(self, vx=0.0, vy=0.0, vz=0.0):
        self.mav.set_position_target_local_ned_send(
            0, 1, 1, 1, 3527, 0, 0, 0, vx, vy, vz, 0, 0, 0, 0, 0
        )


def put_in_flight(sim, mode, position=(0.0, 0.0, 1.5)):
    """Place the simulated vehicle armed and flying at ``position`` (m, local ENU) in
    ``mode``, as if it had taken off (a test shortcut). The ground-station failsafe is
    turned off and, in OFFBOARD, COM_OF_LOSS_T becomes 10 s: a loaded machine may pause a
    test's heartbeats or stream for simulated seconds at a high time scale, and these
    tests are not about the failsafes (tests/mavlink/test_mavlink_safety.py is). In
    OFFBOARD the setpoint stream counts as just alive, as PX4 wants before it enters that
    mode: otherwise the vehicle's next tick, if it comes before the test's first setpoint,
    falls back to Position."""
    with sim._lock:
        table = sim.param_table
        for name, value in (("FS_GCS_ENABLE", 0), ("NAV_DLL_ACT", 0)):
            if name in table:
                table[name] = (value, table[name][1])
        if mode == "OFFBOARD":
            table["COM_OF_LOSS_T"] = (10.0, table["COM_OF_LOSS_T"][1])
            sim._stream_time = sim.t
        sim.armed, sim.flying = True, True
        sim._armed_since = sim.t
        sim._pos[0, 0] = position
        sim._vel[0, 0] = 0.0
        sim._enter_mode(mode)
        sim._hold = sim.position_enu


def _msg_id(data: bytes) -> int | None:
    """The message id of a MAVLink 1 or 2 frame at the start of ``data``."""
    if len(data) >= 10 and data[0] == 0xFD:
        return data[7] | data[8] << 8 | data[9] << 16
    if len(data) >= 6 and data[0] == 0xFE:
        return data[5]
    return None


class LossyRelay:
    """A UDP relay between an adapter and a simulated vehicle that drops a fraction
    ``drop`` and duplicates a fraction ``dup`` of the datagrams each way (seeded), as a
    radio link does. The adapter connects to :attr:`port` (``udpout``); the relay sends
    to the vehicle's port. ``drop_next_commands`` drops that many of the next COMMAND_LONG
    datagrams to the vehicle whatever the odds."""

    def __init__(self, vehicle_port, drop=0.0, dup=0.0, seed=0):
        import random
        import socket
        import threading

        self._rng = random.Random(seed)
        self.drop, self.dup = float(drop), float(dup)
        self.drop_next_commands = 0
        self.dropped = self.duplicated = self.passed = 0
        self._vehicle = ("127.0.0.1", int(vehicle_port))
        self._gcs = None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the adapter's side
        self._sock.bind(("127.0.0.1", 0))
        self._up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the vehicle's side
        self._up.bind(("127.0.0.1", 0))
        for s in (self._sock, self._up):
            s.settimeout(0.01)
        self.port = self._sock.getsockname()[1]
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._pump, args=(True,), name="udp-relay", daemon=True),
            threading.Thread(target=self._pump, args=(False,), name="udp-relay", daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _pump(self, to_vehicle):
        src = self._sock if to_vehicle else self._up
        while not self._stop.is_set():
            try:
                data, addr = src.recvfrom(65536)
            except OSError:
                continue
            if to_vehicle:
                self._gcs = addr
                if self.drop_next_commands > 0 and _msg_id(data) == 76:  # COMMAND_LONG
                    self.drop_next_commands -= 1
                    self.dropped += 1
                    continue
            dst, out = (self._vehicle, self._up) if to_vehicle else (self._gcs, self._sock)
            if dst is None:
                continue
            r = self._rng.random()
            if r < self.drop:
                self.dropped += 1
                continue
            copies = 2 if r < self.drop + self.dup else 1
            self.duplicated += copies - 1
            self.passed += 1
            for _ in range(copies):
                try:
                    out.sendto(data, dst)
                except OSError:
                    pass

    def close(self):
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        self._sock.close()
        self._up.close()
