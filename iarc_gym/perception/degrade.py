"""Image degradations with severity levels 0 (none) to 5, in the style of ImageNet-C.

The analogue video link of the thesis' X8 (chapter 5: a 1/3" CCD sent over a telemetry
radio to a ground computer) blurs, adds noise, misjudges exposure and, digitised,
compresses. Each degradation is a pure function of an RGB uint8 image, a severity and,
for noise, a ``numpy`` generator the caller owns (same seed, same image):

- ``motion_blur``: a line kernel along the image motion during the exposure (the image
  velocity times the exposure time of the level, plus a vibration length of the level);
- ``defocus``: a Gaussian blur;
- ``noise``: additive Gaussian sensor noise per channel;
- ``exposure``: a gain of some stops and a gamma, through a look-up table (over-exposure
  clips the highlights; a negative ``exposure_sign`` darkens instead);
- ``compression``: a JPEG round trip at a falling quality.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["DEGRADATIONS", "DegradeParams", "Degrader", "check_degradations", "motion_kernel"]

DEGRADATIONS = ("motion_blur", "defocus", "noise", "exposure", "compression")
"""The degradation names, in the order :class:`Degrader` applies them."""

MAX_SEVERITY = 5


@dataclass(frozen=True)
class DegradeParams:
    """The levels of each degradation, index = severity (0 = off)."""

    exposure_s: tuple[float, ...] = (0.0, 0.004, 0.008, 0.016, 0.033, 0.05)
    """Exposure time over which the image motion smears, s."""
    shake_px: tuple[float, ...] = (0.0, 2.0, 4.0, 7.0, 11.0, 16.0)
    """Blur length added by airframe vibration, px, along the motion (x when still)."""
    defocus_sigma_px: tuple[float, ...] = (0.0, 1.0, 1.8, 2.8, 4.0, 6.0)
    """Standard deviation of the defocus blur, px."""
    noise_sigma: tuple[float, ...] = (0.0, 4.0, 8.0, 14.0, 22.0, 32.0)
    """Standard deviation of the sensor noise, grey levels of 255."""
    exposure_stops: tuple[float, ...] = (0.0, 0.4, 0.8, 1.2, 1.7, 2.3)
    """Gain of the exposure error, stops (factor 2^stops)."""
    exposure_gamma: tuple[float, ...] = (1.0, 0.95, 0.9, 0.85, 0.8, 0.75)
    """Gamma applied after the gain."""
    exposure_sign: int = 1
    """+1: over-exposure; -1: under-exposure (the gain is inverted)."""
    jpeg_quality: tuple[int, ...] = (100, 60, 35, 20, 10, 5)
    """JPEG quality, 0-100."""

    def __post_init__(self) -> None:
        for name in (
            "exposure_s",
            "shake_px",
            "defocus_sigma_px",
            "noise_sigma",
            "exposure_stops",
            "exposure_gamma",
            "jpeg_quality",
        ):
            if len(getattr(self, name)) != MAX_SEVERITY + 1:
                raise ValueError(f"DegradeParams.{name} needs {MAX_SEVERITY + 1} levels")
        if self.exposure_sign not in (1, -1):
            raise ValueError("DegradeParams.exposure_sign must be +1 or -1")


def check_degradations(spec) -> dict[str, int]:
    """``None`` or a mapping {name: severity 0-5} checked into a dict of the non-zero ones.

    Raises ``TypeError`` for a non-mapping or a non-integer severity, ``ValueError`` for an
    unknown name or a severity out of range.
    """
    if spec is None:
        return {}
    if not isinstance(spec, Mapping):
        raise TypeError(
            f"degradations must be a mapping of name to severity, got {type(spec).__name__}"
        )
    out = {}
    for name, sev in spec.items():
        if name not in DEGRADATIONS:
            raise ValueError(f"unknown degradation {name!r}; valid: {', '.join(DEGRADATIONS)}")
        if isinstance(sev, bool) or not isinstance(sev, (int, np.integer)):
            raise TypeError(f"severity of {name!r} must be an int, got {type(sev).__name__}")
        if not 0 <= sev <= MAX_SEVERITY:
            raise ValueError(f"severity of {name!r} must be in [0, {MAX_SEVERITY}], got {sev}")
        if sev:
            out[name] = int(sev)
    return out


def motion_kernel(length_px: float, angle_rad: float) -> np.ndarray:
    """A normalised line kernel of ``length_px`` px along ``angle_rad`` (image x toward y)."""
    n = max(1, int(math.ceil(length_px)))
    size = n if n % 2 == 1 else n + 1
    k = np.zeros((size, size), np.float32)
    c = 0.5 * (size - 1)
    dx, dy = math.cos(angle_rad), math.sin(angle_rad)
    steps = max(2, 4 * size)
    for t in np.linspace(-0.5 * length_px, 0.5 * length_px, steps):
        x, y = c + t * dx, c + t * dy
        xi, yi = int(round(x)), int(round(y))
        if 0 <= xi < size and 0 <= yi < size:
            k[yi, xi] += 1.0
    return k / k.sum()


class Degrader:
    """Applies a set of degradations ({name: severity}) to camera images."""

    def __init__(self, degradations=None, params: DegradeParams | None = None) -> None:
        self.levels = check_degradations(degradations)
        self.p = params or DegradeParams()
        self._luts: dict[int, np.ndarray] = {}

    def __bool__(self) -> bool:
        return bool(self.levels)

    def apply(
        self,
        image: np.ndarray,
        rng: np.random.Generator | None = None,
        image_velocity_px_s=(0.0, 0.0),
    ) -> np.ndarray:
        """The degraded copy of ``image`` (H, W, 3) uint8 RGB.

        Args:
            image: the clean image.
            rng: the generator noise is drawn from (needed when ``noise`` is on).
            image_velocity_px_s: (2,) image motion, px/s, that sets the motion blur.
        """
        img = np.asarray(image)
        if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f"image must be uint8 (H, W, 3), got {img.dtype} {img.shape}")
        out = img
        for name in DEGRADATIONS:
            sev = self.levels.get(name, 0)
            if not sev:
                continue
            if name == "motion_blur":
                out = self.motion_blur(out, sev, image_velocity_px_s)
            elif name == "defocus":
                out = self.defocus(out, sev)
            elif name == "noise":
                if rng is None:
                    raise ValueError("the noise degradation needs a numpy Generator (rng=)")
                out = self.noise(out, sev, rng)
            elif name == "exposure":
                out = self.exposure(out, sev)
            else:
                out = self.compression(out, sev)
        return out if out is not img else img.copy()

    def motion_blur(self, img, severity: int, image_velocity_px_s=(0.0, 0.0)) -> np.ndarray:
        vx, vy = (float(v) for v in image_velocity_px_s)
        if not (math.isfinite(vx) and math.isfinite(vy)):
            vx = vy = 0.0
        speed = math.hypot(vx, vy)
        angle = math.atan2(vy, vx) if speed > 0 else 0.0
        length = speed * self.p.exposure_s[severity] + self.p.shake_px[severity]
        if length < 1.0:
            return img
        return cv2.filter2D(img, -1, motion_kernel(length, angle), borderType=cv2.BORDER_REFLECT)

    def defocus(self, img, severity: int) -> np.ndarray:
        s = self.p.defocus_sigma_px[severity]
        return cv2.GaussianBlur(img, (0, 0), s)

    def noise(self, img, severity: int, rng: np.random.Generator) -> np.ndarray:
        s = self.p.noise_sigma[severity]
        n = rng.standard_normal(img.shape, dtype=np.float32) * np.float32(s)
        return np.clip(img.astype(np.float32) + n, 0, 255).astype(np.uint8)

    def exposure(self, img, severity: int) -> np.ndarray:
        lut = self._luts.get(severity)
        if lut is None:
            gain = 2.0 ** (self.p.exposure_sign * self.p.exposure_stops[severity])
            x = np.arange(256) / 255.0
            y = np.clip(x * gain, 0.0, 1.0) ** self.p.exposure_gamma[severity]
            lut = np.round(255.0 * y).astype(np.uint8)
            self._luts[severity] = lut
        return cv2.LUT(img, lut)

    def compression(self, img, severity: int) -> np.ndarray:
        q = int(self.p.jpeg_quality[severity])
        ok, buf = cv2.imencode(".jpg", img[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, q])
        if not ok:  # pragma: no cover - OpenCV always encodes a uint8 image
            raise RuntimeError("JPEG encoding failed")
        return np.ascontiguousarray(cv2.imdecode(buf, cv2.IMREAD_COLOR)[:, :, ::-1])
