"""The pinhole camera: intrinsics, projection of known points, back-projection, bad poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iarc_gym.perception import Camera, CameraParams, euler_to_matrix


def test_default_intrinsics_follow_the_field_of_view():
    cam = Camera()
    assert (cam.width, cam.height) == (640, 480)
    assert cam.f == pytest.approx(320.0 / math.tan(math.radians(40.5)))
    assert cam.f == pytest.approx(375, abs=1.0)  # docs/perception.md, "Camera"
    assert (cam.cx, cam.cy) == (319.5, 239.5)
    np.testing.assert_allclose(cam.K, [[cam.f, 0, 319.5], [0, cam.f, 239.5], [0, 0, 1]])


def test_known_points_project_to_the_expected_pixels():
    cam = Camera()
    pose = cam.pose([1.0, 2.0, 3.0])  # level, yaw 0: the nose (+x world) is image up
    pts = np.array([[1.0, 2.0, 0.0], [1.5, 2.0, 0.0], [1.0, 2.5, 0.0], [1.0, 2.0, 1.0]])
    uv, depth = cam.project(pose, pts)
    d = 0.5 * cam.f / 3.0
    np.testing.assert_allclose(uv[0], [cam.cx, cam.cy], atol=1e-9)
    np.testing.assert_allclose(uv[1], [cam.cx, cam.cy - d], atol=1e-9)  # ahead: up
    np.testing.assert_allclose(uv[2], [cam.cx - d, cam.cy], atol=1e-9)  # left: left
    np.testing.assert_allclose(depth, [3.0, 3.0, 3.0, 2.0])
    # yaw by +90 deg: the nose points to +y, so +y world is image up
    pose = cam.pose([1.0, 2.0, 3.0], [0.0, 0.0, math.pi / 2])
    uv, _ = cam.project(pose, pts[2])
    np.testing.assert_allclose(uv, [cam.cx, cam.cy - d], atol=1e-9)


def test_pixels_back_project_onto_the_plane_and_round_trip():
    cam = Camera()
    rng = np.random.default_rng(3)
    for euler in ([0.0, 0.0, 0.0], [0.15, -0.1, 2.0], [-0.2, 0.25, -1.0]):
        pose = cam.pose([0.3, -0.4, 2.2], euler)
        px = rng.uniform([0, 0], [639, 479], (50, 2))
        world = cam.backproject_to_plane(pose, px, 0.1)
        assert np.all(np.isfinite(world))
        np.testing.assert_allclose(world[:, 2], 0.1, atol=1e-12)
        uv, _ = cam.project(pose, world)
        np.testing.assert_allclose(uv, px, atol=1e-8)


def test_mount_angles_and_offset_move_the_view():
    level = Camera()
    tilted = Camera(CameraParams(mount_pitch=0.3, mount_offset=(0.1, 0.0, -0.05)))
    pl, pt = level.pose([0, 0, 2.0]), tilted.pose([0, 0, 2.0])
    np.testing.assert_allclose(pt.position, [0.1, 0.0, 1.95])
    assert pl.facing_down == pytest.approx(1.0)
    assert pt.facing_down == pytest.approx(math.cos(0.3))
    np.testing.assert_allclose(euler_to_matrix(0, 0, 0), np.eye(3))


@pytest.mark.parametrize("bad", [[np.nan, 0, 1], [0, np.inf, 1]])
def test_nan_pose_is_a_clear_error(bad):
    cam = Camera()
    with pytest.raises(ValueError, match="not finite"):
        cam.pose(bad)
    with pytest.raises(ValueError, match="not finite"):
        cam.pose([0, 0, 1], [0.0, np.nan, 0.0])


def test_camera_facing_the_sky_sees_no_floor():
    cam = Camera()
    pose = cam.pose([0, 0, 2.0], [math.pi, 0.0, 0.0])  # upside down
    assert pose.facing_down == pytest.approx(-1.0)
    assert math.isnan(cam.depth_range_on_plane(pose, 0.0)[0])
    assert np.all(np.isnan(cam.backproject_to_plane(pose, [[cam.cx, cam.cy]], 0.0)))
    uv, _ = cam.project(pose, [0, 0, 0])
    assert np.all(np.isnan(uv))


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="hfov"):
        CameraParams(hfov_deg=180)
    with pytest.raises(TypeError, match="width"):
        CameraParams(width=640.0)
    with pytest.raises(ValueError, match="mount_offset"):
        CameraParams(mount_offset=(0, 0))
    with pytest.raises(TypeError):
        Camera(params="wide")
