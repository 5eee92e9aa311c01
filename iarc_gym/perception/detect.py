"""Target detection: Hough circles in a radius band set by the altitude, mapped to the world.

Thesis chapter 5 ("Computer Vision", figure 5.4) and appendix C ("iRobot Detection with
Hough Transform"): the grey image goes through ``cv2.HoughCircles`` (gradient method,
dp 1, minimum centre distance twice the minimum radius, Canny upper threshold 50,
accumulator threshold 15) with a fixed 85-87 px radius band that fits one altitude. Here
the band is derived every frame from the camera pose: a robot of radius R on the plate
plane z = h at depth Z along the optical axis appears with radius f R / Z px, and the
band spans the depths of that plane over the image, widened by a tolerance. Each circle's
centre is cast onto the plate plane through the camera pose. A circle whose centre is not
a saturated colour (the red or green top plate) is rejected, which removes obstacle
robots (grey tops) and floor-line crossings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..rules import MissionRules
from .camera import Camera, CameraPose

__all__ = ["DetectorParams", "Detections", "CircleDetector"]

_METHODS = {"gradient": cv2.HOUGH_GRADIENT, "gradient_alt": cv2.HOUGH_GRADIENT_ALT}


@dataclass(frozen=True)
class DetectorParams:
    """Numbers of the Hough-circle detector (px unless stated)."""

    method: str = "gradient"
    """``"gradient"`` (``cv2.HOUGH_GRADIENT``, the thesis') or ``"gradient_alt"``."""
    dp: float = 1.0
    """Inverse accumulator resolution (thesis: 1)."""
    canny_high: float = 50.0
    """Upper Canny threshold, param1 of ``HOUGH_GRADIENT`` (thesis: 50)."""
    accumulator: float = 15.0
    """Accumulator threshold, param2 of ``HOUGH_GRADIENT`` (thesis figure 5.4: 15)."""
    alt_param1: float = 300.0
    """param1 of ``HOUGH_GRADIENT_ALT`` (Canny upper threshold)."""
    alt_param2: float = 0.85
    """param2 of ``HOUGH_GRADIENT_ALT``: the circle "perfectness", 0-1."""
    blur_ksize: int = 5
    """Side of the Gaussian blur applied to the grey image first (odd; 1 for none)."""
    circle_fraction: float = 0.82
    """Radius of the circle searched for over the robot radius: the white top's rim, the
    inner edge of the dark bumper ring, which lies on the plate plane seen from any angle
    (``SceneParams.body_fraction``; the outer silhouette includes the robot's side)."""
    radius_tolerance: float = 0.1
    """The radius band is the predicted radius times 1 -/+ this."""
    min_radius_px: int = 4
    """No circle smaller than this is searched for."""
    hough_min_dist_factor: float = 0.5
    """``minDist`` handed to HoughCircles over the smallest predicted radius: small, so that a
    wrong candidate near a target (an arc of the robot's side in an oblique view) does not
    hide the right one; the final suppression is ``min_dist_factor``."""
    min_dist_factor: float = 2.0
    """Minimum distance between kept centres over the smallest predicted radius, applied
    strongest first after the checks (targets cannot overlap, so their centres are at least
    two robot radii apart; the thesis hands 2 x the minimum radius to HoughCircles)."""
    work_radius_px: float = 16.0
    """The image is shrunk by a power of two (up to ``max_downscale``) while the smallest
    searched radius stays at least this many px: Hough's cost grows with the radius."""
    max_downscale: int = 4
    plate_check: bool = True
    """Keep only circles whose centre shows a saturated colour (the top plate)."""
    plate_sample_fraction: float = 0.2
    """Half side of the sampled centre patch over the circle's radius."""
    plate_min_saturation: float = 70.0
    """Minimum HSV-style saturation, (max - min) / max x 255, of the patch's mean colour."""
    border_margin: float = 0.2
    """Circles whose centre is closer to the image border than this times their radius are
    dropped (mostly a robot whose centre is outside the image)."""
    cut_sigma_m: float = 0.05
    """Position standard deviation given to a robot cut by the image border (centre closer
    than its outer radius, 1 / circle_fraction circle radii, to the border), m: its centre
    is biased by the missing arc."""
    centre_sigma_px: float = 1.0
    """Standard deviation of a detected centre, px (sets the measurement noise)."""
    max_candidates: int = 64
    """At most this many Hough circles are checked, strongest first."""

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(
                f"DetectorParams.method must be one of {list(_METHODS)}, got {self.method!r}"
            )
        if self.blur_ksize < 1 or self.blur_ksize % 2 == 0:
            raise ValueError(
                f"DetectorParams.blur_ksize must be odd and >= 1, got {self.blur_ksize}"
            )
        if not 0.0 <= self.radius_tolerance < 1.0:
            raise ValueError("DetectorParams.radius_tolerance must be in [0, 1)")
        for name in (
            "dp",
            "canny_high",
            "accumulator",
            "min_dist_factor",
            "hough_min_dist_factor",
            "centre_sigma_px",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"DetectorParams.{name} must be finite and > 0, got {v}")


@dataclass(frozen=True)
class Detections:
    """Targets found in one frame; M rows.

    ``pixels`` (M, 2) px, ``radius_px`` (M,), ``world`` (M, 2) m world (on the plate
    plane), ``depth`` (M,) m along the optical axis, ``sigma`` (M,) m: the standard deviation
    of each world position, ``cut`` (M,) bool: the robot is cut by the image border. ``band``
    is the searched (min, max) radius, px.
    """

    pixels: np.ndarray
    radius_px: np.ndarray
    world: np.ndarray
    depth: np.ndarray
    sigma: np.ndarray
    cut: np.ndarray
    band: tuple[float, float]

    def __len__(self) -> int:
        return int(self.world.shape[0])

    @classmethod
    def empty(cls, band=(math.nan, math.nan)) -> Detections:
        z = np.zeros(0)
        return cls(np.zeros((0, 2)), z, np.zeros((0, 2)), z, z, np.zeros(0, bool), band)


class CircleDetector:
    """Finds targets in camera images (module docstring).

    Args:
        rules: robot radius and plate height.
        camera: the :class:`Camera` the images come from.
        params: :class:`DetectorParams`.
    """

    def __init__(
        self,
        rules: MissionRules,
        camera: Camera | None = None,
        params: DetectorParams | None = None,
    ) -> None:
        self.rules = rules
        self.camera = camera or Camera()
        if params is not None and not isinstance(params, DetectorParams):
            raise TypeError(f"params must be a DetectorParams, got {type(params).__name__}")
        self.p = params or DetectorParams()

    def radius_band(self, pose: CameraPose) -> tuple[float, float] | None:
        """The (min, max) radius, px, a target can have in this pose's image, or None when
        the plate plane is out of view (camera facing the sky or below the plates)."""
        cam, p, r = self.camera, self.p, self.rules
        zmin, zmax = cam.depth_range_on_plane(pose, r.target_height)
        if not math.isfinite(zmin) or zmin <= cam.near:
            return None
        rc = p.circle_fraction * r.target_radius
        rmax = cam.apparent_radius(rc, zmin) * (1.0 + p.radius_tolerance)
        if math.isfinite(zmax):
            rmin = cam.apparent_radius(rc, zmax) * (1.0 - p.radius_tolerance)
        else:
            rmin = 0.0
        rmin = max(float(p.min_radius_px), rmin)
        rmax = min(rmax, 0.5 * max(cam.width, cam.height))
        if rmax < rmin:
            return None
        return (rmin, rmax)

    def detect(self, image: np.ndarray, pose: CameraPose) -> Detections:
        """The targets in ``image`` (H, W, 3) uint8 RGB taken from ``pose``.

        Raises ``ValueError`` for an image of the wrong shape or type; returns no
        detections when the plate plane is not in view.
        """
        cam, p = self.camera, self.p
        img = np.asarray(image)
        if img.dtype != np.uint8 or img.shape != (cam.height, cam.width, 3):
            raise ValueError(
                f"image must be uint8 of shape {(cam.height, cam.width, 3)}, got "
                f"{img.dtype} {img.shape}"
            )
        band = self.radius_band(pose)
        if band is None:
            return Detections.empty()
        rmin, rmax = band
        grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        k = 1
        while 2 * k <= p.max_downscale and rmin / (2 * k) >= p.work_radius_px:
            k *= 2
        if k > 1:
            grey = cv2.resize(grey, (cam.width // k, cam.height // k), interpolation=cv2.INTER_AREA)
        if p.blur_ksize > 1:
            grey = cv2.GaussianBlur(grey, (p.blur_ksize, p.blur_ksize), 0)
        if p.method == "gradient":
            p1, p2 = p.canny_high, p.accumulator
        else:
            p1, p2 = p.alt_param1, p.alt_param2
        circles = cv2.HoughCircles(
            grey,
            _METHODS[p.method],
            p.dp,
            max(1.0, p.hough_min_dist_factor * rmin / k),
            param1=p1,
            param2=p2,
            minRadius=int(math.floor(rmin / k)),
            maxRadius=int(math.ceil(rmax / k)),
        )
        if circles is None:
            return Detections.empty(band)
        c = circles[0, : p.max_candidates].astype(float)
        if k > 1:
            # centre of shrunk pixel i is at full-resolution k i + (k - 1) / 2
            c[:, :2] = k * c[:, :2] + 0.5 * (k - 1)
            c[:, 2] *= k
        m = p.border_margin * c[:, 2]
        inside = (
            (c[:, 0] >= m - 0.5)
            & (c[:, 0] <= cam.width - 0.5 - m)
            & (c[:, 1] >= m - 0.5)
            & (c[:, 1] <= cam.height - 0.5 - m)
        )
        c = c[inside]
        if p.plate_check and c.shape[0]:
            c = c[self._plate_mask(img, c)]
        c = _suppress(c, p.min_dist_factor * rmin)
        if c.shape[0] == 0:
            return Detections.empty(band)
        world = cam.backproject_to_plane(pose, c[:, :2], self.rules.target_height)
        ok = np.all(np.isfinite(world), axis=1)
        c, world = c[ok], world[ok]
        depth = pose.to_camera(world)[:, 2]
        sigma = p.centre_sigma_px * depth / cam.f
        border = np.minimum.reduce(
            [c[:, 0] + 0.5, cam.width - 0.5 - c[:, 0], c[:, 1] + 0.5, cam.height - 0.5 - c[:, 1]]
        )
        cut = border < c[:, 2] / p.circle_fraction
        sigma = np.where(cut, np.maximum(sigma, p.cut_sigma_m), sigma)
        return Detections(
            c[:, :2].copy(), c[:, 2].copy(), world[:, :2].copy(), depth, sigma, cut, band
        )

    def _plate_mask(self, img: np.ndarray, c: np.ndarray) -> np.ndarray:
        h, w = img.shape[:2]
        keep = np.zeros(c.shape[0], bool)
        for i, (u, v, rad) in enumerate(c):
            k = max(1, int(self.p.plate_sample_fraction * rad))
            ui, vi = int(round(u)), int(round(v))
            if not (0 <= ui < w and 0 <= vi < h):
                continue
            patch = img[max(0, vi - k) : vi + k + 1, max(0, ui - k) : ui + k + 1]
            m = patch.reshape(-1, 3).mean(axis=0)
            hi = float(m.max())
            sat = 0.0 if hi <= 0 else (hi - float(m.min())) / hi * 255.0
            keep[i] = sat >= self.p.plate_min_saturation
        return keep


def _suppress(c: np.ndarray, min_dist: float) -> np.ndarray:
    """Circles (n, 3) in order of strength without any closer than ``min_dist`` px to a
    stronger kept one."""
    keep: list[int] = []
    for i in range(c.shape[0]):
        if all((c[i, 0] - c[j, 0]) ** 2 + (c[i, 1] - c[j, 1]) ** 2 >= min_dist**2 for j in keep):
            keep.append(i)
    return c[keep]
