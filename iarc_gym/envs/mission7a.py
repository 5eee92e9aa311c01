"""``iarc_gym/Mission7a-v0``: one UAV herds ten ground robots across the green line."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..rules import MissionRules
from ..vehicle import UAVModel
from .core import Mission7Batch, check_unknown_kwargs

__all__ = ["Mission7aEnv", "world_state_dict", "OBS_MODES", "PerceptionView"]

OBS_FORMATS = ("flat", "dict")
OBS_MODES = ("truth", "perception", "camera")
"""``obs_mode``: ground-truth targets, targets from the camera's tracker, or the image."""


def check_obs_mode(obs_mode: str, obs_format: str, camera_size, perception, degradations) -> None:
    """Raise ``ValueError`` for an unknown ``obs_mode``, a dict camera observation, or
    perception options given with ``obs_mode="truth"``."""
    if obs_mode not in OBS_MODES:
        raise ValueError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
    if obs_mode == "camera" and obs_format != "flat":
        raise ValueError('obs_mode="camera" gives an image; use obs_format="flat"')
    if obs_mode == "truth" and (
        camera_size is not None or perception is not None or degradations is not None
    ):
        raise ValueError(
            'camera_size, perception and degradations need obs_mode="perception" or "camera"'
        )


class PerceptionView:
    """The perception side of an env's observation for B worlds, one UAV each (all the
    perception work of ``obs_mode != "truth"``; see :mod:`iarc_gym.perception`)."""

    def __init__(
        self,
        batch: Mission7Batch,
        obs_mode: str,
        camera_size,
        perception,
        degradations,
        uav_index: int = 0,
        side: int = 0,
        base_layout=None,
    ) -> None:
        from ..perception import observer as po

        self.po = po
        self.batch = batch
        self.mode = obs_mode
        self.k = uav_index
        self.side = side
        self.observers = [
            po.PerceptionObserver(batch.rules, perception, degradations)
            for _ in range(batch.n_worlds)
        ]
        self.params = self.observers[0].p
        self.camera_size = po.check_camera_size(camera_size, self.params)
        base = base_layout if base_layout is not None else batch.layout
        self.layout = po.perception_layout(base, batch.rules.n_targets)
        self.base_size = base.size

    def space(self) -> spaces.Box:
        """The image observation space (``camera`` mode): uint8 (H, W, 3) RGB."""
        return spaces.Box(0, 255, self.po.camera_space_shape(self.camera_size), np.uint8)

    def reset(self, mask: np.ndarray) -> None:
        """Forget the tracks of the worlds in ``mask`` and re-seed their noise generators
        from their new ``rng_key`` (drawn from the env's seeded generator)."""
        keys = self.batch.state.rng_key
        for i in np.flatnonzero(mask):
            self.observers[i].reset(self.po.perception_rng(int(keys[i]), self.k))

    def fill(self, i: int, base_obs: np.ndarray, dt: float, out: np.ndarray) -> np.ndarray:
        """World i's perception observation (layout.size,) into ``out``: ``base_obs`` (the
        truth observation) with its target fields replaced by one tracker frame ``dt`` s
        after the last."""
        out[: self.base_size] = base_obs
        out[self.base_size :] = 0.0
        frame = self.observers[i].step_from_state(self.batch.state, i, self.k, self.batch.uav, dt)
        self.po.fill_perception_targets(out, self.layout, frame.tracks, self.batch.rules,
                                        self.params, self.side)  # fmt: skip
        return out

    def image(self, i: int) -> np.ndarray:
        """World i's camera image at ``camera_size``, uint8 (H, W, 3) RGB (a new array)."""
        img = self.observers[i].image_from_state(self.batch.state, i, self.k, self.batch.uav)
        return self.po.resize_image(img, self.camera_size)


def world_state_dict(batch: Mission7Batch, b: int = 0, squeeze_uav: bool = True) -> dict[str, Any]:
    """Copies of world ``b``'s state as named numpy arrays (see ``Mission7aEnv.world_state``)."""
    s = batch.state
    d = s.world(b)
    if squeeze_uav and batch.n_uavs == 1:
        for name in ("uav_pos", "uav_vel", "uav_extra"):
            d[name] = d[name][0]
        for name in (
            "uav_floor",
            "uav_ceiling_latch",
            "uav_uav_latch",
            "uav_outside_time",
            "uav_faults",
            "uav_fault_flags",
            "uav_touches",
        ):
            d[name] = d[name][0]
        for name in ("uav_touch_latch", "uav_obstacle_latch"):
            d[name] = d[name][0]
        d["score"] = float(d["score"][0])
        d["herded"] = int(d["herded"][0])
        d["lost"] = int(d["lost"][0])
    d["time"] = float(d["time"])
    d["faults"] = d["uav_faults"]
    return d


class Mission7aEnv(gym.Env):
    """IARC Mission 7a: one UAV herds ten wandering ground robots across the green line.

    ## Description
    A 20 m x 20 m arena (ENU frame, origin at the centre). Ten target robots start on a
    1 m circle facing outward and follow the official firmware: straight at 0.33 m/s, a
    noise turn every 5 s, a 180 deg clockwise reversal every 20 s, a 45 deg clockwise
    spin when the UAV touches their top plate, a reversal when their front bumper hits
    something (another robot, an obstacle robot, the UAV standing on the floor). Four
    obstacle robots with poles circle clockwise on a 5 m circle. Every target that leaves
    through the green line (y = +10) scores +2000, through any other edge -1000; it is
    then out of play. The UAV starts on the floor 1 m inside the red edge (y = -9).
    The rules are :class:`iarc_gym.rules.MissionRules` (``rules=``).

    ## Action Space
    ``Box(-1, 1, (3,), float32)``: a world-frame velocity command. (a0, a1) times the
    vehicle's top horizontal speed (6 m/s for the default kinematic model), shortened to
    that speed when longer; a2 times its top climb rate (2 m/s). Finite values outside
    [-1, 1] are clipped; NaN or inf, or an action that cannot be read as shape (3,),
    raises ``ValueError`` and leaves the world unchanged.

    ## Observation Space
    With ``obs_mode="truth"`` (the default), a finite ``Box`` of 115 float32 values (or a
    ``Dict`` of the same named fields with ``obs_format="dict"``);
    ``env.unwrapped.layout.slice(obs, name)`` reads a field:

    | field | shape | meaning (normalised) |
    | --- | --- | --- |
    | `uav_pos` | (3,) | x, y over 10 m; altitude over the 3 m ceiling |
    | `uav_vel` | (3,) | vx, vy over the top speed; vz over the top climb rate |
    | `target_pos` | (10, 2) | x, y over 10 m (0 when out of play) |
    | `target_heading` | (10, 2) | cos, sin of the heading |
    | `target_in_play` | (10,) | 1 while in the arena |
    | `target_mode` | (10, 4) | one-hot FORWARD, NOISE, REVERSE, TOUCH |
    | `target_reverse_in` | (10,) | time to the next timed reversal over 20 s |
    | `obstacle_pos` | (4, 2) | x, y over 10 m |
    | `time_left` | (1,) | time left over 600 s |

    Positions and velocities are clipped to [-2, 2].

    ``obs_mode="perception"`` (thesis chapter 5): the target fields come from the UAV's
    downward camera through Hough-circle detection and the tracker of
    :mod:`iarc_gym.perception`, one frame per step; slot j is track j, filled only for
    confirmed tracks (estimated position, heading from the estimated velocity, in play 1;
    mode and reversal time 0, which a camera does not see), and 30 values follow:
    `target_seen` (10,), `target_age` (10,) (time unseen over 10 s) and `target_sigma`
    (10,) (position standard deviation over 1 m), 145 in all. The UAV, obstacle and time
    fields stay true. ``obs_mode="camera"``: the image itself, ``Box(0, 255, (H, W, 3),
    uint8)`` RGB at ``camera_size`` (default the camera's 640 x 480). The ground truth
    stays in ``world_state()`` and ``info``.

    ## Rewards
    The change of score this step divided by 1000 (+2 for a target out through the green
    line, -1 for one out through another edge), plus optional shaping
    (``shaping={"progress": w, "proximity": w, "fault": w}`` or ``shaping=True``):
    progress is w times the targets' displacement toward the green line over 10 m,
    proximity -w dt d / 20 m for the UAV's distance d to the nearest target, fault -w
    per new fault. ``info["reward_score"]`` and ``info["reward_shaping"]`` report the
    terms separately.

    ## Starting State
    Deterministic positions (targets on the 1 m circle, obstacles on the 5 m circle, the
    UAV at (0, -9, 0)); the seed sets the pole heights (uniform in the rules' range) and
    the stream of noise turns.

    ## Episode End
    - Termination: a fault (contact with an obstacle or its pole, above the 3 m ceiling,
      outside the arena, up to ``max_faults``), or no target left in play.
    - Truncation: 600 s of simulated time (6000 steps at the default ``dt``), counted by
      the env itself so that it holds for any ``dt``.

    ## Info
    ``score``, ``herded``, ``lost``, ``faults``, ``touches``, ``time`` (s),
    ``reward_score``, ``reward_shaping``, ``is_success`` (at least 4 herded).

    ## Arguments
    | argument | default | meaning |
    | --- | --- | --- |
    | `render_mode` | None | None or "rgb_array" (top-down view) |
    | `rules` | "firmware" | preset name (firmware, create2, thesis, rules_text) or MissionRules |
    | `dt` | 0.1 | env step, s, in (0, 1] |
    | `uav_model` | "kinematic" | name (see `iarc_gym.vehicle.uav_model_names()`) or a UAVModel |
    | `obs_format` | "flat" | "flat" (Box) or "dict" (Dict) |
    | `shaping` | None | None, True, or {term: weight} |
    | `render_size` | 512 | side of the rendered image, px |
    | `obs_mode` | "truth" | "truth", "perception" or "camera" (see Observation Space) |
    | `camera_size` | None | (w, h) of the camera observation, px (downscaled), or None |
    | `perception` | None | an `iarc_gym.perception.PerceptionParams` (camera, detector, tracker) |
    | `degradations` | None | {name: severity 0-5}, see `iarc_gym.perception.degrade` |

    ``env.unwrapped.world_state()`` returns the full state as named numpy arrays.

    ## Version History
    - v0: first release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    _KWARGS = ["render_mode", "rules", "dt", "uav_model", "obs_format", "shaping", "render_size",
               "obs_mode", "camera_size", "perception", "degradations"]  # fmt: skip

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        rules: str | MissionRules | None = None,
        dt: float = 0.1,
        uav_model: str | UAVModel | None = None,
        obs_format: str = "flat",
        shaping: dict[str, float] | bool | None = None,
        render_size: int = 512,
        obs_mode: str = "truth",
        camera_size: tuple[int, int] | None = None,
        perception=None,
        degradations: dict[str, int] | None = None,
        **unknown: Any,
    ) -> None:
        check_unknown_kwargs("Mission7aEnv", unknown, self._KWARGS)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of "
                f"{self.metadata['render_modes']}, got {render_mode!r}"
            )
        if obs_format not in OBS_FORMATS:
            raise ValueError(f"obs_format must be one of {OBS_FORMATS}, got {obs_format!r}")
        check_obs_mode(obs_mode, obs_format, camera_size, perception, degradations)
        self.render_mode = render_mode
        self.obs_format = obs_format
        self.obs_mode = obs_mode
        self.render_size = int(render_size)
        self.batch = Mission7Batch(1, 1, rules=rules, dt=dt, uav_model=uav_model, shaping=shaping)
        self.rules = self.batch.rules
        self.layout = self.batch.layout
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.batch.dt))
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.perception: PerceptionView | None = None
        if obs_mode != "truth":
            self.perception = PerceptionView(self.batch, obs_mode, camera_size, perception,
                                             degradations)  # fmt: skip
            if obs_mode == "perception":
                self.layout = self.perception.layout
                self._pobs = np.zeros(self.layout.size, np.float32)
        if obs_mode == "camera":
            self.observation_space = self.perception.space()
        else:
            self.observation_space = (
                self.layout.box() if obs_format == "flat" else self.layout.dict_space()
            )
        self._obs = np.zeros((1, self.batch.layout.size), np.float32)
        self._started = False
        self._ended = False
        self._active = np.ones(1, np.bool_)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.batch.rngs[0] = self.np_random
        self.batch.reset()
        self._started = True
        self._ended = False
        if self.perception is not None:
            self.perception.reset(self._active)
        return self._observation(0.0), self._info()

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended; call reset()")
        self.batch.set_actions(action, (3,))
        self.batch.step(self._active)
        s = self.batch.state
        self._ended = bool(s.terminated[0] or s.truncated[0])
        reward = float(self.batch.reward_score[0, 0] + self.batch.reward_shaping[0, 0])
        return (
            self._observation(self.batch.dt),
            reward,
            bool(s.terminated[0]),
            bool(s.truncated[0]),
            self._info(),
        )

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from ..render.topdown import render_topdown

        return render_topdown(
            self.world_state(), self.rules, self.batch.uav.body_radius, size=self.render_size
        )

    # ------------------------------------------------------------------ helpers
    def world_state(self) -> dict[str, Any]:
        """The world's full state as a dict of named numpy arrays (copies).

        Keys (SI units, world frame) include ``time`` (s), ``target_pos`` (10, 2) m,
        ``target_heading`` (10,) rad, ``target_in_play`` (10,) bool, ``target_mode``
        (10,) :class:`~iarc_gym.sim.TargetMode`, ``obstacle_pos`` (4, 2) m,
        ``pole_height`` (4,) m, ``uav_pos`` (3,) m, ``uav_vel`` (3,) m/s, ``score``,
        ``herded``, ``lost``, ``faults``, and every other field of
        :class:`~iarc_gym.sim.WorldState` without its batch axis.
        """
        return world_state_dict(self.batch, 0)

    def _observation(self, dt: float):
        if self.obs_mode == "camera":
            return self.perception.image(0)
        self.batch.observe(0, out=self._obs)
        if self.obs_mode == "perception":
            obs = self.perception.fill(0, self._obs[0], dt, self._pobs).copy()
        else:
            obs = self._obs[0].copy()
        if self.obs_format == "dict":
            return {k: v.copy() for k, v in self.layout.unpack(obs).items()}
        return obs

    def _info(self) -> dict[str, Any]:
        return self.batch.info(0, 0)
