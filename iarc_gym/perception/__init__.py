"""Perception of thesis chapter 5: a camera on the UAV, Hough-circle detection, tracking.

- :mod:`~iarc_gym.perception.camera`: the pinhole camera and its pose on the UAV.
- :mod:`~iarc_gym.perception.scene`: the camera's view of a scene, drawn with OpenCV.
- :mod:`~iarc_gym.perception.degrade`: blur, noise, exposure and compression levels.
- :mod:`~iarc_gym.perception.detect`: Hough circles in an altitude-derived radius band.
- :mod:`~iarc_gym.perception.track`: the memory block of Kalman-filtered tracks.
- :mod:`~iarc_gym.perception.observer`: the pipeline of one UAV; it returns tracks (the
  envs' ``obs_mode="perception"`` and ``"camera"`` build observations from them).
"""

from __future__ import annotations

from .camera import Camera, CameraParams, CameraPose, euler_to_matrix
from .degrade import DEGRADATIONS, DegradeParams, Degrader
from .detect import CircleDetector, Detections, DetectorParams
from .observer import (
    Frame,
    PerceptionObserver,
    PerceptionParams,
    check_camera_size,
    perception_rng,
    resize_image,
    uav_euler,
)
from .scene import SceneParams, SceneRenderer, target_visibility
from .track import MultiTargetTracker, TrackerParams, TrackSet

__all__ = [
    "Camera",
    "CameraParams",
    "CameraPose",
    "euler_to_matrix",
    "DEGRADATIONS",
    "DegradeParams",
    "Degrader",
    "CircleDetector",
    "Detections",
    "DetectorParams",
    "Frame",
    "PerceptionObserver",
    "PerceptionParams",
    "check_camera_size",
    "perception_rng",
    "resize_image",
    "uav_euler",
    "SceneParams",
    "SceneRenderer",
    "target_visibility",
    "MultiTargetTracker",
    "TrackerParams",
    "TrackSet",
]
