"""The perception view: one agent's camera, detector and tracker in each world of a task.

``obs_mode="perception"`` (thesis chapter 5) replaces the target fields of the truth
observation by what the UAV's downward camera sees: :mod:`iarc_gym.perception` renders,
detects and tracks (and returns tracks); the task's :class:`~iarc_gym.envs.task.SceneAdapter`
says what the camera looks at and writes the tracks into the observation. The view is
written once for every task with a scene; :func:`perception_layout` appends the
per-slot ``target_seen``, ``target_age`` and ``target_sigma`` fields to its layout.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from ..layout import ObsField, ObsLayout

__all__ = ["PerceptionView", "PERCEPTION_FIELDS", "perception_layout"]

PERCEPTION_FIELDS = ("target_seen", "target_age", "target_sigma")
"""The fields :func:`perception_layout` appends, one value per target slot."""


def perception_layout(base: ObsLayout, n_slots: int) -> ObsLayout:
    """``base`` followed by the :data:`PERCEPTION_FIELDS`, (n_slots,) each in [0, 1]."""
    return base.extend(
        [
            ObsField("target_seen", (n_slots,), 0.0, 1.0, "1 if detected in this frame"),
            ObsField(
                "target_age",
                (n_slots,),
                0.0,
                1.0,
                "time since last seen over age_scale_s (1 for an empty slot)",
            ),
            ObsField(
                "target_sigma",
                (n_slots,),
                0.0,
                1.0,
                "position standard deviation over sigma_scale_m (1 for an empty slot)",
            ),
        ]
    )


class PerceptionView:
    """Agent ``agent``'s perception in each of the task's B worlds (module docstring).

    Args:
        task: a :class:`~iarc_gym.envs.task.Task` whose ``scene`` is not None.
        mode: ``"perception"`` (tracks into the observation) or ``"camera"`` (the image).
        camera_size: (w, h) px of the camera observation, None for the camera's own.
        params: a :class:`~iarc_gym.perception.PerceptionParams` or None.
        degradations: {name: severity 0-5} (see :mod:`iarc_gym.perception.degrade`).
        agent: the UAV whose camera this is.
    """

    def __init__(
        self, task, mode: str, *, camera_size=None, params=None, degradations=None, agent: int = 0
    ) -> None:
        from ..perception import observer as po

        scene = getattr(task, "scene", None)
        if scene is None:
            raise ValueError(f"{type(task).__name__} has no camera scene; obs_mode must be 'truth'")
        if params is not None and not isinstance(params, po.PerceptionParams):
            raise TypeError(f"perception must be a PerceptionParams, got {type(params).__name__}")
        self.po = po
        self.scene = scene
        self.mode = mode
        self.agent = int(agent)
        pp = scene.perception_params(params or po.PerceptionParams())
        self.observers = [
            po.PerceptionObserver(scene.rules, pp, degradations) for _ in range(task.n_worlds)
        ]
        self.params = self.observers[0].p
        self.camera_size = po.check_camera_size(camera_size, self.params)
        self.layout = perception_layout(task.layout, scene.n_slots)
        self.base_size = task.layout.size

    def space(self) -> spaces.Box:
        """The image observation space (``camera`` mode): uint8 (H, W, 3) RGB."""
        return spaces.Box(0, 255, self.po.camera_space_shape(self.camera_size), np.uint8)

    def reset(self, mask: np.ndarray) -> None:
        """Forget the tracks of the worlds in ``mask`` and key their noise generators from
        the worlds' new random keys (perception never draws from a world's generator)."""
        for i in np.flatnonzero(mask):
            rng = self.po.perception_rng(self.scene.rng_key(int(i)), self.agent)
            self.observers[i].reset(rng)

    def _frame_args(self, i: int):
        c = self.scene.camera_inputs(i, self.agent)
        pose = self.observers[i].camera.pose(c["uav_pos"], c["euler"])
        args = (c["target_pos"], c["target_dir"], c["target_in_play"])
        kw = dict(
            obstacle_pos=c["obstacle_pos"],
            pole_height=c["pole_height"],
            obstacle_radius=c.get("obstacle_radius"),
            pole_radius=c.get("pole_radius"),
        )
        return pose, args, c["uav_vel"], kw

    def fill(self, i: int, base_obs: np.ndarray, dt: float, out: np.ndarray) -> np.ndarray:
        """World i's perception observation into ``out`` (layout.size,): ``base_obs`` (the
        truth observation) with its target fields replaced by one tracker frame taken
        ``dt`` s after the last."""
        out[: self.base_size] = base_obs
        out[self.base_size :] = 0.0
        pose, args, vel, kw = self._frame_args(i)
        frame = self.observers[i].step(pose, *args, dt=dt, uav_vel=vel, **kw)
        self.scene.fill_tracks(out, self.layout, frame.tracks, params=self.params, agent=self.agent)
        return out

    def image(self, i: int) -> np.ndarray:
        """World i's camera image at ``camera_size``, uint8 (H, W, 3) RGB (a new array)."""
        pose, args, vel, kw = self._frame_args(i)
        img = self.observers[i].image(pose, *args, uav_vel=vel, **kw)
        return self.po.resize_image(img, self.camera_size)
