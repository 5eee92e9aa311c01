"""MissionRules: values, presets and validation (docs/rules.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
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


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_validates(name):
    preset = PRESETS[name]
    # dataclasses.replace re-runs every check on the preset's values
    assert dataclasses.replace(preset) == preset
    assert MissionRules(**{f.name: getattr(preset, f.name) for f in dataclasses.fields(preset)})


@pytest.mark.parametrize(
    "changes, names",
    [
        (dict(success_herded=11), ("success_herded", "n_targets")),
        (dict(n_targets=3), ("success_herded", "n_targets")),
        (dict(success_herded=0), ("success_herded",)),
        (dict(ceiling=0.08), ("ceiling", "target_height", "touch_tolerance")),
        (dict(ceiling=0.12), ("ceiling", "target_height", "touch_tolerance")),
        (dict(target_height=3.5), ("ceiling", "target_height", "touch_tolerance")),
        (
            dict(obstacle_circle_radius=9.9),
            ("obstacle_circle_radius", "obstacle_radius", "arena_size"),
        ),
        (dict(arena_size=10.2), ("obstacle_circle_radius", "obstacle_radius", "arena_size")),
        (
            dict(n_obstacles=32, obstacle_radius=0.6),
            ("n_obstacles", "obstacle_circle_radius", "obstacle_radius"),
        ),
        (dict(target_start_radius=9.9), ("target_start_radius", "target_radius", "arena_size")),
        (dict(target_radius=0.4), ("n_targets", "target_start_radius", "target_radius")),
        (dict(n_targets=30), ("n_targets", "target_start_radius", "target_radius")),
        (
            dict(target_start_radius=4.8),
            ("obstacle_circle_radius", "target_start_radius", "obstacle_radius", "target_radius"),
        ),
        (dict(uav_start_inset=10.0), ("uav_start_inset", "arena_size")),
        (dict(uav_start_inset=25.0), ("uav_start_inset", "arena_size")),
        (dict(pole_height_min=2.5), ("pole_height_min", "pole_height_max")),
        (dict(noise_duration=5.0), ("noise_duration", "noise_period")),
        (dict(noise_period=0.5), ("noise_duration", "noise_period")),
        (dict(reverse_duration=20.0), ("reverse_duration", "reverse_period", "instant_turns")),
        (dict(bumper_half_angle=0.0), ("bumper_half_angle",)),
        (dict(bumper_half_angle=3.5), ("bumper_half_angle",)),
        (dict(grid_spacing=21.0), ("grid_spacing", "arena_size")),
        (dict(noise_wheel_offset_max=-0.04), ("noise_wheel_offset_min", "noise_wheel_offset_max")),
    ],
)
def test_inconsistent_rules_are_rejected_naming_the_fields(changes, names):
    with pytest.raises(ValueError) as e:
        get_rules().replace(**changes)
    for name in names:
        assert name in str(e.value)


def test_consistency_limits_are_inclusive_where_the_bodies_only_touch():
    r = get_rules()
    # neighbours on the start circle exactly touching, obstacles exactly on the edge line
    touching = 2 * r.target_start_radius * math.sin(math.pi / r.n_targets) / 2
    assert r.replace(target_radius=touching).target_radius == touching
    assert r.replace(obstacle_circle_radius=10.0 - r.obstacle_radius).n_obstacles == 4
    assert r.replace(success_herded=r.n_targets).success_herded == 10
    # a reversal longer than its period is fine when turns are instant (thesis)
    assert get_rules("thesis").replace(reverse_duration=25.0).instant_turns


@pytest.mark.parametrize(
    "field, value",
    [
        ("n_targets", 10.0),
        ("n_targets", "10"),
        ("max_faults", True),
        ("contact_iterations", 4.5),
        ("success_herded", np.float64(4.0)),
        ("target_speed", "0.33"),
        ("target_speed", True),
        ("ceiling", None),
        ("arena_size", [20.0]),
        ("noise_turn_max", "0.1"),
        ("instant_turns", 1),
        ("uav_collision_is_fault", "yes"),
        ("fault_ends_match", 1),
        ("name", 3),
    ],
)
def test_values_of_the_wrong_type_are_rejected_naming_the_field(field, value):
    with pytest.raises(TypeError, match=field):
        get_rules().replace(**{field: value})


def test_numpy_numbers_are_accepted():
    r = get_rules().replace(
        n_targets=np.int64(10), target_speed=np.float64(0.3), instant_turns=np.bool_(True)
    )
    assert r.n_targets == 10 and r.target_speed == 0.3


BOUNDED = [
    ("n_targets", 65),
    ("n_targets", 0),
    ("n_obstacles", 33),
    ("contact_iterations", 10**9),
    ("contact_iterations", 0),
    ("max_faults", 0),
]


@pytest.mark.parametrize("field, value", BOUNDED)
def test_counts_are_bounded_so_that_no_step_can_stall(field, value):
    with pytest.raises(ValueError, match=field):
        MissionRules().replace(**{field: value})
