"""Pursuit, parallel navigation, true and augmented PN, and the intercept bound."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.guidance import (
    augmented_proportional_navigation,
    intercept_time_bound,
    normal_velocity,
    parallel_navigation,
    parallel_navigation_feasible,
    pursuit,
    true_proportional_navigation,
)


def test_pursuit_points_at_the_target():
    np.testing.assert_allclose(pursuit([0, 0], [3, 4], 5.0), [3.0, 4.0])
    np.testing.assert_array_equal(pursuit([1, 1], [1, 1], 5.0), [0.0, 0.0])


def test_parallel_navigation_hand_computed():
    # LOS along +y; target moves +x at 1: v_N = (1, 0), the rest sqrt(4 - 1) along +y
    np.testing.assert_allclose(normal_velocity([0, 0], [0, 10], [1, 0]), [1.0, 0.0])
    np.testing.assert_allclose(parallel_navigation([0, 0], [0, 10], [1, 0], 2.0), [1, np.sqrt(3)])


def test_parallel_navigation_infeasible_and_on_target_are_defined():
    assert not parallel_navigation_feasible([0, 0], [0, 10], [3, 0], 2.0)
    np.testing.assert_allclose(parallel_navigation([0, 0], [0, 10], [3, 0], 2.0), [2.0, 0.0])
    np.testing.assert_allclose(parallel_navigation([0, 0], [0, 0], [3, 4], 2.0), [1.2, 1.6])
    np.testing.assert_array_equal(parallel_navigation([0, 0], [0, 0], [0, 0], 0.0), [0, 0])


def _fly(law, steps=4000, dt=0.01):
    r = np.array([0.0, 0.0])
    t = np.array([-20.0, 30.0])
    t_dot = np.array([1.5, 0.0])
    los0 = (t - r) / np.linalg.norm(t - r)
    dirs, closing = [], []
    for _ in range(steps):
        v = law(r, t, t_dot)
        r = r + v * dt
        t = t + t_dot * dt
        d = t - r
        if np.linalg.norm(d) < 0.05:
            break
        dirs.append(d / np.linalg.norm(d))
        closing.append(v @ t_dot / (np.linalg.norm(v) * np.linalg.norm(t_dot)))
    return los0, np.array(dirs), np.array(closing), np.linalg.norm(t - r)


def test_parallel_navigation_keeps_the_line_of_sight_direction():
    los0, dirs, _, miss = _fly(lambda r, t, td: parallel_navigation(r, t, td, 4.0))
    assert miss < 0.05
    np.testing.assert_allclose(dirs, np.broadcast_to(los0, dirs.shape), atol=1e-9)


def test_pursuit_ends_in_a_tail_chase():
    los0, dirs, closing, miss = _fly(lambda r, t, td: pursuit(r, t, 2.5), steps=20000)
    assert miss < 0.05
    assert abs(dirs[-1] @ los0) < 0.9  # the line of sight turned
    # from behind: flying along the target's velocity, the target dead ahead
    assert closing[-1] > 0.99 and dirs[-1][0] > 0.99


def test_true_pn_hand_computed_and_zero_on_collision_course():
    # r at origin still, target at (0, 10) moving +x at 1: LOS_dot = (1, 0), Vc = 0
    a = true_proportional_navigation([0, 0], [0, 2], [0, 10], [1, 0], nav_gain=4.0)
    # Vc = 2, normal LOS_dot = (1, 0), |LOS| = 10: a = 4 * 2 * (1, 0) / 10
    np.testing.assert_allclose(a, [0.8, 0.0])
    v = parallel_navigation([0, 0], [0, 10], [1, 0], 2.0)
    np.testing.assert_allclose(
        true_proportional_navigation([0, 0], v, [0, 10], [1, 0], nav_gain=4.0), [0, 0], atol=1e-12
    )
    np.testing.assert_array_equal(
        true_proportional_navigation([0, 0], [1, 0], [0, 0], [0, 0], nav_gain=4), 0
    )


def test_augmented_pn_adds_half_gain_target_acceleration_normal_to_los():
    a = augmented_proportional_navigation(
        [0, 0], [0, 2], [0, 10], [1, 0], t_ddot=[0.5, 3.0], nav_gain=4.0
    )
    np.testing.assert_allclose(a, [0.8 + 2 * 0.5, 0.0])


def test_intercept_bound():
    # target 10 m north moving east at 1, UAV at 2: (1 - 4) T^2 + 100 = 0
    assert intercept_time_bound([0, 0], [0, 10], [1, 0], 2.0) == pytest.approx(np.sqrt(100 / 3))
    assert intercept_time_bound([0, 0], [10, 0], [0, 0], 2.0) == pytest.approx(5.0)
    assert intercept_time_bound([0, 0], [10, 0], [3, 0], 2.0) == np.inf
    assert intercept_time_bound([0, 0], [0, 0], [3, 0], 2.0) == 0.0
    assert intercept_time_bound([0, 0], [-10, 0], [2, 0], 2.0) == pytest.approx(2.5)


def test_bad_input_raises():
    with pytest.raises(ValueError, match="t_dot"):
        parallel_navigation([0, 0], [0, 1], [np.nan, 0], 1.0)
    with pytest.raises(ValueError, match="v_max"):
        intercept_time_bound([0, 0], [0, 1], [0, 0], 0.0)
