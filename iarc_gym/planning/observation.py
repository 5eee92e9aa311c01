"""What a policy may know of an env: its public observation layout, rules and vehicle.

A policy reads the observation only, through ``env.unwrapped.layout`` (and the
:class:`~iarc_gym.layout.ObsLayout`'s scales, which turn fields into SI units), and the
env's public ``rules`` / ``params`` and ``uav_model`` (the top speeds that scale its
action); never a batch inside an env, never ``world_state()``. :class:`EnvView` collects
those, so one policy flies the single env, the vector env and the SB3 adapter alike.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "EnvView",
    "VelocityPolicy",
    "velocity_to_action",
    "select_target",
    "MISSION7",
    "INTERCEPT",
]

MISSION7 = "mission7"
INTERCEPT = "intercept"


def velocity_to_action(vel: np.ndarray, uav_model) -> np.ndarray:
    """World-frame velocity (..., 3) m/s to a velocity action in [-1, 1] (float32): over
    the model's top horizontal speed and climb rate."""
    a = np.empty(vel.shape, np.float32)
    a[..., :2] = vel[..., :2] / uav_model.max_speed_xy
    a[..., 2] = vel[..., 2] / uav_model.max_speed_z
    return np.clip(a, -1.0, 1.0)


class VelocityPolicy:
    """A policy whose ``command(obs (n, size)) -> (n, 3)`` velocities (m/s) become
    actions: ``policy(obs)`` takes one observation or a batch (``self.view`` an
    :class:`EnvView`)."""

    view: EnvView

    def __call__(self, obs):
        obs = self.view.check(obs)
        single = obs.ndim == 1
        o = obs.reshape(-1, obs.shape[-1])
        act = self.view.to_action(self.command(o))
        return act[0] if single else act

    def command(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class EnvView:
    """The public face of ``env`` that policies read (module docstring).

    Attributes:
        layout: the observation layout.
        kind: :data:`MISSION7` (Mission7a-v0, or either side of Mission 7b, whose
            observation starts with Mission7a-v0's) or :data:`INTERCEPT`.
        rules: the env's :class:`~iarc_gym.rules.MissionRules` (Mission 7) or None.
        uav_model: the vehicle model (top speeds, body radius).
    """

    def __init__(self, env) -> None:
        u = getattr(env, "unwrapped", env)
        layout = getattr(u, "layout", None)
        uav = getattr(u, "uav_model", None)
        if layout is None or uav is None:
            raise TypeError(
                "scripted policies drive Intercept-v0 and Mission7a-v0 (and either side of "
                f"mission7b_v0); {type(u).__name__} has no layout and uav_model"
            )
        self.layout, self.uav_model = layout, uav
        self.rules = getattr(u, "rules", None)
        if "target_in_play" in layout and self.rules is not None:
            self.kind = MISSION7
        elif "obstacle_rel" in layout:
            self.kind = INTERCEPT
        else:
            raise TypeError(
                "scripted policies drive Intercept-v0 and Mission7a-v0 (and either side of "
                f"mission7b_v0); {type(u).__name__} has another observation"
            )

    def value(self, obs: np.ndarray, name: str) -> np.ndarray:
        """Field ``name`` of ``obs`` in SI units."""
        return self.layout.value(obs, name)

    def intercept_obstacles(self, obs: np.ndarray):
        """The obstacles of Intercept-v0 observations (n, size) as the guidance laws take
        them: centres (n, K, 2) m in the world frame, radii (n, K) m grown by the UAV's
        body radius (a distance of 0 is a contact) and the validity mask (n, K)."""
        r = self.value(obs, "uav_pos")
        centres = r[:, None, :2] + self.value(obs, "obstacle_rel")
        radii = self.value(obs, "obstacle_radius") + self.uav_model.body_radius
        return centres, radii, self.layout.slice(obs, "obstacle_valid") > 0.5

    def to_action(self, vel: np.ndarray) -> np.ndarray:
        """World-frame velocity (..., 3) m/s to an action in [-1, 1] (float32)."""
        return velocity_to_action(vel, self.uav_model)

    def check(self, obs) -> np.ndarray:
        """``obs`` as float32 (..., size); ``ValueError`` for another size."""
        obs = np.asarray(obs, np.float32)
        if obs.shape[-1:] != (self.layout.size,):
            raise ValueError(
                f"observation has shape {obs.shape}; expected size {self.layout.size} "
                "on the last axis"
            )
        return obs


def select_target(view: EnvView, obs: np.ndarray, uav_xy: np.ndarray, good_heading: float):
    """The Mission 7 target to work on in each of the (n, size) observations: the nearest
    one in play not already heading within ``good_heading`` rad of the green line (+y).

    Returns (index (n,), have (n,) bool, position (n, 2) m, heading unit vector (n, 2),
    mode (n,) :class:`~iarc_gym.sim.TargetMode`); with no candidate ``have`` is False.
    """
    pos = view.value(obs, "target_pos")
    head = view.layout.slice(obs, "target_heading").astype(np.float64)
    play = view.layout.slice(obs, "target_in_play") > 0.5
    mode = np.argmax(view.layout.slice(obs, "target_mode"), axis=-1)
    cand = play & (head[..., 1] < np.cos(good_heading))
    dist = np.where(cand, np.linalg.norm(pos - uav_xy[:, None], axis=-1), np.inf)
    j = np.argmin(dist, axis=1)
    idx = np.arange(obs.shape[0])
    return j, cand[idx, j], pos[idx, j], head[idx, j], mode[idx, j]
