"""Scripted policies from the guidance laws of :mod:`iarc_gym.guidance` (thesis ch. 3).

Each policy maps an observation of Intercept-v0 or Mission7a-v0, single (size,) or
batched (..., size), to that env's action (..., 3) in [-1, 1]: it reads the
observation through the env's public layout and scales
(:class:`~iarc_gym.planning.observation.EnvView`), computes the
law's reference velocity (m/s, world frame) and divides it by the UAV's top speeds.

- Intercept-v0: the target is the env's target; obstacles are the K nearest of the
  observation, their radii grown by the UAV's body radius (so the repulsive distance is
  the gap between the two surfaces).
- Mission7a-v0: the chosen target is the nearest one in play not already heading within
  ``good_heading`` of the green line (+y); its velocity is the target speed along its
  heading (0 while it spins). The UAV flies to the raised artificial target (eq. 3.33)
  and descends onto the top plate within ``t_rho``; while the target spins (after a touch
  or a reversal) it stays raised. With no candidate it holds over the arena centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..guidance import LAWS, GuidanceParams, reference_velocity
from ..planning.observation import INTERCEPT, EnvView, select_target

__all__ = ["GuidancePolicy", "Mission7aGuidanceParams", "POLICY_LAWS"]

POLICY_LAWS = LAWS
"""The laws available as policies (registered under the same names)."""


@dataclass(frozen=True)
class Mission7aGuidanceParams:
    """Mission7a-v0 settings of :class:`GuidancePolicy` (m, rad).

    Attributes:
        good_heading: a target heading within this of +y needs no help, rad.
        guidance: gains for the 20 m arena (a 1 m cruise height above the plate, a
            1.2 m switch radius, a 2.5 m/s top speed, a 2 m repulsion radius).
    """

    good_heading: float = np.pi / 4
    guidance: GuidanceParams = GuidanceParams(
        k_att=1.5, k_rep=3.0, rho=2.0, speed_max=2.5, t_alt=1.0, t_rho=1.2
    )


class GuidancePolicy:
    """The guidance law ``law`` (one of :data:`POLICY_LAWS`) as a policy for ``env``
    (module docstring). ``params`` overrides the gains (:class:`GuidanceParams`; for
    Mission7a-v0 a :class:`Mission7aGuidanceParams`)."""

    def __init__(self, env, law: str = "pfpn", params=None) -> None:
        if law not in LAWS:
            raise ValueError(f"unknown guidance law {law!r}; valid laws: {', '.join(LAWS)}")
        self.law = law
        self.view = view = EnvView(env)
        self.layout, self.uav = view.layout, view.uav_model
        if view.kind == INTERCEPT:
            p = params or GuidanceParams()
            if not isinstance(p, GuidanceParams):
                raise TypeError(f"params must be GuidanceParams, got {type(p).__name__}")
            self.gp = p
        else:
            p = params or Mission7aGuidanceParams()
            if not isinstance(p, Mission7aGuidanceParams):
                raise TypeError(f"params must be Mission7aGuidanceParams, got {type(p).__name__}")
            self.mp = p
            self.gp = p.guidance
            self.rules = view.rules

    def __call__(self, obs) -> np.ndarray:
        obs = self.view.check(obs)
        lead = obs.shape[:-1]
        flat = obs.reshape(-1, obs.shape[-1]).astype(np.float64)
        vel = self._intercept(flat) if self.view.kind == INTERCEPT else self._mission7a(flat)
        return self.view.to_action(vel).reshape(lead + (3,))

    def _intercept(self, obs):
        v = self.view.value
        r = v(obs, "uav_pos")
        o, radii, mask = self.view.intercept_obstacles(obs)
        return reference_velocity(
            r,
            v(obs, "uav_vel"),
            v(obs, "target_pos"),
            v(obs, "target_vel"),
            obstacles=o,
            radii=radii,
            mask=mask,
            params=self.gp,
            law=self.law,
        )

    def _mission7a(self, obs):
        ru, gp, n = self.rules, self.gp, obs.shape[0]
        r = self.view.value(obs, "uav_pos")
        r_dot = self.view.value(obs, "uav_vel")
        _, have, tp, head, mode = select_target(self.view, obs, r[:, :2], self.mp.good_heading)
        t = np.zeros((n, 3))
        t[:, :2] = np.where(have[:, None], tp, 0.0)
        t[:, 2] = ru.target_height
        moving = have & (mode <= 1)
        t_dot = np.zeros((n, 3))
        t_dot[:, :2] = np.where(moving[:, None], ru.target_speed * head, 0.0)
        aim = t.copy()
        far = np.linalg.norm(r - t, axis=-1) >= gp.t_rho
        aim[:, 2] += np.where(far | ~moving, gp.t_alt, 0.0)
        o = self.view.value(obs, "obstacle_pos")
        radii = np.full(o.shape[:-1], ru.obstacle_radius + self.uav.body_radius)
        return reference_velocity(
            r,
            r_dot,
            aim,
            t_dot,
            obstacles=o,
            radii=radii,
            mask=None,
            params=gp,
            aim=True,
            law=self.law,
        )
