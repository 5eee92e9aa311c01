"""The combined PF-PN law (eq. 3.30 + 3.32), the 3D artificial target (3.33), the laws by
name (pfpn_safe among them) and U_art."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.guidance import (
    LAWS,
    GuidanceParams,
    SafetyParams,
    artificial_target,
    attractive_field_velocity,
    attractive_speed,
    braking_barrier,
    clip_speed,
    parallel_navigation,
    pfpn,
    reference_velocity,
    safety_filter,
    u_art,
    velocity_obstacle,
)

P = GuidanceParams(k_att=0.5, k_vel=1.0, k_rep=1.0, rho=2.0, speed_max=6.0)


def test_pfpn_hand_computed_2d():
    # LOS (0, 4), t_dot (1, 0): |v_att| = |(0.5*0 + 1, 0.5*4)| = sqrt(5); v_N = (1, 0)
    v = pfpn([0, 0], [0, 0], [0, 4], [1, 0], params=P)
    np.testing.assert_allclose(v, [1.0, 2.0])


def test_attractive_speed_saturates():
    assert attractive_speed([0, 0], [0, 100], [0, 0], P) == 6.0


def test_pfpn_never_nan_in_degenerate_cases():
    cases = [
        ([0, 0, 1], [0, 0, 0], [0, 0, 1], [0, 0, 0]),  # on the target, all still
        ([0, 0, 1], [0, 0, 0], [0, 0, 1], [9, 0, 0]),  # on a fast target
        ([0, 0, 2], [0, 0, 0], [0, 10, 0], [40, 0, 0]),  # infeasible crossing
    ]
    obstacles = np.array([[0.0, 0.0], [0.0, 5.0]])
    for r, rd, t, td in cases:
        for law in LAWS:
            v = reference_velocity(
                r, rd, t, td, obstacles=obstacles, radii=1.0, mask=None, params=P, law=law
            )
            assert np.isfinite(v).all()
            assert np.linalg.norm(v) <= P.speed_max + 1e-9


def test_artificial_target_switches_at_t_rho():
    t = np.array([0.0, 0.0, 0.1])
    far = artificial_target([0.0, 3.0, 0.1], t, t_alt=2.0, t_rho=3.0)
    near = artificial_target([0.0, 2.99, 0.1], t, t_alt=2.0, t_rho=3.0)
    np.testing.assert_allclose(far, [0, 0, 2.1])
    np.testing.assert_allclose(near, t)


def test_3d_law_climbs_toward_the_raised_target_then_descends():
    p = P.replace(t_alt=1.0, t_rho=2.0)
    up = pfpn([0, 0, 0.0], [0, 0, 0], [0, 20, 0.1], [0, 0, 0], params=p)
    down = pfpn([0, 0.5, 0.6], [0, 0, 0], [0, 0, 0.1], [0, 0, 0], params=p)
    assert up[2] > 0 and down[2] < 0


def test_scaled_and_unscaled_repulsion_differ_only_when_moving_away():
    o = np.array([[1.5, 5.0]])
    kw = dict(obstacles=o, radii=0.5, params=P)
    approach = [0.0, 3.0]
    assert not np.allclose(
        pfpn([0, 4.0], approach, [0, 20], [0, 0], scaled=True, **kw),
        pfpn([0, 4.0], [0.0, -3.0], [0, 20], [0, 0], scaled=True, **kw),
    )
    unscaled = pfpn([0, 4.0], [0.0, -3.0], [0, 20], [0, 0], scaled=False, **kw)
    plain = pfpn([0, 4.0], [0.0, -3.0], [0, 20], [0, 0], obstacles=None, params=P)
    assert not np.allclose(unscaled, plain)
    away = pfpn([0, 6.0], [0.0, 3.0], [0, 20], [0, 0], scaled=True, **kw)
    np.testing.assert_allclose(away, pfpn([0, 6.0], [0, 3.0], [0, 20], [0, 0], params=P))


def test_laws_are_batched():
    rng = np.random.default_rng(0)
    r = rng.normal(size=(5, 3))
    o = rng.normal(size=(5, 4, 2)) * 3
    for law in LAWS:
        v = reference_velocity(
            r, r * 0.1, r + 5, r * 0.2, obstacles=o, radii=0.5, mask=None, params=P, law=law
        )
        one = reference_velocity(
            r[2],
            r[2] * 0.1,
            r[2] + 5,
            r[2] * 0.2,
            obstacles=o[2],
            radii=0.5,
            mask=None,
            params=P,
            law=law,
        )
        assert v.shape == (5, 3)
        np.testing.assert_allclose(v[2], one)


def test_without_a_cap_and_with_k_vel_1_parallel_navigation_is_the_field_of_3_28():
    # |v_att|^2 - |v_N|^2 = (k_att |LOS| + t_dot . b)^2, so 3.30 gives back 3.28 itself
    p = GuidanceParams(k_att=0.7, k_vel=1.0, speed_max=math.inf)
    rng = np.random.default_rng(5)
    r, t, td = rng.normal(size=(3, 50, 2)) * np.array([5.0, 20.0, 1.0])[:, None, None]
    los = t - r
    ahead = 0.7 * np.linalg.norm(los, axis=-1) + (td * los).sum(-1) / np.linalg.norm(los, axis=-1)
    assert (ahead > 0).all()
    np.testing.assert_allclose(
        pfpn(r, np.zeros_like(r), t, td, params=p),
        attractive_field_velocity(r, t, td, k_att=0.7, k_vel=1.0),
        rtol=1e-12,
        atol=1e-12,
    )
    capped = pfpn(r, np.zeros_like(r), t, td, params=p.replace(speed_max=3.0))
    assert np.abs(np.linalg.norm(capped, axis=-1) - 3.0).max() < 1e-9


def test_pfpn_safe_is_pfpn_attraction_through_the_safety_filter():
    rng = np.random.default_rng(8)
    r = rng.uniform(-2, 2, (40, 3))
    rd = rng.normal(size=(40, 3))
    t = rng.uniform(-20, 20, (40, 3))
    td = rng.normal(size=(40, 3))
    o = rng.uniform(-6, 6, (40, 5, 2))
    p = P.replace(speed_max=3.0, safety=SafetyParams(margin=0.4))
    aim = np.array(t)
    att = clip_speed(parallel_navigation(r, aim, td, attractive_speed(r, aim, td, p)), 3.0)
    want = clip_speed(safety_filter(att, r, rd, o, radii=0.8, mask=None, params=p.safety), 3.0)
    got = reference_velocity(
        r, rd, t, td, obstacles=o, radii=0.8, mask=None, params=p, aim=True, law="pfpn_safe"
    )
    np.testing.assert_array_equal(got, want)
    free = reference_velocity(
        r, rd, t, td, obstacles=None, radii=None, mask=None, params=p, aim=True, law="pfpn_safe"
    )
    np.testing.assert_array_equal(free, att)


def test_pfpn_safe_turns_off_a_blocked_line_of_sight_where_pfpn_only_brakes():
    p = GuidanceParams()
    o = np.array([[0.0, 4.0]])
    kw = dict(obstacles=o, radii=1.3, mask=None, params=p)
    safe = reference_velocity([0, 0], [0, 3.0], [0, 20], [0, 0], **kw, law="pfpn_safe")
    plain = reference_velocity([0, 0], [0, 3.0], [0, 20], [0, 0], **kw, law="pfpn")
    turned, _ = velocity_obstacle([0.0, 3.0], [0, 0], o, radii=1.3, mask=None, params=p.safety)
    want = braking_barrier(turned, [0, 0], [0, 3.0], o, radii=1.3, mask=None, params=p.safety)
    np.testing.assert_array_equal(safe, want)
    assert np.linalg.norm(turned) == pytest.approx(3.0)  # the turn keeps the speed
    assert safe[0] < -0.5  # to the left: counter-clockwise
    assert plain[0] == 0.0 and plain[1] < 3.0  # pfpn only slows on the line of sight


def test_u_art_decreases_on_a_straight_approach():
    u = [u_art([0, y, 0.1], [0, 0, 0], [0, 20, 0.1], [0, 0, 0], params=P) for y in (0, 5, 10)]
    assert u[0] > u[1] > u[2]


def test_bad_input():
    with pytest.raises(ValueError, match="unknown guidance law 'nope'; valid laws: khatib"):
        reference_velocity([0, 0], [0, 0], [1, 1], [0, 0], law="nope")
    with pytest.raises(ValueError, match="r_dot"):
        pfpn([0, 0], [np.inf, 0], [1, 1], [0, 0])
    with pytest.raises(ValueError, match="k_att"):
        GuidanceParams(k_att=-1.0)
    with pytest.raises(ValueError, match="t_rho"):
        GuidanceParams(t_alt=2.0, t_rho=1.0)
    with pytest.raises(ValueError, match="speed_max"):
        GuidanceParams(speed_max=math.nan)
    with pytest.raises(ValueError, match="k_att"):
        GuidanceParams(k_att=math.inf)
    with pytest.raises(TypeError, match="GuidanceParams.safety"):
        GuidanceParams(safety=0.3)
