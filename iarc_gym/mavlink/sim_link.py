"""The simulated vehicle's link: datagrams read and parsed, each message handed to its
handler, replies written (:class:`LinkMixin`, a part of :class:`~.sim_vehicle.SimVehicle`).

A UDP datagram is parsed on its own, so a truncated frame is dropped with it and never
swallows the frames that follow; a message no handler can act on is counted in
``rejected`` and answered with a STATUSTEXT; a tick reads the link for at most
:data:`RECEIVE_BUDGET_S` wall seconds (a flood waits for the next ticks). Here too: the
ground station's heartbeat (the clock of the link-loss failsafes), TIMESYNC, MAVFTP
(answered with a NAK) and RC_CHANNELS_OVERRIDE (recorded only). Also the MAV_RESULT
numbers every part answers commands with (MAVLink common.xml).
"""

from __future__ import annotations

import math
import time

from .modes import Autopilot

__all__ = [
    "LinkMixin",
    "RECEIVE_BUDGET_S",
    "ACCEPTED",
    "TEMP_REJECTED",
    "DENIED",
    "UNSUPPORTED",
    "FAILED",
    "IN_PROGRESS",
]

ACCEPTED, TEMP_REJECTED, DENIED, UNSUPPORTED, FAILED, IN_PROGRESS = 0, 1, 2, 3, 4, 5
"""MAV_RESULT: the result a COMMAND_ACK carries."""
_MAV_TYPE_GCS = 6

RECEIVE_BUDGET_S = 0.02
"""Wall seconds a tick may spend reading the link (a flood waits for the next ticks)."""


class LinkMixin:
    """The link of :class:`~.sim_vehicle.SimVehicle`: reading, dispatch to the ``_on_<TYPE>``
    handlers of every part (looked up on the vehicle, so a test may replace one), writing.

    State (:meth:`_init_link`): ``conn`` (the pymavlink connection, None while closed),
    ``link_up`` (test hook: False drops every message both ways), ``received_types``,
    ``rejected``, ``statustext`` (the latest texts sent), ``rc_channels``, and the ground
    station's last heartbeat (``_gcs_hb``, simulated s) with the failsafe's flags.
    """

    def _init_link(self) -> None:
        self.conn = None
        self.link_up = True
        self._parser_reset = 0  # the parser's expected_length of a fresh frame
        self.received_types: dict[str, int] = {}
        self.rejected = 0
        """Messages a handler could not act on (each answered with a STATUSTEXT)."""
        self.statustext: list[str] = []
        self.rc_channels: list[int] | None = None
        self._gcs_hb = -math.inf  # s, the ground station's last heartbeat
        self._gcs_seen = False
        self._gcs_failsafe = False

    def _messages(self) -> list | None:
        """The messages of the next datagram (UDP: a datagram never continues in the next,
        so a truncated frame is dropped with it instead of swallowing the frames that
        follow), or of the next frame on other links; None when nothing is waiting."""
        conn = self.conn
        mav = conn.mav
        if not hasattr(conn, "udp_server"):  # a stream link: frame by frame
            try:
                m = conn.recv_msg()
            except Exception:
                return []  # a frame pymavlink could not decode: dropped
            return None if m is None else [m]
        data = conn.recv()
        if not data:
            return None
        if conn.first_byte:
            conn.auto_mavlink_version(data)
        try:
            msgs = mav.parse_buffer(data) or []
        except Exception:
            msgs = []
        mav.buf, mav.buf_index = bytearray(), 0  # nothing of this datagram carries on
        mav.expected_length, mav.have_prefix_error = self._parser_reset, False
        for m in msgs:
            conn.post_message(m)
        return msgs

    def _receive(self) -> None:
        misses = 0
        until = time.monotonic() + RECEIVE_BUDGET_S
        for _ in range(500):
            if time.monotonic() > until:
                return  # the rest waits for the next tick: the physics keeps its pace
            msgs = self._messages()
            if msgs is None:
                misses += 1
                if misses >= 2:
                    return
                continue
            misses = 0
            if not self.link_up:
                continue
            for m in msgs:
                self._dispatch(m)

    def _dispatch(self, m) -> None:
        t = m.get_type()
        if t == "BAD_DATA" or t.startswith("UNKNOWN"):
            return
        self.received_types[t] = self.received_types.get(t, 0) + 1
        handler = getattr(self, "_on_" + t, None)
        if handler is None:
            return
        try:
            handler(m)
        except Exception as e:  # noqa: BLE001 - no packet may stop the vehicle
            self.rejected += 1
            self._text(f"{t} rejected: {type(e).__name__}")

    def _send(self, name: str, *args) -> None:
        if self.link_up and self.conn is not None:
            getattr(self.conn.mav, name + "_send")(*args)

    def _text(self, text: str, severity: int = 4) -> None:
        self.statustext.append(text)
        del self.statustext[:-200]  # the latest only: a flood of bad packets is bounded
        self._send("statustext", severity, text.encode()[:50])

    def _for_me(self, m) -> bool:
        """The message is for this vehicle: its system and component, or a broadcast (0)."""
        return m.target_system in (0, self.p.system_id) and getattr(m, "target_component", 0) in (
            0,
            self.p.component_id,
        )

    def _peer(self, m) -> tuple[int, int]:
        return m.get_srcSystem(), m.get_srcComponent()

    def _send_all(self, out) -> None:
        for name, args in out:
            self._send(name, *args)

    def _on_HEARTBEAT(self, m) -> None:
        if m.type != _MAV_TYPE_GCS:
            return
        if self.personality is Autopilot.ARDUPILOT and m.get_srcSystem() != int(
            self.param("SYSID_MYGCS")
        ):
            return
        self._gcs_hb = self.t
        self._gcs_seen = True
        self._gcs_failsafe = False

    def _on_TIMESYNC(self, m) -> None:
        """TIMESYNC: a request (tc1 = 0) is answered with tc1 = the vehicle's time since
        boot (ns) and ts1 echoed; answers to the vehicle's own requests are not sent."""
        if int(m.tc1) != 0:
            return
        self._send("timesync", int(self.t * 1e9), int(m.ts1))

    def _on_FILE_TRANSFER_PROTOCOL(self, m) -> None:
        """MAVFTP: every request is answered with a NAK (error 10 FileNotFound for
        opening or listing, else 7 UnknownCommand), so a ground station falls back to
        the parameter and mission protocols at once."""
        if m.target_system not in (0, self.p.system_id):
            return
        payload = bytes(bytearray(m.payload))
        if len(payload) < 12:
            return
        seq = payload[0] | (payload[1] << 8)
        session, opcode = payload[2], payload[3]
        error = 10 if opcode in (3, 4, 6, 7) else 7  # ListDirectory, OpenFile*, Create*
        reply = bytearray(251)
        reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
        reply[2], reply[3], reply[4], reply[5] = session, 129, 1, opcode  # NAK, size 1
        reply[12] = error
        self._send(
            "file_transfer_protocol", 0, m.get_srcSystem(), m.get_srcComponent(), list(reply)
        )

    def _on_RC_CHANNELS_OVERRIDE(self, m) -> None:
        self.rc_channels = [getattr(m, f"chan{i}_raw") for i in range(1, 9)]
