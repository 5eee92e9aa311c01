"""Perception of thesis chapter 5: a camera on the UAV, Hough-circle detection, tracking.

- :mod:`~iarc_gym.perception.camera`: the pinhole camera and its pose on the UAV.
- :mod:`~iarc_gym.perception.render`: the camera's view of a world, drawn with OpenCV.
- :mod:`~iarc_gym.perception.degrade`: blur, noise, exposure and compression levels.
- :mod:`~iarc_gym.perception.detect`: Hough circles in an altitude-derived radius band.
- :mod:`~iarc_gym.perception.track`: the memory block of Kalman-filtered tracks.
- :mod:`~iarc_gym.perception.observer`: the pipeline of one UAV and its observations
  (``obs_mode="perception"`` and ``"camera"`` of the envs).
"""

from __future__ import annotations

from .camera import Camera, CameraParams, CameraPose, euler_to_matrix
from .degrade import DEGRADATIONS, DegradeParams, Degrader
from .detect import CircleDetector, Detections, DetectorParams
from .observer import (
    OBS_MODES,
    Frame,
    PerceptionObserver,
    PerceptionParams,
    fill_perception_targets,
    mission7a_perception_layout,
    perception_layout,
)
from .render import SceneParams, SceneRenderer, target_visibility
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
    "OBS_MODES",
    "Frame",
    "PerceptionObserver",
    "PerceptionParams",
    "fill_perception_targets",
    "mission7a_perception_layout",
    "perception_layout",
    "SceneParams",
    "SceneRenderer",
    "target_visibility",
    "MultiTargetTracker",
    "TrackerParams",
    "TrackSet",
]
