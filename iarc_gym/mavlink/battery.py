"""The simulated vehicle's battery: a simple discharge model (docs/mavlink.md,
"Telemetry the simulated vehicle sends").

The current follows the thrust: ``idle_current_a`` with the motors at idle (armed on the
ground), rising as thrust^1.5 (rotor power of momentum theory) to ``hover_current_a`` at
hover thrust; ``avionics_current_a`` while disarmed. The charge drains by the current
(coulomb counting); the pack voltage is linear in the charge left between
``cell_empty_v`` and ``cell_full_v`` per cell, less the sag of ``resistance_ohm``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["BatteryParams", "battery_current", "battery_voltage", "drain"]


@dataclass(frozen=True)
class BatteryParams:
    """The pack of the simulated X8 (SI units).

    Attributes:
        cells: cells in series (4S, as the X8's 14.8 V pack).
        capacity_mah: mAh, charge of a full pack (the X8+'s 10,000 mAh).
        cell_full_v, cell_empty_v: V per cell at 100% and 0% (4.2 V and 3.5 V: a
            16.8 V full and a 14.0 V empty pack).
        hover_current_a: A, current at hover thrust (about 15 minutes of hover).
        idle_current_a: A, armed with the motors at idle.
        avionics_current_a: A, disarmed.
        resistance_ohm: Ohm, internal resistance of the pack (voltage sag).
    """

    cells: int = 4
    capacity_mah: float = 10_000.0
    cell_full_v: float = 4.2
    cell_empty_v: float = 3.5
    hover_current_a: float = 38.0
    idle_current_a: float = 3.0
    avionics_current_a: float = 0.5
    resistance_ohm: float = 0.02

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"BatteryParams.{f.name} must be a finite number, got {v!r}")
            if v < 0 or (v == 0 and f.name in ("cells", "capacity_mah")):
                raise ValueError(f"BatteryParams.{f.name} must be positive, got {v!r}")
        if not self.cell_empty_v < self.cell_full_v:
            raise ValueError("BatteryParams: cell_empty_v must be below cell_full_v")


def battery_current(p: BatteryParams, armed: bool, thrust_ratio: float) -> float:
    """A, the current drawn: disarmed ``avionics_current_a``; armed, idle plus
    (hover - idle) x ``thrust_ratio``^1.5 (thrust as a fraction of hover thrust)."""
    if not armed:
        return p.avionics_current_a
    r = max(0.0, float(thrust_ratio)) if math.isfinite(thrust_ratio) else 1.0
    return p.idle_current_a + (p.hover_current_a - p.idle_current_a) * r**1.5


def drain(p: BatteryParams, percent: float, current_a: float, dt_s: float) -> float:
    """%, the charge left after ``dt_s`` s at ``current_a`` A from ``percent`` %."""
    used = current_a * dt_s / 3.6 / p.capacity_mah * 100.0  # A s -> mAh -> %
    return min(100.0, max(0.0, percent - used))


def battery_voltage(p: BatteryParams, percent: float, current_a: float) -> float:
    """V, the pack voltage at ``percent`` % left while drawing ``current_a`` A."""
    frac = min(1.0, max(0.0, percent / 100.0))
    open_circuit = p.cells * (p.cell_empty_v + (p.cell_full_v - p.cell_empty_v) * frac)
    return max(0.0, open_circuit - p.resistance_ohm * current_a)
