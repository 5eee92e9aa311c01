"""Helpers shared by the MAVLink tests (imported by name; conftest holds the fixtures)."""

from __future__ import annotations

import time

TIME_SCALE = 5.0
"""Simulated seconds per wall second in these tests."""

CONTROL_PERIOD = 0.05 / TIME_SCALE
"""Wall s between two commands of a 20 Hz (vehicle time) control loop."""


def wait_until(predicate, timeout=10.0, interval=0.005, what=None, vehicle=None):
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


def repeat_until(action, predicate, timeout=10.0, interval=CONTROL_PERIOD, what=None):
    """Run ``action()`` every ``interval`` wall s (a control loop streaming commands)
    until ``predicate()`` holds; returns its value, ``AssertionError`` after ``timeout``."""

    def step():
        value = predicate()
        if not value:
            action()
        return value

    return wait_until(step, timeout, interval, what or predicate)


def stays_true(predicate, until, timeout=10.0, interval=0.005, what=None):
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


def wait_for(pred, timeout, vehicle=None, step=0.005):
    """Poll ``pred()`` until true or ``timeout`` wall s (running ``vehicle.tick()``)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if vehicle is not None:
            vehicle.tick()
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def airborne(sim, connect, altitude=1.5, **kw):
    """An adapter on ``sim`` in GUIDED/OFFBOARD, armed, at ``altitude`` m."""
    v = connect(sim, **kw)
    v.set_control_mode()
    v.arm()
    v.takeoff(altitude)
    return v
