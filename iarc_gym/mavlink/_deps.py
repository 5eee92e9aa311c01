"""pymavlink, imported on first use, with an error that names the ``mavlink`` extra."""

from __future__ import annotations

import os

__all__ = ["mavutil", "MAVLINK_EXTRA_HINT"]

MAVLINK_EXTRA_HINT = "install the 'mavlink' extra: pip install 'iarc-gym[mavlink]'"


def mavutil():
    """pymavlink's ``mavutil`` module, speaking MAVLink 2 (both autopilots do) unless
    the ``MAVLINK20`` environment variable already chose; ``ImportError`` naming the
    extra when pymavlink is missing."""
    os.environ.setdefault("MAVLINK20", "1")
    try:
        from pymavlink import mavutil as mu
    except ImportError as e:
        raise ImportError(f"iarc_gym.mavlink needs pymavlink: {MAVLINK_EXTRA_HINT}") from e
    return mu
