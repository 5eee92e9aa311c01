"""The perception pipeline of one UAV (camera, detector, tracker) and the observations it gives.

Thesis chapter 5: the UAV sees the arena only through its downward camera; detections go
into a memory block of tracks that keeps targets out of view for a while. A
:class:`PerceptionObserver` renders the camera image from the world state, optionally
degrades it, detects targets and updates its tracker; :func:`fill_perception_targets`
writes the tracks into the target fields of an observation (in the agent's own frame),
and :func:`perception_layout` appends the per-target ``target_seen``, ``target_age`` and
``target_sigma`` fields to any layout with Mission7a-v0's target fields
(:func:`fill_intercept_targets` fills Intercept-v0's one target). Nothing here depends on
one env: Mission7a-v0, its vector env, mission7b_v0 and Intercept-v0 use it, and so can
any env with a :class:`~iarc_gym.sim.WorldState`.

The ground truth stays in the world state; only the observation changes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..envs.obs import ObsField, ObsLayout, mission7a_layout
from ..rules import MissionRules
from .camera import Camera, CameraParams, CameraPose
from .degrade import DegradeParams, Degrader
from .detect import CircleDetector, Detections, DetectorParams
from .render import SceneParams, SceneRenderer, target_visibility
from .track import MultiTargetTracker, TrackerParams, TrackSet

__all__ = [
    "OBS_MODES",
    "PerceptionParams",
    "PerceptionObserver",
    "Frame",
    "PERCEPTION_FIELDS",
    "perception_layout",
    "mission7a_perception_layout",
    "fill_perception_targets",
    "fill_intercept_targets",
    "uav_euler",
    "check_camera_size",
    "camera_space_shape",
    "resize_image",
    "perception_rng",
]

OBS_MODES = ("truth", "perception", "camera")
"""``obs_mode`` values: the ground truth (default), targets from the tracker, the image."""

PERCEPTION_FIELDS = ("target_seen", "target_age", "target_sigma")
"""The fields :func:`perception_layout` appends, one value per target slot."""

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
    def image(self, pose: CameraPose, target_pos, target_dir, target_in_play, obstacle_pos,
              pole_height, uav_vel=(0.0, 0.0, 0.0), obstacle_radius=None,
              pole_radius=None) -> np.ndarray:  # fmt: skip
        """The camera image (H, W, 3) uint8 RGB, degraded if degradations are on (a new
        array when degraded, else an internal buffer overwritten by the next call).
        ``obstacle_radius`` and ``pole_radius`` (M,) m: per-obstacle radii, None for the
        rules' and the scene's (see :meth:`SceneRenderer.render`)."""
        img = self.renderer.render(pose, target_pos, target_dir, target_in_play, obstacle_pos,
                                   pole_height, out=self._buf, obstacle_radius=obstacle_radius,
                                   pole_radius=pole_radius)  # fmt: skip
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

    def pose_from_state(self, state, b: int, k: int, uav_model) -> CameraPose:
        """The camera pose of UAV ``k`` in world ``b`` of a batched WorldState."""
        return self.camera.pose(state.uav_pos[b, k], uav_euler(uav_model, state.uav_extra[b, k]))

    def image_from_state(self, state, b: int, k: int, uav_model) -> np.ndarray:
        """UAV ``k``'s camera image of world ``b`` (see :meth:`image`)."""
        pose = self.pose_from_state(state, b, k, uav_model)
        return self.image(
            pose,
            state.target_pos[b],
            state.target_dir[b],
            state.target_in_play[b],
            state.obstacle_pos[b],
            state.pole_height[b],
            state.uav_vel[b, k],
        )

    # ------------------------------------------------------------------ pipeline
    def step(self, pose: CameraPose, target_pos, target_dir, target_in_play, obstacle_pos,
             pole_height, dt: float, uav_vel=(0.0, 0.0, 0.0), obstacle_radius=None,
             pole_radius=None) -> Frame:  # fmt: skip
        """Render, detect and track one frame taken ``dt`` s after the previous one (the
        arguments as in :meth:`image`)."""
        img = self.image(pose, target_pos, target_dir, target_in_play, obstacle_pos, pole_height,
                         uav_vel, obstacle_radius, pole_radius)  # fmt: skip
        det = self.detector.detect(img, pose)
        self.track(det, pose, dt)
        self.last = Frame(img, pose, det, self.tracker.tracks())
        return self.last

    def step_from_state(self, state, b: int, k: int, uav_model, dt: float) -> Frame:
        """:meth:`step` for UAV ``k`` of world ``b`` of a batched WorldState."""
        pose = self.pose_from_state(state, b, k, uav_model)
        return self.step(pose, state.target_pos[b], state.target_dir[b], state.target_in_play[b],
                         state.obstacle_pos[b], state.pole_height[b], dt,
                         state.uav_vel[b, k])  # fmt: skip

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
        full, _ = target_visibility(self.camera, pose, tr.x[:, :2], tr.alive, self.rules)
        return full


# ---------------------------------------------------------------------- observations
def perception_layout(base: ObsLayout, n_targets: int) -> ObsLayout:
    """``base`` followed by the :data:`PERCEPTION_FIELDS`, (n_targets,) each in [0, 1]."""
    return ObsLayout(
        list(base.fields)
        + [
            ObsField("target_seen", (n_targets,), 0.0, 1.0, "1 if detected in this frame"),
            ObsField(
                "target_age",
                (n_targets,),
                0.0,
                1.0,
                "time since last seen over age_scale_s (1 for an empty slot)",
            ),
            ObsField(
                "target_sigma",
                (n_targets,),
                0.0,
                1.0,
                "position standard deviation over sigma_scale_m (1 for an empty slot)",
            ),
        ]  # fmt: skip
    )


def mission7a_perception_layout(n_targets: int = 10, n_obstacles: int = 4) -> ObsLayout:
    """Mission7a-v0's layout with ``obs_mode="perception"``: its 115 fields, the target
    ones filled from the tracker, then ``target_seen``, ``target_age``, ``target_sigma``."""
    return perception_layout(mission7a_layout(n_targets, n_obstacles), n_targets)


def fill_perception_targets(
    obs: np.ndarray,
    layout: ObsLayout,
    tracks: TrackSet,
    rules: MissionRules,
    params: PerceptionParams,
    side: int = 0,
) -> None:
    """Overwrite the target fields of one flat observation ``obs`` (layout.size,) with the
    confirmed tracks, in side's goal-oriented frame (turned by pi for side 1), in place.

    Slot j is the tracker's slot j (a track keeps its slot while it lives). Per slot:
    ``target_pos`` the estimate over the half size, ``target_heading`` the unit direction
    of the estimated velocity (0 below ``heading_min_speed``), ``target_in_play`` 1,
    ``target_mode`` and ``target_reverse_in`` 0 (a camera does not see them),
    ``target_seen``, ``target_age`` and ``target_sigma`` as in :func:`perception_layout`.
    Empty slots are 0, with age and sigma 1.
    """
    n = rules.n_targets
    sg = -1.0 if side == 1 else 1.0
    ok = tracks.confirmed[:n]
    pos = np.where(ok[:, None], sg * tracks.pos[:n] / rules.half_size, 0.0)
    if obs.ndim != 1 or obs.shape[0] != layout.size or not obs.flags.c_contiguous:
        raise ValueError(f"obs must be a contiguous ({layout.size},) array, got {obs.shape}")
    # slices of a contiguous 1-D array are views: writing them fills obs
    view = {name: layout.slice(obs, name) for name in layout.names}
    b = layout.fields[layout.names.index("target_pos")].high
    view["target_pos"][:] = np.clip(pos, -b, b)
    speed = np.hypot(tracks.vel[:n, 0], tracks.vel[:n, 1])
    moving = ok & (speed >= params.heading_min_speed)
    head = sg * tracks.vel[:n] / np.where(speed > 0, speed, 1.0)[:, None]
    view["target_heading"][:] = np.where(moving[:, None], head, 0.0)
    view["target_in_play"][:] = ok
    view["target_mode"][:] = 0.0
    view["target_reverse_in"][:] = 0.0
    view["target_seen"][:] = ok & tracks.seen[:n]
    age = np.minimum(tracks.unseen_s[:n] / params.age_scale_s, 1.0)
    view["target_age"][:] = np.where(ok, age, 1.0)
    sig = np.minimum(tracks.pos_sigma[:n] / params.sigma_scale_m, 1.0)
    view["target_sigma"][:] = np.where(ok, sig, 1.0)


def fill_intercept_targets(
    obs: np.ndarray,
    layout: ObsLayout,
    tracks: TrackSet,
    params: PerceptionParams,
    pos_scale: float,
    vel_scale: float,
    bound: float,
    offset=(0.0, 0.0),
    plate_height: float = 0.0,
) -> None:
    """Overwrite the one-target fields of an Intercept-v0 observation ``obs`` (layout.size,)
    with tracker slot 0, in place (the Intercept form of :func:`fill_perception_targets`).

    With a confirmed track: ``target_pos`` (x, y, ``plate_height``) over ``pos_scale`` m,
    x, y the estimate plus ``offset`` (m, the renderer's frame origin in the world);
    ``target_vel`` (vx, vy, 0) over ``vel_scale`` m/s, the estimated velocity; both
    clipped to [-bound, bound]; ``target_seen``, ``target_age``, ``target_sigma`` as in
    :func:`perception_layout`. Without one: position and velocity 0, seen 0, age and
    sigma 1.
    """
    if obs.ndim != 1 or obs.shape[0] != layout.size or not obs.flags.c_contiguous:
        raise ValueError(f"obs must be a contiguous ({layout.size},) array, got {obs.shape}")
    view = {name: layout.slice(obs, name) for name in layout.names}
    pos, vel = view["target_pos"], view["target_vel"]
    if not bool(tracks.confirmed[0]):
        pos[:] = 0.0
        vel[:] = 0.0
        view["target_seen"][:] = 0.0
        view["target_age"][:] = 1.0
        view["target_sigma"][:] = 1.0
        return
    pos[0] = tracks.pos[0, 0] + offset[0]
    pos[1] = tracks.pos[0, 1] + offset[1]
    pos[2] = plate_height
    pos /= pos_scale
    vel[:2] = tracks.vel[0]
    vel[2] = 0.0
    vel /= vel_scale
    np.clip(pos, -bound, bound, out=pos)
    np.clip(vel, -bound, bound, out=vel)
    view["target_seen"][:] = float(tracks.seen[0])
    view["target_age"][:] = min(float(tracks.unseen_s[0]) / params.age_scale_s, 1.0)
    view["target_sigma"][:] = min(float(tracks.pos_sigma[0]) / params.sigma_scale_m, 1.0)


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
        raise ValueError(f"camera_size must be within [8, {cp.width}] x [8, {cp.height}] px, got "
                         f"{camera_size!r}")  # fmt: skip
    return (int(w), int(h))


def camera_space_shape(camera_size: tuple[int, int]) -> tuple[int, int, int]:
    """(H, W, 3) of the image observation for ``camera_size`` (w, h)."""
    return (camera_size[1], camera_size[0], 3)


def resize_image(img: np.ndarray, camera_size: tuple[int, int]) -> np.ndarray:
    """``img`` at ``camera_size`` (w, h), area-averaged (a copy)."""
    if (img.shape[1], img.shape[0]) == tuple(camera_size):
        return img.copy()
    return cv2.resize(img, tuple(camera_size), interpolation=cv2.INTER_AREA)
