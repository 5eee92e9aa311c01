"""Helpers shared by the MAVLink tests (imported by name; conftest holds the fixtures)."""

from __future__ import annotations

TIME_SCALE = 5.0
"""Simulated seconds per wall second in these tests."""


def wait_for(pred, timeout, vehicle=None, step=0.005):
    """Poll ``pred()`` until true or ``timeout`` wall s (running ``vehicle.tick()``)."""
    import time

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
