"""A real (or simulated) multicopter over MAVLink, in the suite's arena ENU frame.

:class:`MavlinkVehicle` opens any link that pymavlink's ``mavlink_connection`` takes
(``udpin:``, ``udpout:``, ``udp:``, ``tcp:``, a serial port with ``baud``), identifies
ArduPilot or PX4 from the heartbeat and flies in velocity control: GUIDED on ArduCopter,
OFFBOARD on PX4 (docs/mavlink.md, "Velocity control in guided flight").

Threads: a reader thread receives every message, keeps the latest telemetry and runs the
safety supervisor (geofence, watchdog, mode taken over, lost link; :mod:`.safety`). The
ground station's own HEARTBEAT is sent only by :meth:`MavlinkVehicle.tick`, which every
call of the control loop runs (:meth:`command_velocity`, the waits of :meth:`arm`,
:meth:`takeoff` ...): a stalled controller stops the heartbeat and looks like a lost link
to the autopilot (docs/mavlink.md, "Links and heartbeats").

Frames: the vehicle's LOCAL_POSITION_NED is relative to its local origin; the arena
position is ``ned_to_enu(local) + origin_enu``, with the local axes aligned to the arena's
(north = arena +y). :mod:`.frames` holds the only ENU/NED conversion.

Its parts, one module each, are mixed into :class:`MavlinkVehicle`, which holds their
state: the link, the reader and the commands' acknowledgements (:mod:`.vehicle_link`),
the safety supervisor (:mod:`.vehicle_supervisor`), guided flight (:mod:`.vehicle_flight`)
and parameters with RC override (:mod:`.vehicle_params`).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque

import numpy as np

from .modes import Autopilot
from .safety import SafetyEvent, SafetyParams, check_link
from .vehicle_flight import (
    VELOCITY_ONLY_MASK,
    VELOCITY_YAW_RATE_MASK,
    ArmingError,
    GuidedFlightMixin,
)
from .vehicle_link import CommandError, LinkClientMixin, LinkParams, Telemetry
from .vehicle_params import ParamClientMixin, rc_pwm
from .vehicle_supervisor import SupervisorMixin

__all__ = [
    "MavlinkVehicle",
    "LinkParams",
    "Telemetry",
    "ArmingError",
    "CommandError",
    "rc_pwm",
    "VELOCITY_ONLY_MASK",
    "VELOCITY_YAW_RATE_MASK",
]


class MavlinkVehicle(LinkClientMixin, SupervisorMixin, GuidedFlightMixin, ParamClientMixin):
    """A vehicle behind a MAVLink link, flown by world-frame velocity commands.

    Args:
        url: a pymavlink connection string (``udpin:127.0.0.1:14550``,
            ``udpout:127.0.0.1:14551``, ``tcp:127.0.0.1:5760``, ``/dev/ttyUSB0`` ...).
        allow_actuation: without it every call that could move the vehicle (mode, arm,
            takeoff, setpoints, land, disarm, RC override, parameter writes) raises
            :class:`~iarc_gym.mavlink.safety.ActuationDisabled`.
        allow_non_loopback: the second flag that actuation over a link that is not
            loopback needs (serial ports, remote addresses).
        baud: serial baud rate (57600 for the thesis' 915 MHz radios).
        link: :class:`LinkParams`.
        safety: :class:`~iarc_gym.mavlink.safety.SafetyParams`.
        origin_enu: (3,) m, the arena position of the vehicle's local origin.
        connect: open the link now (else call :meth:`connect`).

    Raises :class:`~iarc_gym.mavlink.safety.SafetyError` for a refused link and
    ``TimeoutError`` when no autopilot heartbeat arrives in ``connect_timeout_s``.
    """

    def __init__(
        self,
        url: str,
        *,
        allow_actuation: bool = False,
        allow_non_loopback: bool = False,
        baud: int = 57600,
        link: LinkParams | None = None,
        safety: SafetyParams | None = None,
        origin_enu=(0.0, 0.0, 0.0),
        connect: bool = True,
    ) -> None:
        if not isinstance(url, str) or not url:
            raise TypeError(f"url must be a pymavlink connection string, got {url!r}")
        check_link(url, bool(allow_actuation), bool(allow_non_loopback))
        self.url = url
        self.allow_actuation = bool(allow_actuation)
        self.baud = int(baud)
        self.link = link or LinkParams()
        self.safety = safety or SafetyParams()
        if not isinstance(self.link, LinkParams) or not isinstance(self.safety, SafetyParams):
            raise TypeError("link must be a LinkParams and safety a SafetyParams")
        o = np.asarray(origin_enu, dtype=np.float64)
        if o.shape != (3,) or not np.isfinite(o).all():
            raise ValueError(f"origin_enu must be 3 finite numbers (m), got {origin_enu!r}")
        self.origin_enu = o
        self.conn = None
        self.autopilot: Autopilot | None = None
        self.target_system = 0
        self.target_component = 0
        self.telemetry_method = ""
        self.events: list[tuple[float, SafetyEvent, str]] = []
        self.statustext: deque[tuple[float, int, str]] = deque(
            maxlen=int(self.link.statustext_keep)
        )
        """The vehicle's latest STATUSTEXTs: (``time.monotonic()`` s, MAV_SEVERITY, text)."""
        self.halted: SafetyEvent | None = None
        self._tel = Telemetry()
        self._lock = threading.RLock()
        self._send_lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._acks: dict[int, int] = {}
        self._params: dict[str, tuple[float, int]] = {}
        self._param_count = -1
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None
        self._last_hb_sent = -math.inf
        self._last_cmd = np.zeros(4)
        self._last_cmd_time = -math.inf
        self._in_control = False
        self._fallback_until: float | None = None
        self._land_tries = 0
        self._land_sent_at = -math.inf
        self._last_fallback_sp = -math.inf
        self._link_lost = False
        self.setpoints_sent = 0
        self._in_stream = False  # PX4: keep streaming _last_cmd while waiting
        self._last_stream = -math.inf
        self._rc = None
        self._t0 = time.monotonic()
        if connect:
            self.connect()

    def __enter__(self) -> MavlinkVehicle:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
