"""Rendering and Hough-circle detection: centre and radius, accuracy, bad poses and images."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.perception import (
    Camera,
    CircleDetector,
    DetectorParams,
    SceneRenderer,
    target_visibility,
)
from iarc_gym.rules import get_rules

RULES = get_rules("firmware")
FAR_OBSTACLES = np.array([[5.0, 0.0], [0.0, -5.0], [-5.0, 0.0], [0.0, 5.0]])
POLES = np.array([1.0, 1.5, 2.0, 0.5])


@pytest.fixture(scope="module")
def kit():
    cam = Camera()
    return cam, SceneRenderer(RULES, cam), CircleDetector(RULES, cam)


def render(ren, pose, tpos, obstacles=FAR_OBSTACLES, poles=POLES):
    tpos = np.asarray(tpos, float).reshape(-1, 2)
    ang = np.arange(len(tpos)) * 0.7
    tdir = np.stack([np.cos(ang), np.sin(ang)], -1)
    return ren.render(
        pose, tpos, tdir, np.ones(len(tpos), bool), obstacle_pos=obstacles, pole_height=poles
    )


def random_scene(rng, z):
    """Ten targets, non-overlapping, around a UAV at (x, y, z) with a random yaw."""
    c = rng.uniform(-3, 3, 2)
    half = 1.4 * z + 0.5
    pts = []
    while len(pts) < 10:
        p = c + rng.uniform(-half, half, 2)
        if all(np.hypot(*(p - q)) > 2.2 * RULES.target_radius for q in pts):
            pts.append(p)
    return np.array([c[0], c[1], z]), rng.uniform(-math.pi, math.pi), np.array(pts)


@pytest.mark.parametrize("z", [0.5, 1.0, 1.5, 2.0, 3.0])
def test_target_below_is_at_the_centre_with_the_predicted_radius(kit, z):
    cam, ren, det = kit
    pose = cam.pose([2.0, -1.0, z])
    img = render(ren, pose, [[2.0, -1.0]])
    d = det.detect(img, pose)
    assert len(d) == 1
    np.testing.assert_allclose(d.pixels[0], [cam.cx, cam.cy], atol=1.5)
    r_pred = cam.f * det.p.circle_fraction * RULES.target_radius / (z - RULES.target_height)
    assert d.radius_px[0] == pytest.approx(r_pred, rel=0.06)
    assert d.band[0] <= r_pred <= d.band[1]
    np.testing.assert_allclose(d.world[0], [2.0, -1.0], atol=0.01)


def test_clean_frames_give_every_visible_target_within_3_cm(kit):
    cam, ren, det = kit
    rng = np.random.default_rng(7)
    n_vis = 0
    for z in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0):
        for _ in range(4):
            uav, yaw, tpos = random_scene(rng, z)
            pose = cam.pose(uav, [0.0, 0.0, yaw])
            d = det.detect(render(ren, pose, tpos), pose)
            full, centre = target_visibility(cam, pose, tpos, np.ones(10, bool), rules=RULES)
            n_vis += int(full.sum())
            for j in np.flatnonzero(full):
                err = np.min(np.hypot(*(d.world - tpos[j]).T)) if len(d) else np.inf
                assert err < 0.03, (z, j, err)
            # no detection far from every target that is at least partly in view
            for w in d.world:
                assert np.min(np.hypot(*(tpos - w).T)) < 0.2
    assert n_vis >= 25


def test_tilted_camera_still_finds_targets(kit):
    cam, ren, det = kit
    tpos = np.array([[0.0, 0.0], [0.6, 0.3], [-0.5, -0.4]])
    for euler in ([0.15, 0.0, 0.3], [0.0, -0.2, -1.0], [0.1, 0.12, 2.0]):
        pose = cam.pose([0.1, 0.0, 1.8], euler)
        d = det.detect(render(ren, pose, tpos), pose)
        full, _ = target_visibility(cam, pose, tpos, np.ones(3, bool), rules=RULES)
        for j in np.flatnonzero(full):
            assert np.min(np.hypot(*(d.world - tpos[j]).T)) < 0.05


def test_obstacle_robots_are_not_targets(kit):
    cam, ren, det = kit
    pose = cam.pose([0.0, 0.0, 2.5])
    obstacles = np.array([[0.5, 0.3], [-0.6, -0.2], [5.0, 5.0], [-5.0, 5.0]])
    img = render(ren, pose, [[0.0, -0.7]], obstacles, np.array([0.3, 1.5, 1.0, 1.0]))
    d = det.detect(img, pose)
    assert len(d) == 1
    np.testing.assert_allclose(d.world[0], [0.0, -0.7], atol=0.03)


def test_sky_facing_or_grounded_camera_gives_no_detection(kit):
    cam, ren, det = kit
    tpos = [[0.0, 0.0]]
    for uav, euler in (
        ([0, 0, 2.0], [math.pi, 0, 0]),
        ([0, 0, 2.0], [0, math.pi / 2, 0]),
        ([0, 0, 0.05], [0, 0, 0]),
        ([0, 0, 0.0], [0, 0, 0]),
    ):
        pose = cam.pose(uav, euler)
        img = render(ren, pose, tpos)
        assert img.shape == (480, 640, 3) and img.dtype == np.uint8
        assert len(det.detect(img, pose)) == 0


def test_bad_image_is_a_clear_error(kit):
    cam, _, det = kit
    pose = cam.pose([0, 0, 1.0])
    with pytest.raises(ValueError, match="uint8"):
        det.detect(np.zeros((480, 640, 3), np.float32), pose)
    with pytest.raises(ValueError, match="shape"):
        det.detect(np.zeros((48, 64, 3), np.uint8), pose)
    with pytest.raises(ValueError, match="method"):
        DetectorParams(method="blob")
    with pytest.raises(TypeError):
        CircleDetector(RULES, cam, params={"dp": 1})


def test_robot_cut_by_the_border_gets_a_larger_sigma(kit):
    cam, ren, det = kit
    z = 1.5
    pose = cam.pose([0.0, 0.0, z])
    # image right is -y world (yaw 0): put a target 0.8 outer radii inside the right edge
    half_w = (cam.width / 2) * (z - RULES.target_height) / cam.f
    inner = np.array([0.0, 0.0])
    edge = np.array([0.0, -(half_w - 0.8 * RULES.target_radius)])
    d = det.detect(render(ren, pose, [inner, edge]), pose)
    assert len(d) == 2
    i_in = int(np.argmin(np.hypot(*(d.world - inner).T)))
    i_cut = 1 - i_in
    assert not d.cut[i_in] and d.cut[i_cut]
    assert d.sigma[i_cut] >= det.p.cut_sigma_m > d.sigma[i_in]
    assert np.hypot(*(d.world[i_cut] - edge)) < 0.1
