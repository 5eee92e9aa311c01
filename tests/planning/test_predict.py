"""What a target does if left alone, and the turns that point it at the green line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.planning.predict import (
    aim_bias,
    exit_in,
    noise_drift_rate,
    noise_spread,
    off_north,
    rotate,
    touches_needed,
)
from iarc_gym.rules import get_rules
from iarc_gym.sim import World

Q = math.pi / 4


def unit(deg):
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


@pytest.mark.parametrize("heading, off", [(90, 0), (135, 45), (180, 90), (270, 180), (45, 315)])
def test_off_north_is_the_clockwise_turn_to_north(heading, off):
    assert math.degrees(off_north(unit(heading))) == pytest.approx(off % 360, abs=1e-9)


@pytest.mark.parametrize(
    "off_deg, k",
    [(0, 0), (20, 0), (340, 0), (45, 1), (90, 2), (180, 4), (300, 7), (67, 1), (68, 2)],
)
def test_touches_needed_brings_the_heading_within_tolerance(off_deg, k):
    got = int(touches_needed(np.array(math.radians(off_deg)), Q, math.pi / 8))
    assert got == k
    left = math.radians(off_deg) - got * Q  # each touch turns 45 degrees clockwise
    assert min(abs(left), abs(2 * math.pi - left)) <= math.pi / 8 + 1e-9


def test_exit_in_gives_the_edge_and_time_of_a_straight_drive():
    pos = np.array([[0.0, 5.0], [0.0, 0.0], [9.0, 0.0], [0.0, 0.0]])
    vel = np.array([[0.0, 0.5], [0.0, -1.0], [1.0, 1.0], [0.0, 0.0]])
    t, edge = exit_in(pos, vel, 10.0)
    np.testing.assert_allclose(t[:3], [10.0, 10.0, 1.0])
    assert list(edge) == [0, 1, 2, -1] and np.isinf(t[3])


@pytest.mark.parametrize("preset", ["firmware", "create2", "thesis", "rules_text"])
def test_noise_drift_rate_is_the_mean_noise_turn_per_period(preset):
    ru = get_rules(preset)
    lo, hi = ru.noise_turn_range
    assert noise_drift_rate(ru) == pytest.approx((lo + hi) / 2 / ru.noise_period)
    if preset == "thesis":  # up to 20 deg clockwise every 5 s: 10 deg per 5 s on average
        assert math.degrees(noise_drift_rate(ru)) == pytest.approx(-2.0)
    if preset == "rules_text":
        assert noise_drift_rate(ru) == 0.0


@pytest.mark.parametrize("preset", ["firmware", "thesis", "rules_text"])
def test_the_targets_headings_drift_as_the_rules_noise_says(preset):
    """Targets alone (no obstacles, reversals later than the run) turn on average by the
    drift rate times the time, and spread by the noise's spread: three noise intervals
    (at 5, 10 and 15 s) by 17 s."""
    ru = get_rules(preset).replace(n_obstacles=0, reverse_period=100.0)
    w = World(64, 0, ru, uav_radius=0.3)
    w.reset(rngs=[np.random.default_rng(s) for s in range(64)])
    h0 = w.state.target_heading.copy()
    for _ in range(170):
        w.step(0.1)
    assert w.state.target_in_play.all()
    turned = np.mod(w.state.target_heading - h0 + np.pi, 2 * np.pi) - np.pi
    expect = noise_drift_rate(ru) * 3 * ru.noise_period
    assert math.degrees(turned.mean()) == pytest.approx(math.degrees(expect), abs=1.5)
    spread = noise_spread(ru, np.array(3 * ru.noise_period))
    assert turned.std() == pytest.approx(float(spread), rel=0.12)


def test_rotate_turns_counter_clockwise():
    v = rotate(np.array([[1.0, 0.0], [0.0, 2.0]]), np.array([math.pi / 2, -math.pi / 2]))
    np.testing.assert_allclose(v, [[0.0, 1.0], [2.0, 0.0]], atol=1e-12)


def test_aim_bias_is_half_the_drift_on_the_way_up_to_the_leg():
    drift = -math.radians(2.0)  # thesis: clockwise
    b = aim_bias(np.array([0.0, 3.3, 6.6, 19.0]), 0.33, drift, 17.0)
    np.testing.assert_allclose(b, -0.5 * drift * np.array([0.0, 10.0, 17.0, 17.0]))
    assert (b >= 0).all()  # a clockwise drift: aim counter-clockwise (west) of north
    assert (aim_bias(np.array([5.0]), 0.33, 0.0, 17.0) == 0).all()
