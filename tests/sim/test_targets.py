"""The target robot's firmware state machine (docs/rules.md, "Target robot")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from world_helpers import angle_diff, make_world, place_target, quiet_rules, run

from iarc_gym.sim import TargetMode
from iarc_gym.sim.targets import wrap_angle


def mode_intervals(w, seconds, dt, j=0, mode=TargetMode.REVERSE):
    """(start, end) times of the intervals target j spends in ``mode``."""
    spans, start = [], None
    t = 0.0
    for _ in range(int(round(seconds / dt))):
        w.step(dt)
        t = float(w.state.time[0])
        m = w.state.target_mode[0, j]
        if m == mode and start is None:
            start = t - dt
        elif m != mode and start is not None:
            spans.append((start, t - dt))
            start = None
    return spans


def test_drives_straight_at_target_speed():
    w = make_world(**quiet_rules())
    place_target(w, 0, 0.0, 0.0, 0.3)
    run(w, 4.0, dt=0.1)
    x, y = w.state.target_pos[0, 0]
    assert math.hypot(x, y) == pytest.approx(0.33 * 4.0, abs=1e-12)
    assert math.atan2(y, x) == pytest.approx(0.3, abs=1e-12)


def test_timed_reversal_every_20s_takes_2456ms_clockwise_without_translation():
    w = make_world(**quiet_rules())
    place_target(w, 0, -3.0, 0.0, 0.0)
    h0 = 0.0
    dt = 0.004
    spans = mode_intervals(w, 101.0, dt)
    starts = [round(s, 6) for s, _ in spans]
    assert starts == pytest.approx([20.0, 40.0, 60.0, 80.0, 100.0][: len(starts)], abs=dt)
    assert len(spans) >= 4
    for s, e in spans[:4]:
        assert e - s == pytest.approx(2.456, abs=dt + 1e-9)
    # Exact values from a step that lands on the events.
    w = make_world(**quiet_rules())
    place_target(w, 0, -3.0, 0.0, h0)
    run(w, 20.0, dt=0.1)
    p20 = w.state.target_pos[0, 0].copy()
    run(w, 1.228, dt=0.001)  # half way: -90 degrees
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    assert angle_diff(w.state.target_heading[0, 0], h0) == pytest.approx(-math.pi / 2, abs=1e-9)
    np.testing.assert_allclose(w.state.target_pos[0, 0], p20, atol=1e-12)
    run(w, 1.228, dt=0.001)
    assert abs(angle_diff(w.state.target_heading[0, 0], h0 - math.pi)) < 1e-9
    np.testing.assert_allclose(w.state.target_pos[0, 0], p20, atol=1e-12)


def test_spin_is_clockwise():
    w = make_world(**quiet_rules())
    place_target(w, 0, 0.0, 0.0, 0.0)
    run(w, 20.5, dt=0.1)
    # 0.5 s into the spin: heading decreased by 0.5 * 180/2.456 deg
    expected = -0.5 * math.pi / 2.456
    assert w.state.target_heading[0, 0] == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.3, 0.07])
def test_timings_do_not_depend_on_dt(dt):
    """The step is split at every event, so 42 s (two reversals, seven noise intervals)
    end in the same place for any dt."""
    ref = make_world(**quiet_rules())
    w = make_world(**quiet_rules())
    for x in (ref, w):
        place_target(x, 0, -8.0, 0.0, 0.1)
    run(ref, 42.0, dt=0.001)
    run(w, 42.0, dt=dt)
    assert w.state.time[0] == pytest.approx(42.0, abs=1e-9)
    np.testing.assert_allclose(w.state.target_pos, ref.state.target_pos, atol=1e-6)
    assert abs(angle_diff(w.state.target_heading[0, 0], ref.state.target_heading[0, 0])) < 1e-6


def test_noise_every_5s_start_to_start_for_850ms():
    w = make_world(**quiet_rules())
    place_target(w, 0, -3.0, 0.0, 0.0)
    spans = mode_intervals(w, 19.0, 0.002, mode=TargetMode.NOISE)
    starts = [s for s, _ in spans]
    assert starts == pytest.approx([5.0, 10.0, 15.0], abs=0.002 + 1e-9)
    for s, e in spans:
        assert e - s == pytest.approx(0.85, abs=0.002 + 1e-9)


def test_reversal_wins_a_tie_with_noise_and_noise_follows_it():
    w = make_world(**quiet_rules())
    place_target(w, 0, -3.0, 0.0, 0.0)
    run(w, 20.0, dt=0.1)
    run(w, 0.1, dt=0.1)
    assert w.state.target_mode[0, 0] == TargetMode.REVERSE
    # the noise timer was due at 20 s: it fires once the reversal ends at 22.456 s
    run(w, 2.5, dt=0.1)  # t = 22.6
    assert w.state.target_mode[0, 0] == TargetMode.NOISE
    assert w.state.target_noise_elapsed[0, 0] == pytest.approx(22.6 - 22.456, abs=1e-9)


@pytest.mark.parametrize("preset", ["firmware", "create2", "rules_text"])
def test_noise_turn_within_preset_bound(preset):
    """Over many noise intervals every turn lies in the preset's range, and the range is
    used (both ends approached where it spans both signs)."""
    n = 64
    w = make_world(preset, n_worlds=n, n_targets=1, n_obstacles=0)
    lo, hi = w.rules.noise_turn_range
    turns = []
    for b in range(n):
        place_target(w, 0, 0.0, 0.0, 0.0, b=b)
    run(w, 5.0, dt=0.1)
    h0 = w.state.target_heading[:, 0].copy()
    run(w, 0.9, dt=0.1)
    turns = angle_diff(w.state.target_heading[:, 0], h0)
    assert np.all(turns >= lo - 1e-9) and np.all(turns <= hi + 1e-9)
    assert turns.min() < lo * 0.5 and turns.max() > hi * 0.5


def test_firmware_noise_bound_is_about_12_degrees():
    lo, hi = make_world().rules.noise_turn_range
    assert math.degrees(lo) == pytest.approx(-12.08, abs=0.05)
    assert math.degrees(hi) == pytest.approx(11.70, abs=0.05)


def test_thesis_preset_instant_turns_and_clockwise_noise():
    n = 64
    w = make_world("thesis", n_worlds=n, n_targets=1, n_obstacles=0)
    for b in range(n):
        place_target(w, 0, 0.0, 0.0, 0.0, b=b)
    run(w, 4.9, dt=0.1)
    h0 = w.state.target_heading[:, 0].copy()
    run(w, 0.2, dt=0.1)
    turns = angle_diff(w.state.target_heading[:, 0], h0)
    assert np.all(turns <= 1e-12) and np.all(turns >= -math.radians(20) - 1e-12)
    assert np.all(w.state.target_mode[:, 0] == TargetMode.FORWARD)
    # instant reversal at 20 s
    w = make_world("thesis", **quiet_rules(noise_turn_min=0.0, noise_turn_max=0.0))
    place_target(w, 0, 0.0, 0.0, 0.5)
    run(w, 20.0, dt=0.1)
    run(w, 0.1, dt=0.1)
    assert abs(angle_diff(w.state.target_heading[0, 0], 0.5 - math.pi)) < 1e-12
    assert w.state.target_mode[0, 0] == TargetMode.FORWARD


def test_create2_reversal_takes_2150ms():
    w = make_world("create2", **quiet_rules())
    place_target(w, 0, -3.0, 0.0, 0.0)
    spans = mode_intervals(w, 24.0, 0.002)
    assert len(spans) == 1
    assert spans[0][1] - spans[0][0] == pytest.approx(2.150, abs=0.002 + 1e-9)


def test_wrap_angle():
    for a in (-10.0, -math.pi, 0.0, 3.0, math.pi, 7.5):
        wa = wrap_angle(a)
        assert -math.pi <= wa < math.pi
        assert math.cos(wa) == pytest.approx(math.cos(a)) and math.sin(wa) == pytest.approx(
            math.sin(a)
        )


def test_targets_start_evenly_on_the_1m_circle_facing_outward():
    w = make_world()
    p = w.state.target_pos[0]
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 1.0, atol=1e-12)
    angles = np.sort(np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi))
    np.testing.assert_allclose(np.diff(angles), 2 * np.pi / 10, atol=1e-12)
    outward = np.arctan2(p[:, 1], p[:, 0])
    np.testing.assert_allclose(angle_diff(w.state.target_heading[0], outward), 0.0, atol=1e-12)
    np.testing.assert_allclose(w.state.target_dir[0], p, atol=1e-12)
    assert np.all(w.state.target_mode[0] == TargetMode.FORWARD)
