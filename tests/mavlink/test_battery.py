"""The simulated vehicle's battery model (iarc_gym/mavlink/battery.py)."""

from __future__ import annotations

import pytest

from iarc_gym.mavlink.battery import BatteryParams, battery_current, battery_voltage, drain


def test_current_follows_thrust_and_charge_drains_by_it():
    p = BatteryParams()
    assert battery_current(p, False, 1.0) == p.avionics_current_a
    assert battery_current(p, True, 0.0) == p.idle_current_a
    assert battery_current(p, True, 1.0) == pytest.approx(p.hover_current_a)
    assert battery_current(p, True, 1.2) > p.hover_current_a
    # an hour at capacity_mah / 1000 A empties the pack
    assert drain(p, 100.0, p.capacity_mah / 1000.0, 3600.0) == pytest.approx(0.0, abs=1e-9)
    assert drain(p, 50.0, 10.0, 36.0) == pytest.approx(50.0 - 1.0)  # 100 mAh of 10,000
    assert drain(p, 0.0, 10.0, 1.0) == 0.0


def test_voltage_is_linear_in_charge_and_sags_under_load():
    p = BatteryParams()
    assert battery_voltage(p, 100.0, 0.0) == pytest.approx(16.8)
    assert battery_voltage(p, 0.0, 0.0) == pytest.approx(14.0)
    assert battery_voltage(p, 100.0, 40.0) == pytest.approx(16.8 - 0.8)
    with pytest.raises(ValueError):
        BatteryParams(cell_empty_v=4.3)
    with pytest.raises(ValueError):
        BatteryParams(capacity_mah=float("nan"))
