"""A pinhole camera fixed to the UAV: intrinsics, mount, pose, projection and back-projection.

Thesis chapter 5 ("Computer Vision"): the X8 carries a downward-facing 1/3" CCD camera. The
model here is an ideal pinhole (no lens distortion) with square pixels.

Frames:

- world: ENU, metres, origin at the arena centre (``iarc_gym.sim.state``).
- body: x forward, y left, z up; body to world is R = Rz(psi) Ry(theta) Rx(phi), the
  X8's Euler angles (``iarc_gym.vehicle.x8``). The kinematic UAV model has no attitude:
  it is level with yaw 0.
- camera: OpenCV's, x right, y down, z along the optical axis. Mounted straight down (all
  mount angles 0), image up is the body's nose (+x body) and image right its right (-y
  body).

Pixel coordinates follow OpenCV: (u, v) with the centre of pixel (i, j) at (i, j), so the
principal point of a W x H image is ((W - 1) / 2, (H - 1) / 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CameraParams", "CameraPose", "Camera", "euler_to_matrix", "R_BODY_CAM_DOWN"]

R_BODY_CAM_DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""Rotation camera to body of the downward mount: its columns are the camera's x, y, z axes
in body coordinates (x_cam = -y_body, y_cam = -x_body, z_cam = -z_body)."""


@dataclass(frozen=True)
class CameraParams:
    """Intrinsics and mount of the UAV camera.

    Defaults: a 1/3" sensor (4.8 mm x 3.6 mm) behind a 2.8 mm lens, about 81 deg of
    horizontal field of view, read out at 640 x 480 (docs/perception.md, "Camera"; the stock
    camera's field of view is not published, so it is a parameter).
    """

    hfov_deg: float = 81.0
    """Horizontal field of view, deg, in (1, 179)."""
    width: int = 640
    """Image width, px."""
    height: int = 480
    """Image height, px."""
    mount_roll: float = 0.0
    """Rotation of the camera about the body x axis, applied after the downward mount, rad."""
    mount_pitch: float = 0.0
    """Rotation about the body y axis (positive tilts the view toward the tail), rad."""
    mount_yaw: float = 0.0
    """Rotation about the body z axis, rad."""
    mount_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Optical centre relative to the centre of the UAV's underside, body frame, m."""
    near: float = 0.01
    """Near clipping distance along the optical axis, m: nothing closer is drawn."""

    def __post_init__(self) -> None:
        for name in ("hfov_deg", "near", "mount_roll", "mount_pitch", "mount_yaw"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"CameraParams.{name} must be a number, got {type(v).__name__}")
            if not math.isfinite(v):
                raise ValueError(f"CameraParams.{name} must be finite, got {v}")
        if not 1.0 < self.hfov_deg < 179.0:
            raise ValueError(f"CameraParams.hfov_deg must be in (1, 179), got {self.hfov_deg}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise TypeError(f"CameraParams.{name} must be an int, got {type(v).__name__}")
            if not 8 <= v <= 8192:
                raise ValueError(f"CameraParams.{name} must be in [8, 8192] px, got {v}")
        if self.near <= 0:
            raise ValueError(f"CameraParams.near must be > 0 m, got {self.near}")
        off = np.asarray(self.mount_offset, dtype=float)
        if off.shape != (3,) or not np.all(np.isfinite(off)):
            raise ValueError(f"CameraParams.mount_offset must be 3 finite numbers, got {off}")

    @property
    def focal_px(self) -> float:
        """Focal length in pixels, f = (W / 2) / tan(hfov / 2)."""
        return 0.5 * self.width / math.tan(0.5 * math.radians(self.hfov_deg))

    @property
    def principal_point(self) -> tuple[float, float]:
        """(cx, cy), px: the image centre."""
        return (0.5 * (self.width - 1), 0.5 * (self.height - 1))

    @property
    def K(self) -> np.ndarray:
        """The 3 x 3 intrinsic matrix."""
        f = self.focal_px
        cx, cy = self.principal_point
        return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])

    @property
    def R_body_cam(self) -> np.ndarray:
        """Rotation camera to body: the mount angles applied to the downward mount."""
        return euler_to_matrix(self.mount_roll, self.mount_pitch, self.mount_yaw) @ R_BODY_CAM_DOWN


def euler_to_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi) (body to world, the X8's convention), angles in rad."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


@dataclass(frozen=True)
class CameraPose:
    """Where the camera is: ``R_world_cam`` (3, 3) camera to world, ``position`` (3,) m world."""

    R_world_cam: np.ndarray
    position: np.ndarray

    @property
    def R_cam_world(self) -> np.ndarray:
        return self.R_world_cam.T

    def to_camera(self, points_world: np.ndarray) -> np.ndarray:
        """World points (..., 3) m to camera coordinates (..., 3) m."""
        return (np.asarray(points_world, float) - self.position) @ self.R_world_cam

    @property
    def facing_down(self) -> float:
        """Cosine between the optical axis and straight down (1 for a level downward camera)."""
        return float(-self.R_world_cam[2, 2])


class Camera:
    """The UAV camera: a :class:`CameraParams` and the derived matrices (computed once)."""

    def __init__(self, params: CameraParams | None = None) -> None:
        if params is not None and not isinstance(params, CameraParams):
            raise TypeError(f"params must be a CameraParams, got {type(params).__name__}")
        self.params = params or CameraParams()
        self.K = self.params.K
        self.f = self.params.focal_px
        self.cx, self.cy = self.params.principal_point
        self.width = self.params.width
        self.height = self.params.height
        self.R_body_cam = self.params.R_body_cam
        self.offset_body = np.asarray(self.params.mount_offset, float)
        self.near = self.params.near

    def pose(self, uav_pos, euler=(0.0, 0.0, 0.0)) -> CameraPose:
        """The camera's pose from the UAV's: ``uav_pos`` (3,) m world (z the underside's
        altitude) and ``euler`` (phi, theta, psi) rad. Raises ``ValueError`` for a pose
        that is not 6 finite numbers."""
        p = np.asarray(uav_pos, dtype=float).reshape(-1)
        e = np.asarray(euler, dtype=float).reshape(-1)
        if p.shape != (3,) or e.shape != (3,):
            raise ValueError(f"pose needs uav_pos (3,) and euler (3,), got {p.shape}, {e.shape}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(e))):
            raise ValueError(f"camera pose is not finite: uav_pos={p}, euler={e}")
        R_wb = euler_to_matrix(*e)
        return CameraPose(R_wb @ self.R_body_cam, p + R_wb @ self.offset_body)

    def project(self, pose: CameraPose, points_world) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (..., 2) and depths (..., ) m along the optical axis of world points
        (..., 3). Points at or behind the near plane get NaN pixels."""
        pc = pose.to_camera(points_world)
        z = pc[..., 2]
        ok = z > self.near
        zs = np.where(ok, z, np.nan)
        uv = np.stack([self.f * pc[..., 0] / zs + self.cx, self.f * pc[..., 1] / zs + self.cy], -1)
        return uv, z

    def rays_world(self, pose: CameraPose, pixels) -> np.ndarray:
        """Unit ray directions (..., 3), world frame, through pixels (..., 2)."""
        px = np.asarray(pixels, float)
        d = np.stack(
            [
                (px[..., 0] - self.cx) / self.f,
                (px[..., 1] - self.cy) / self.f,
                np.ones(px.shape[:-1]),
            ],
            -1,
        )
        d = d @ pose.R_world_cam.T
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def backproject_to_plane(self, pose: CameraPose, pixels, plane_z: float) -> np.ndarray:
        """World points (..., 3) where the rays through ``pixels`` (..., 2) meet the
        horizontal plane z = ``plane_z`` m; NaN where a ray misses it (parallel, or the plane
        behind the camera)."""
        d = self.rays_world(pose, pixels)
        dz = d[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (plane_z - pose.position[2]) / dz
        ok = np.isfinite(s) & (s > 0)
        s = np.where(ok, s, np.nan)
        return pose.position + d * s[..., None]

    def in_image(self, uv, margin: float = 0.0) -> np.ndarray:
        """Whether pixels (..., 2) lie inside the image, at least ``margin`` px from its edge."""
        uv = np.asarray(uv, float)
        with np.errstate(invalid="ignore"):
            return (
                (uv[..., 0] >= -0.5 + margin)
                & (uv[..., 0] <= self.width - 0.5 - margin)
                & (uv[..., 1] >= -0.5 + margin)
                & (uv[..., 1] <= self.height - 0.5 - margin)
            )

    def corner_pixels(self) -> np.ndarray:
        """(4, 2) px: the image's four corners."""
        w, h = self.width - 0.5, self.height - 0.5
        return np.array([[-0.5, -0.5], [w, -0.5], [w, h], [-0.5, h]])

    def depth_range_on_plane(self, pose: CameraPose, plane_z: float) -> tuple[float, float]:
        """(min, max) depth, m along the optical axis, of the plane z = ``plane_z`` over the
        image (sampled at the corners, edge midpoints and centre); (nan, nan) when no pixel
        sees it, max = inf when the horizon is in view."""
        w, h = self.width - 0.5, self.height - 0.5
        px = np.array(
            [
                [-0.5, -0.5],
                [w, -0.5],
                [w, h],
                [-0.5, h],
                [self.cx, -0.5],
                [self.cx, h],
                [-0.5, self.cy],
                [w, self.cy],
                [self.cx, self.cy],
            ]
        )
        pts = self.backproject_to_plane(pose, px, plane_z)
        hit = np.all(np.isfinite(pts), axis=-1)
        if not hit.any():
            return (math.nan, math.nan)
        depth = pose.to_camera(pts[hit])[:, 2]
        zmax = math.inf if not hit.all() else float(depth.max())
        return (float(depth.min()), zmax)

    def apparent_radius(self, radius: float, depth: float) -> float:
        """Image radius, px, of a circle of ``radius`` m facing the camera at ``depth`` m."""
        return self.f * radius / depth
