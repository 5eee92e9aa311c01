"""Parameters and RC override through the adapter (:class:`ParamClientMixin`, a part of
:class:`~.vehicle.MavlinkVehicle`): PARAM_REQUEST_READ / _LIST and PARAM_SET with resends
over a lossy link, and RC_CHANNELS_OVERRIDE mapped through the RCn_ parameters
(docs/mavlink.md, "RC override").
"""

from __future__ import annotations

import math
import time

import numpy as np

from .modes import MAV_PARAM_TYPE_REAL32, param_from_wire, param_to_wire

__all__ = ["ParamClientMixin", "rc_pwm"]

_UINT16_MAX = 65535


def rc_pwm(value: float, rc_min: float, rc_trim: float, rc_max: float) -> int:
    """PWM (us) of a stick ``value`` in [-1, 1]: linear from ``rc_min`` through
    ``rc_trim`` (0) to ``rc_max``, the thesis' mapping (chapter 5, "Control Software")
    from the RCn_MIN / RCn_TRIM / RCn_MAX parameters. Values are clipped to [-1, 1]."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"an RC stick value must be finite, got {value!r}")
    if not rc_min <= rc_trim <= rc_max or rc_min >= rc_max:
        raise ValueError(f"need RC min <= trim <= max, got {rc_min}, {rc_trim}, {rc_max}")
    v = min(1.0, max(-1.0, v))
    span = (rc_max - rc_trim) if v >= 0 else (rc_trim - rc_min)
    return int(round(rc_trim + v * span))


class ParamClientMixin:
    """Parameters and RC of :class:`~.vehicle.MavlinkVehicle`.

    State (set by its ``__init__``): ``_params`` (name -> (value, MAV_PARAM_TYPE), filled
    by the reader), ``_param_count`` and ``_rc`` (the RC calibration, read once).
    """

    def get_params(self, names, timeout: float | None = None) -> dict[str, float | None]:
        """Fetch parameters by name: every PARAM_REQUEST_READ first, then the answers
        until all came or ``timeout`` (default ``param_timeout_s``) passed (the thesis'
        fetch, appendix C), asking again for the missing ones (``param_retries`` rounds).
        Missing ones map to ``None``; a parameter whose value is NaN (PX4 and ArduPilot
        have some) maps to NaN."""
        names = [names] if isinstance(names, str) else list(names)
        for n in names:
            if not isinstance(n, str) or not 0 < len(n) <= 16:
                raise ValueError(f"a parameter name has 1 to 16 characters, got {n!r}")
        timeout = self.link.param_timeout_s if timeout is None else float(timeout)
        with self._cond:
            for n in names:
                self._params.pop(n, None)
        for _ in range(int(self.link.param_retries)):
            with self._cond:
                missing = [n for n in names if n not in self._params]
            if not missing:
                break
            for n in missing:  # again for those lost on the way (either way)
                self._send(
                    "param_request_read",
                    self.target_system,
                    self.target_component,
                    n.encode(),
                    -1,
                )
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                self.tick()
                with self._cond:
                    if all(n in self._params for n in names):
                        break
                    self._cond.wait(self.link.poll_s)
        with self._cond:
            return {n: self._params[n][0] if n in self._params else None for n in names}

    def get_param(self, name: str, timeout: float | None = None) -> float:
        """One parameter's value; ``TimeoutError`` if it does not come."""
        v = self.get_params([name], timeout)[name]
        if v is None:
            raise TimeoutError(f"parameter {name} not received")
        return v

    def fetch_all_params(self, timeout: float | None = None) -> dict[str, float]:
        """PARAM_REQUEST_LIST, then PARAM_VALUEs until ``param_count`` names arrived or
        none came for ``timeout`` s (the thesis' ``get_all_params``)."""
        timeout = self.link.param_timeout_s if timeout is None else float(timeout)
        with self._cond:
            self._params.clear()
            self._param_count = -1
        self._send("param_request_list", self.target_system, self.target_component)
        last_n, last_t = 0, time.monotonic()
        while True:
            self.tick()
            with self._cond:
                n = len(self._params)
                if n != last_n:
                    last_n, last_t = n, time.monotonic()
                if (self._param_count >= 0 and n >= self._param_count) or (
                    time.monotonic() - last_t > timeout
                ):
                    return {k: v[0] for k, v in self._params.items()}
                self._cond.wait(self.link.poll_s)

    def set_param(self, name: str, value: float, param_type: int | None = None) -> float:
        """Write a parameter (its known type, else REAL32) and return the value the
        vehicle echoes back, sending PARAM_SET again (``param_retries`` in all) when no
        echo of the written value comes. An echo of another value does not end the wait:
        over a link that delays or duplicates packets it may be a late answer to an
        earlier read. When only other values came back, the last one is returned (the
        vehicle kept or clamped its value). ``ValueError`` for a value that is not
        finite (autopilots drop it); ``TimeoutError`` when nothing came back."""
        self._require_actuation("set_param")
        if not math.isfinite(float(value)):
            raise ValueError(f"parameter {name}: the value must be finite, got {value!r}")
        if param_type is None:
            param_type = self._params.get(name, (0.0, MAV_PARAM_TYPE_REAL32))[1]
        with self._cond:
            self._params.pop(name, None)
        wire = param_to_wire(value, param_type, self.autopilot)
        # PARAM_VALUE carries a float32: the echo of the written value is that float
        want = param_from_wire(float(np.float32(wire)), param_type, self.autopilot)
        other = None
        for _ in range(int(self.link.param_retries)):
            self._send(
                "param_set",
                self.target_system,
                self.target_component,
                name.encode(),
                wire,
                int(param_type),
            )
            end = time.monotonic() + self.link.param_timeout_s
            while time.monotonic() < end:
                self.tick()
                with self._cond:
                    got = self._params.get(name)
                    if got is not None:
                        if got[0] == want:
                            return got[0]
                        other = got[0]
                        del self._params[name]
                    self._cond.wait(self.link.poll_s)
        if other is not None:
            with self._cond:
                self._params.setdefault(name, (other, int(param_type)))
            return other
        raise TimeoutError(f"parameter {name} not echoed after PARAM_SET")

    def rc_override(self, roll: float, pitch: float, throttle: float, yaw: float) -> list[int]:
        """The low-level option the thesis used (chapter 5): RC_CHANNELS_OVERRIDE with
        sticks in [-1, 1] (throttle in [0, 1], RCn_MIN to RCn_MAX), mapped through the
        RCn_MIN / RCn_TRIM / RCn_MAX parameters of the channels RCMAP_* names. Its effect
        depends on the flight mode; it has no units or frame (docs/mavlink.md, "RC override").
        Feeds the
        watchdog. Returns the 8 channel values sent (65535: ignored)."""
        self._require_actuation("rc_override")
        if self._rc is None:
            self._rc = self._rc_calibration()
        pwm = [_UINT16_MAX] * 8
        for axis, v in (("ROLL", roll), ("PITCH", pitch), ("YAW", yaw)):
            ch, lo, trim, hi = self._rc[axis]
            pwm[ch - 1] = rc_pwm(v, lo, trim, hi)
        ch, lo, _, hi = self._rc["THROTTLE"]
        pwm[ch - 1] = rc_pwm(2.0 * float(throttle) - 1.0, lo, (lo + hi) / 2.0, hi)
        self.tick()
        self._last_cmd_time = time.monotonic()
        self._send("rc_channels_override", self.target_system, self.target_component, *pwm)
        return pwm

    def rc_release(self) -> None:
        """Hand every RC channel back to the radio (value 0)."""
        self._send("rc_channels_override", self.target_system, self.target_component, *[0] * 8)

    def _rc_calibration(self) -> dict[str, tuple[int, float, float, float]]:
        defaults = {"ROLL": 1, "PITCH": 2, "THROTTLE": 3, "YAW": 4}
        maps = self.get_params([f"RCMAP_{a}" for a in defaults])
        chans = {a: int(maps[f"RCMAP_{a}"] or d) for a, d in defaults.items()}
        names = [f"RC{c}_{k}" for c in chans.values() for k in ("MIN", "TRIM", "MAX")]
        vals = self.get_params(names)
        out = {}
        for a, c in chans.items():
            lo, trim, hi = (vals[f"RC{c}_{k}"] for k in ("MIN", "TRIM", "MAX"))
            if lo is None or hi is None:
                raise TimeoutError(f"RC{c}_MIN / RC{c}_MAX not received")
            out[a] = (c, lo, (lo + hi) / 2.0 if trim is None else trim, hi)
        return out
