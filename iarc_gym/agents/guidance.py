"""Scripted policies from the guidance laws of :mod:`iarc_gym.guidance` (thesis ch. 3).

Each policy maps an observation of Intercept-v0 or Mission7a-v0, single (size,) or
batched (..., size), to that env's action (..., 3) in [-1, 1]: it decodes the
observation with the env's :class:`~iarc_gym.envs.obs.ObsLayout` and scales, computes the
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


def _core(env):
    u = getattr(env, "unwrapped", env)
    return getattr(u, "venv", u)


class GuidancePolicy:
    """The guidance law ``law`` (one of :data:`POLICY_LAWS`) as a policy for ``env``
    (module docstring). ``params`` overrides the gains (:class:`GuidanceParams`; for
    Mission7a-v0 a :class:`Mission7aGuidanceParams`)."""

    def __init__(self, env, law: str = "pfpn", params=None) -> None:
        if law not in LAWS:
            raise ValueError(f"unknown guidance law {law!r}; valid laws: {', '.join(LAWS)}")
        from ..envs.core import Mission7Batch
        from ..envs.intercept import InterceptBatch

        self.law = law
        core = _core(env)
        batch = getattr(core, "batch", None)
        if not isinstance(batch, (InterceptBatch, Mission7Batch)):
            raise TypeError(
                f"guidance policies drive Intercept-v0 and Mission7a-v0; got {type(core).__name__}"
            )
        self.layout = core.layout
        self.uav = batch.uav
        if isinstance(batch, InterceptBatch):
            self.kind = "intercept"
            p = params or GuidanceParams()
            if not isinstance(p, GuidanceParams):
                raise TypeError(f"params must be GuidanceParams, got {type(p).__name__}")
            self.gp = p
            self.iparams = batch.params
        elif isinstance(batch, Mission7Batch):
            self.kind = "mission7a"
            p = params or Mission7aGuidanceParams()
            if not isinstance(p, Mission7aGuidanceParams):
                raise TypeError(f"params must be Mission7aGuidanceParams, got {type(p).__name__}")
            self.mp = p
            self.gp = p.guidance
            self.rules = batch.rules

    def _to_action(self, vel: np.ndarray) -> np.ndarray:
        a = np.empty(vel.shape, np.float32)
        a[..., :2] = vel[..., :2] / self.uav.max_speed_xy
        a[..., 2] = vel[..., 2] / self.uav.max_speed_z
        return np.clip(a, -1.0, 1.0)

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if obs.shape[-1] != self.layout.size:
            raise ValueError(f"observation has size {obs.shape[-1]}; expected {self.layout.size}")
        lead = obs.shape[:-1]
        flat = obs.reshape(-1, obs.shape[-1]).astype(np.float64)
        if self.kind == "intercept":
            vel = self._intercept(flat)
        else:
            vel = self._mission7a(flat)
        return self._to_action(vel).reshape(lead + (3,))

    def _intercept(self, obs):
        lay, ip = self.layout, self.iparams
        ps, vs = ip.pos_scale, ip.vel_scale
        r = lay.slice(obs, "uav_pos") * ps
        r_dot = lay.slice(obs, "uav_vel") * vs
        t = lay.slice(obs, "target_pos") * ps
        t_dot = lay.slice(obs, "target_vel") * vs
        o = r[:, None, :2] + lay.slice(obs, "obstacle_rel") * ps
        radii = lay.slice(obs, "obstacle_radius") * ps + self.uav.body_radius
        mask = lay.slice(obs, "obstacle_valid") > 0.5
        return reference_velocity(self.law, r, r_dot, t, t_dot, o, radii, mask, self.gp)

    def _mission7a(self, obs):
        lay, ru, gp = self.layout, self.rules, self.gp
        h = ru.half_size
        n = obs.shape[0]
        r = lay.slice(obs, "uav_pos") * np.array([h, h, ru.ceiling])
        r_dot = lay.slice(obs, "uav_vel") * np.array(
            [self.uav.max_speed_xy, self.uav.max_speed_xy, self.uav.max_speed_z]
        )
        tp = lay.slice(obs, "target_pos") * h
        head = lay.slice(obs, "target_heading")
        play = lay.slice(obs, "target_in_play") > 0.5
        mode = np.argmax(lay.slice(obs, "target_mode"), axis=-1)
        cand = play & (head[..., 1] < np.cos(self.mp.good_heading))
        dist = np.linalg.norm(tp - r[:, None, :2], axis=-1)
        j = np.argmin(np.where(cand, dist, np.inf), axis=1)
        idx = np.arange(n)
        have = cand[idx, j]
        t = np.zeros((n, 3))
        t[:, :2] = np.where(have[:, None], tp[idx, j], 0.0)
        t[:, 2] = ru.target_height
        moving = have & (mode[idx, j] <= 1)
        t_dot = np.zeros((n, 3))
        t_dot[:, :2] = np.where(moving[:, None], ru.target_speed * head[idx, j], 0.0)
        aim = t.copy()
        far = np.linalg.norm(r - t, axis=-1) >= gp.t_rho
        aim[:, 2] += np.where(far | ~moving, gp.t_alt, 0.0)
        o = lay.slice(obs, "obstacle_pos") * h
        radii = np.full(o.shape[:-1], ru.obstacle_radius + self.uav.body_radius)
        return reference_velocity(self.law, r, r_dot, aim, t_dot, o, radii, None, gp, aim=True)
