"""A safety shield on a learned velocity policy: the policy's command, passed through the
obstacle term of ``pfpn_safe`` before it reaches the vehicle.

A policy card's ``shield`` entry (``"safety"``, :mod:`iarc_gym.agents.learned`) makes a
learned Intercept-v0 policy act as

    to_action(safety_filter(command(obs)))

where ``command`` is the network's action as a world-frame velocity (m/s: the action's
horizontal part times the vehicle's top horizontal speed, its vertical part times the top
climb rate) and ``safety_filter`` is :func:`iarc_gym.guidance.safety.safety_filter` (a
velocity-obstacle turn that keeps the command's speed, then a braking barrier on the
closing speeds; docs/guidance.md, "pfpn_safe") over the obstacles of the observation,
their radii grown by the UAV's body radius, as ``pfpn_safe`` reads them. A command that
heads into no obstacle within its stopping distance, and closes on none faster than it can
brake, passes unchanged; the shield adds no speed. This is shielding in the sense of safe
reinforcement learning: the network chooses, the filter only vetoes what would collide.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..guidance.safety import SafetyParams, safety_filter
from ..planning.observation import INTERCEPT, EnvView

__all__ = ["SHIELDS", "SafetyShield", "check_shield"]

SHIELDS = ("safety",)
"""The shields a card may name."""


def check_shield(value: Any) -> str | None:
    """A card's ``shield`` entry: None (no shield) or one of :data:`SHIELDS`; ``TypeError``
    or ``ValueError`` naming the entry otherwise."""
    if value is None:
        return None
    if not isinstance(value, str):
        raise TypeError(f"shield must be a shield's name, got {type(value).__name__}")
    if value not in SHIELDS:
        raise ValueError(f"unknown shield {value!r}; valid shields: {', '.join(SHIELDS)}")
    return value


class SafetyShield:
    """The safety filter of ``pfpn_safe`` on the actions of a policy for Intercept-v0
    (module docstring).

    Args:
        env: the Intercept-v0 env (single, vector or SB3 adapter) whose observations and
            actions it filters.
        params: the filter's settings (:class:`~iarc_gym.guidance.safety.SafetyParams`;
            default those of ``pfpn_safe``).

    ``shield(obs, action)`` takes one observation (size,) and action (3,) or batches
    (n, size) and (n, 3) and returns the filtered action(s), float32 in [-1, 1].
    """

    def __init__(self, env, params: SafetyParams | None = None) -> None:
        self.view = view = EnvView(env)
        if view.kind != INTERCEPT:
            raise ValueError(
                "the safety shield reads Intercept-v0's obstacles (obstacle_rel, "
                "obstacle_radius, obstacle_valid); this env's observation has none"
            )
        p = SafetyParams() if params is None else params
        if not isinstance(p, SafetyParams):
            raise TypeError(f"params must be SafetyParams, got {type(p).__name__}")
        self.params = p

    def __call__(self, obs, action) -> np.ndarray:
        obs = self.view.check(obs)
        a = np.asarray(action, np.float64)
        if a.shape[-1:] != (3,) or a.shape[:-1] != obs.shape[:-1]:
            raise ValueError(
                f"action has shape {a.shape}; expected {obs.shape[:-1] + (3,)} for "
                f"observations of shape {obs.shape}"
            )
        if not np.isfinite(a).all():
            raise ValueError("action contains NaN or inf; the shield passes none on")
        lead = a.shape[:-1]
        flat = obs.reshape(-1, obs.shape[-1]).astype(np.float64)
        uav, v = self.view.uav_model, a.reshape(-1, 3).copy()
        v[:, :2] *= uav.max_speed_xy
        v[:, 2] *= uav.max_speed_z
        o, radii, mask = self.view.intercept_obstacles(flat)
        r, r_dot = self.view.value(flat, "uav_pos"), self.view.value(flat, "uav_vel")
        v = safety_filter(v, r, r_dot, o, radii=radii, mask=mask, params=self.params)
        return self.view.to_action(v).reshape(lead + (3,))
