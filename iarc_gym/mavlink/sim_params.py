"""The simulated vehicle's parameters on the link: PARAM_REQUEST_LIST, PARAM_REQUEST_READ
and PARAM_SET (:class:`ParamsMixin`, a part of :class:`~.sim_vehicle.SimVehicle`).

The table itself is each autopilot's (:func:`~.sim_personality.default_parameters`);
values travel as that autopilot encodes them (:func:`~.modes.param_to_wire`: PX4's
integers bytewise) and a value outside its range is refused
(:func:`~.limits.param_problem`; docs/mavlink.md, "Limits of the simulated vehicle").
"""

from __future__ import annotations

from .limits import param_problem
from .modes import MAV_PARAM_TYPE_REAL32, Autopilot, param_from_wire, param_to_wire
from .sim_personality import ARDUCOPTER_STREAMS, default_parameters

__all__ = ["ParamsMixin", "PARAMS_PER_TICK"]

PARAMS_PER_TICK = 8
"""PARAM_VALUE messages sent per physics tick while answering PARAM_REQUEST_LIST."""


class ParamsMixin:
    """The parameter protocol of :class:`~.sim_vehicle.SimVehicle`.

    State (:meth:`_init_params`): ``param_table`` (name -> (value, MAV_PARAM_TYPE)),
    ``_param_names`` (the table's order: PARAM_VALUE's index) and ``_param_queue`` (the
    indices a PARAM_REQUEST_LIST still owes, sent a few a tick).
    """

    def _init_params(self) -> None:
        self.param_table = default_parameters(self.personality.value)
        self._param_names = list(self.param_table)
        self._param_queue: list[int] = []

    def param(self, name: str) -> float:
        """A parameter's current value."""
        return float(self.param_table[name][0])

    def _on_PARAM_REQUEST_LIST(self, m) -> None:
        # sent from the telemetry loop, a few a tick, as autopilots do; a new request
        # starts the list again (so a flood of requests costs no more than one)
        self._param_queue = list(range(len(self._param_names)))

    def _on_PARAM_REQUEST_READ(self, m) -> None:
        pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
        pid = pid.rstrip("\0")
        if m.param_index >= 0:
            if m.param_index < len(self._param_names):
                self._send_param(int(m.param_index))
        elif pid in self.param_table:
            self._send_param(self._param_names.index(pid))

    def _on_PARAM_SET(self, m) -> None:
        """PARAM_SET: the value is taken and echoed, unless it is NaN or inf, not whole
        for an integer parameter or outside the parameter's range
        (:func:`~.limits.param_range`): then it is refused with a STATUSTEXT and the
        value kept is echoed. Unknown names are ignored."""
        pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
        pid = pid.rstrip("\0")
        if pid not in self.param_table:
            return
        ptype = self.param_table[pid][1]
        value = param_from_wire(m.param_value, ptype, self.personality)
        integer = ptype != MAV_PARAM_TYPE_REAL32
        why = param_problem(self.personality, pid, value, integer, limits=self.limits)
        if why:
            self._text(why)
            self._send_param(self._param_names.index(pid))
            return
        self.param_table[pid] = (value, ptype)
        for sid, (name, _) in ARDUCOPTER_STREAMS.items():
            if name == pid and self.personality is Autopilot.ARDUPILOT:
                self._apply_stream(sid)
        self._send_param(self._param_names.index(pid))

    def _send_param(self, index: int) -> None:
        name = self._param_names[index]
        value, ptype = self.param_table[name]
        wire = param_to_wire(value, ptype, self.personality)
        self._send("param_value", name.encode(), wire, ptype, len(self._param_names), index)

    def _send_params_due(self) -> None:
        """The next :data:`PARAMS_PER_TICK` parameters a PARAM_REQUEST_LIST asked for."""
        if self._param_queue:
            for i in self._param_queue[:PARAMS_PER_TICK]:
                self._send_param(i)
            del self._param_queue[:PARAMS_PER_TICK]
