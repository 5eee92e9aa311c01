"""Potential fields (eqs. 3.1-3.10, 3.27-3.32) against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.guidance import (
    artificial_potential,
    attractive_field,
    attractive_field_velocity,
    attractive_potential,
    correlation_scale,
    repulsive_field,
    repulsive_potential,
)


def test_attractive_field_is_k_att_times_los():
    np.testing.assert_allclose(attractive_field([1.0, 2.0], [4.0, 6.0], 0.5), [1.5, 2.0])


def test_velocity_aware_field_adds_k_vel_target_velocity():
    v = attractive_field_velocity([0, 0], [3, 4], [1, -1], k_att=2.0, k_vel=0.5)
    np.testing.assert_allclose(v, [6.5, 7.5])


def test_repulsion_hand_computed():
    # UAV 1.5 m east of a point obstacle, rho 2, k_rep 3: 3 (1/1.5 - 1/2) / 1.5^2 east
    v = repulsive_field([1.5, 0.0], [[0.0, 0.0]], 0.0, rho=2.0, k_rep=3.0)
    np.testing.assert_allclose(v, [3 * (1 / 1.5 - 0.5) / 2.25, 0.0])


def test_repulsion_measures_from_the_surface_and_has_no_z():
    v = repulsive_field([0.0, 2.5, 7.0], [[0.0, 0.0]], 1.0, rho=2.0, k_rep=3.0)
    np.testing.assert_allclose(v, [0.0, 3 * (1 / 1.5 - 0.5) / 2.25, 0.0])


def test_repulsion_is_zero_beyond_rho():
    v = repulsive_field([2.01, 0.0], [[0.0, 0.0]], 0.0, rho=2.0, k_rep=3.0)
    np.testing.assert_array_equal(v, [0.0, 0.0])


def test_scaled_repulsion_is_zero_while_moving_away_and_full_head_on():
    kw = dict(rho=2.0, k_rep=3.0)
    full = repulsive_field([1.5, 0.0], [[0.0, 0.0]], 0.0, **kw)
    away = repulsive_field([1.5, 0.0], [[0.0, 0.0]], 0.0, r_dot=[1.0, 0.0], **kw)
    across = repulsive_field([1.5, 0.0], [[0.0, 0.0]], 0.0, r_dot=[0.0, 1.0], **kw)
    at = repulsive_field([1.5, 0.0], [[0.0, 0.0]], 0.0, r_dot=[-2.0, 0.0], **kw)
    np.testing.assert_array_equal(away, [0.0, 0.0])
    np.testing.assert_allclose(across, [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(at, full)


def test_correlation_is_cosine_and_one_at_rest():
    f = correlation_scale([1.0, 1.0], [0.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]])
    np.testing.assert_allclose(f, [np.sqrt(0.5), 0.0])
    np.testing.assert_array_equal(correlation_scale([0.0, 0.0], [0, 0], [[1.0, 0.0]]), [1.0])


def test_repulsion_sums_obstacles_and_respects_mask():
    o = [[1.0, 0.0], [-1.0, 0.0]]
    v = repulsive_field([0.0, 0.0], o, 0.0, rho=2.0, k_rep=1.0)
    np.testing.assert_allclose(v, [0.0, 0.0], atol=1e-15)
    v = repulsive_field([0.0, 0.0], o, 0.0, rho=2.0, k_rep=1.0, mask=[True, False])
    np.testing.assert_allclose(v, [-(1 - 0.5), 0.0])


def test_repulsion_is_finite_on_the_obstacle():
    v = repulsive_field([0.0, 0.0], [[0.0, 0.0]], 1.0, rho=2.0, k_rep=1.0, d_min=0.1)
    assert np.isfinite(v).all() and v[0] > 0


def test_potentials_hand_computed_and_batched():
    assert attractive_potential([0, 0], [3, 4], [1, 0], k_att=2.0, k_vel=4.0) == 25 + 2
    u = repulsive_potential([1.5, 0.0], [[0.0, 0.0]], 0.0, rho=2.0, k_rep=3.0)
    assert u == pytest.approx(0.5 * 3 * (1 / 1.5 - 0.5) ** 2)
    r = np.zeros((4, 5, 2))
    o = np.ones((4, 5, 3, 2)) * 10
    u = artificial_potential(r, r + 1, r, o, radii=1.0, k_att=1.0, k_vel=1.0, rho=2.0, k_rep=1.0)
    assert u.shape == (4, 5)
    np.testing.assert_allclose(u, 1.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_and_inf_raise_naming_the_input(bad):
    with pytest.raises(ValueError, match="r \\(UAV position\\)"):
        attractive_field([bad, 0.0], [0.0, 0.0], 1.0)
    with pytest.raises(ValueError, match="obstacles"):
        repulsive_field([0.0, 0.0], [[bad, 0.0]], 0.0, rho=1.0, k_rep=1.0)
