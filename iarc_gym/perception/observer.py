"""The perception pipeline of one UAV: camera, detector, tracker; it returns tracks.

Thesis chapter 5: the UAV sees the arena only through its downward camera; detections go
into a memory block of tracks that keeps targets out of view for a while. A
:class:`PerceptionObserver` renders the camera image of a scene (a camera pose, targets,
obstacles and poles, in the scene's frame), optionally degrades it, detects targets and
updates its tracker; each :class:`Frame` carries the tracks. It builds no observation:
the envs' perception view (:mod:`iarc_gym.envs.perception`) says what the camera looks
at and writes the tracks into an observation. The ground truth stays in the world state.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..rules import MissionRules
from .camera import Camera, CameraParams, CameraPose
from .degrade import DegradeParams, Degrader
from .detect import CircleDetector, Detections, DetectorParams
from .scene import SceneParams, SceneRenderer, target_visibility
from .track import MultiTargetTracker, TrackerParams, TrackSet

__all__ = [
    "PerceptionParams",
    "PerceptionObserver",
    "Frame",
    "uav_euler",
    "check_camera_size",
    "camera_space_shape",
    "resize_image",
    "perception_rng",
]

_STREAM = 0x7065_7263
"""Stream id that separates the perception generator from the world's."""


@dataclass(frozen=True)
class PerceptionParams:
    """Every number of the pipeline, by stage."""

    camera: CameraParams = field(default_factory=CameraParams)
    scene: SceneParams = field(default_factory=SceneParams)
    detector: DetectorParams = field(default_factory=DetectorParams)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    degrade: DegradeParams = field(default_factory=DegradeParams)
    region_margin: float = 0.5
    """Tracks farther than the half size plus this from the centre are dropped, m."""
    age_scale_s: float = 10.0
    """``target_age`` is the time since the track was last seen over this, clipped to 1, s."""
    sigma_scale_m: float = 1.0
    """``target_sigma`` is the track's position standard deviation over this, clipped to 1, m."""
    heading_min_speed: float = 0.1
    """Below this estimated speed the heading field is 0 (unknown), m/s."""


def perception_rng(rng_key: int, stream: int = 0) -> np.random.Generator:
    """The generator of a world's degradation noise, from its ``rng_key`` (drawn from the
    env's seeded generator at reset) and a stream number (the UAV), so perception never
    draws from the world's own stream."""
    return np.random.default_rng([int(rng_key) & 0xFFFF_FFFF_FFFF_FFFF, _STREAM, int(stream)])


def uav_euler(uav_model, extra) -> tuple[float, float, float]:
    """(phi, theta, psi) rad of a UAV from its model state row ``extra`` (E,): the X8's
    Euler angles (:class:`~iarc_gym.vehicle.X8State`); level with yaw 0 for a model without
    attitude (the kinematic one)."""
    from ..vehicle.x8 import X8Model, X8State

    if isinstance(uav_model, X8Model):
        return (float(extra[X8State.PHI]), float(extra[X8State.THETA]), float(extra[X8State.PSI]))
    return (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Frame:
    """One frame of the pipeline: ``image`` (H, W, 3) uint8 RGB (as detected, degraded when
    degradations are on), ``pose``, ``detections``, ``tracks`` (after this frame's update)."""

    image: np.ndarray
    pose: CameraPose
    detections: Detections
    tracks: TrackSet


class PerceptionObserver:
    """Camera, detector and tracker of one UAV (module docstring).

    Args:
        rules: the mission's geometry.
        params: :class:`PerceptionParams`.
        degradations: {name: severity} (see :mod:`iarc_gym.perception.degrade`).
    """

    def __init__(
        self,
        rules: MissionRules,
        params: PerceptionParams | None = None,
        degradations=None,
    ) -> None:
        if params is not None and not isinstance(params, PerceptionParams):
            raise TypeError(f"perception must be a PerceptionParams, got {type(params).__name__}")
        p = params or PerceptionParams()
        tp = p.tracker
        if tp.region_half is None or tp.max_tracks != rules.n_targets:
            tp = dataclasses.replace(
                tp,
                max_tracks=rules.n_targets,
                region_half=tp.region_half or rules.half_size + p.region_margin,
            )
        self.p = dataclasses.replace(p, tracker=tp)
        self.rules = rules
        self.camera = Camera(p.camera)
        self.renderer = SceneRenderer(rules, self.camera, p.scene)
        self.detector = CircleDetector(rules, self.camera, p.detector)
        self.tracker = MultiTargetTracker(tp)
        self.degrader = Degrader(degradations, p.degrade)
        self.rng = np.random.default_rng(0)
        self._buf = np.empty((self.camera.height, self.camera.width, 3), np.uint8)
        self.last: Frame | None = None

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Forget every track; ``rng`` becomes the generator of the degradation noise."""
        self.tracker.reset()
        if rng is not None:
            self.rng = rng
        self.last = None

    # ------------------------------------------------------------------ images
    def image(
        self,
        pose: CameraPose,
        target_pos,
        target_dir,
        target_in_play,
        *,
        obstacle_pos,
        pole_height,
        uav_vel=(0.0, 0.0, 0.0),
        obstacle_radius=None,
        pole_radius=None,
    ) -> np.ndarray:
        """The camera image (H, W, 3) uint8 RGB, degraded if degradations are on (a new
        array when degraded, else an internal buffer overwritten by the next call).
        ``obstacle_radius`` and ``pole_radius`` (M,) m: per-obstacle radii, None for the
        rules' and the scene's (see :meth:`SceneRenderer.render`)."""
        img = self.renderer.render(
            pose,
            target_pos,
            target_dir,
            target_in_play,
            obstacle_pos=obstacle_pos,
            pole_height=pole_height,
            out=self._buf,
            obstacle_radius=obstacle_radius,
            pole_radius=pole_radius,
        )
        if self.degrader:
            img = self.degrader.apply(img, self.rng, self.image_velocity(pose, uav_vel))
        return img

    def image_velocity(self, pose: CameraPose, uav_vel) -> tuple[float, float]:
        """Image motion at the image centre, px/s, from the UAV's world velocity (m/s):
        the floor point there moves by -f v_cam / depth (rotation rates ignored)."""
        v = np.asarray(uav_vel, float).reshape(-1)[:3]
        if not np.all(np.isfinite(v)):
            return (0.0, 0.0)
        cam = self.camera
        c = cam.backproject_to_plane(pose, np.array([cam.cx, cam.cy]), 0.0)
        if not np.all(np.isfinite(c)):
            return (0.0, 0.0)
        depth = float(pose.to_camera(c)[2])
        vc = pose.R_cam_world @ v
        return (-cam.f * vc[0] / depth, -cam.f * vc[1] / depth)

    # ------------------------------------------------------------------ pipeline
    def step(
        self,
        pose: CameraPose,
        target_pos,
        target_dir,
        target_in_play,
        *,
        obstacle_pos,
        pole_height,
        dt: float,
        uav_vel=(0.0, 0.0, 0.0),
        obstacle_radius=None,
        pole_radius=None,
    ) -> Frame:
        """Render, detect and track one frame taken ``dt`` s after the previous one (the
        arguments as in :meth:`image`)."""
        img = self.image(
            pose,
            target_pos,
            target_dir,
            target_in_play,
            obstacle_pos=obstacle_pos,
            pole_height=pole_height,
            uav_vel=uav_vel,
            obstacle_radius=obstacle_radius,
            pole_radius=pole_radius,
        )
        det = self.detector.detect(img, pose)
        self.track(det, pose, dt)
        self.last = Frame(img, pose, det, self.tracker.tracks())
        return self.last

    def track(self, det: Detections, pose: CameraPose, dt: float) -> None:
        """Predict the tracks by ``dt`` s and update them with ``det``; a track predicted
        wholly inside the image that is not detected counts a miss in view."""
        tr = self.tracker
        tr.predict(dt)
        in_view = self.predicted_in_view(pose)
        tr.update(det.world, det.sigma, in_view)

    def predicted_in_view(self, pose: CameraPose) -> np.ndarray:
        """(S,) bool: tracks whose predicted top rim lies wholly inside the image."""
        tr = self.tracker
        full, _ = target_visibility(self.camera, pose, tr.x[:, :2], tr.alive, rules=self.rules)
        return full


def check_camera_size(camera_size, params: PerceptionParams | None = None) -> tuple[int, int]:
    """``camera_size`` None (the camera's own) or (w, h) ints in [8, camera's size] -> (w, h)."""
    cp = (params or PerceptionParams()).camera
    if camera_size is None:
        return (cp.width, cp.height)
    try:
        w, h = camera_size
    except (TypeError, ValueError):
        raise TypeError(
            f"camera_size must be None or (width, height), got {camera_size!r}"
        ) from None
    for v in (w, h):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"camera_size must hold ints, got {camera_size!r}")
    if not (8 <= w <= cp.width and 8 <= h <= cp.height):
        raise ValueError(
            f"camera_size must be within [8, {cp.width}] x [8, {cp.height}] px, got {camera_size!r}"
        )
    return (int(w), int(h))


def camera_space_shape(camera_size: tuple[int, int]) -> tuple[int, int, int]:
    """(H, W, 3) of the image observation for ``camera_size`` (w, h)."""
    return (camera_size[1], camera_size[0], 3)


def resize_image(img: np.ndarray, camera_size: tuple[int, int]) -> np.ndarray:
    """``img`` at ``camera_size`` (w, h), area-averaged (a copy)."""
    if (img.shape[1], img.shape[0]) == tuple(camera_size):
        return img.copy()
    return cv2.resize(img, tuple(camera_size), interpolation=cv2.INTER_AREA)
