"""MissionRules: values, presets and validation (docs/rules.md)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from iarc_gym.rules import PRESETS, MissionRules, get_rules, preset_names


def test_firmware_defaults_match_mission7():
    r = get_rules()
    assert r.name == "firmware"
    assert (r.arena_size, r.time_limit, r.n_targets, r.n_obstacles) == (20.0, 600.0, 10, 4)
    assert (r.target_speed, r.noise_period, r.noise_duration) == (0.33, 5.0, 0.85)
    assert (r.noise_wheel_offset_min, r.noise_wheel_offset_max) == (-0.032, 0.031)
    assert (r.reverse_period, r.reverse_duration, r.touch_duration) == (20.0, 2.456, 0.614)
    assert r.reverse_angle == math.pi and r.touch_angle == math.pi / 4
    assert (r.obstacle_speed, r.obstacle_circle_radius, r.target_start_radius) == (0.33, 5.0, 1.0)
    assert (r.points_green, r.points_other, r.ceiling) == (2000.0, -1000.0, 3.0)
    assert r.spin_rate == pytest.approx(math.radians(73.3), rel=1e-3)


def test_presets():
    assert set(preset_names()) == {"firmware", "create2", "thesis", "rules_text"}
    assert PRESETS["create2"].reverse_duration == 2.150
    assert PRESETS["create2"].touch_duration == pytest.approx(2.150 / 4)
    th = PRESETS["thesis"]
    assert th.instant_turns and th.noise_turn_range == pytest.approx((-math.radians(20), 0.0))
    assert PRESETS["rules_text"].noise_turn_range == pytest.approx(
        (-math.radians(20), math.radians(20))
    )


def test_unknown_preset_lists_the_valid_ones():
    with pytest.raises(ValueError, match="firmware, create2, thesis, rules_text"):
        get_rules("nope")
    with pytest.raises(TypeError):
        get_rules(3)


@pytest.mark.parametrize(
    "field, value",
    [
        ("target_speed", -0.1),
        ("obstacle_speed", -1.0),
        ("noise_period", 0.0),
        ("reverse_period", 0.0),
        ("arena_size", -20.0),
        ("time_limit", 0.0),
        ("pole_height_min", 3.0),
        ("noise_wheel_offset_min", 0.5),
        ("max_faults", 0),
        ("target_radius", float("nan")),
        ("noise_duration", 6.0),
    ],
)
def test_invalid_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        get_rules().replace(**{field: value})


def test_noise_turn_range_min_above_max_is_rejected():
    with pytest.raises(ValueError, match="noise_turn_min"):
        MissionRules(noise_turn_min=0.2, noise_turn_max=0.1)
    with pytest.raises(ValueError, match="together"):
        MissionRules(noise_turn_min=0.2)


def test_rules_are_frozen_and_replace_validates():
    r = get_rules()
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.target_speed = 1.0  # type: ignore[misc]
    r2 = r.replace(max_faults=3)
    assert r2.max_faults == 3 and r2.name == "custom" and r.max_faults == 1


def test_kernel_params_carry_every_number():
    r = get_rules("rules_text")
    p = r.kernel_params()[0]
    assert p["target_speed"] == r.target_speed
    assert p["noise_turn_lo"] == pytest.approx(-math.radians(20))
    assert p["half_size"] == 10.0
    names = set(p.dtype.names)
    for f in dataclasses.fields(r):
        if f.name not in ("name", "noise_turn_min", "noise_turn_max"):
            assert f.name in names
