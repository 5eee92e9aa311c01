"""Guidance laws as pure, batched functions of positions and velocities (thesis ch. 3).

``fields``: attractive and repulsive potential fields; ``navigation``: pursuit, parallel
navigation, true and augmented proportional navigation, the intercept bound; ``pfpn``:
the combined law, its rivals by name (:func:`reference_velocity`) and their gains
(:class:`GuidanceParams`); ``safety``: the velocity-obstacle and braking-barrier filter of
``pfpn_safe``, a law beyond the thesis (docs/guidance.md).
"""

from __future__ import annotations

from .fields import (
    artificial_potential,
    attractive_field,
    attractive_field_velocity,
    attractive_potential,
    correlation_scale,
    repulsive_field,
    repulsive_potential,
)
from .navigation import (
    augmented_proportional_navigation,
    intercept_time_bound,
    line_of_sight,
    normal_velocity,
    parallel_navigation,
    parallel_navigation_feasible,
    pursuit,
    true_proportional_navigation,
)
from .pfpn import (
    LAWS,
    GuidanceParams,
    artificial_target,
    attractive_speed,
    clip_speed,
    pfpn,
    reference_velocity,
    u_art,
)
from .safety import SafetyParams, braking_barrier, safety_filter, velocity_obstacle

__all__ = [
    "LAWS",
    "GuidanceParams",
    "SafetyParams",
    "artificial_potential",
    "artificial_target",
    "attractive_field",
    "attractive_field_velocity",
    "attractive_potential",
    "attractive_speed",
    "augmented_proportional_navigation",
    "braking_barrier",
    "clip_speed",
    "correlation_scale",
    "intercept_time_bound",
    "line_of_sight",
    "normal_velocity",
    "parallel_navigation",
    "parallel_navigation_feasible",
    "pfpn",
    "pursuit",
    "reference_velocity",
    "repulsive_field",
    "repulsive_potential",
    "safety_filter",
    "true_proportional_navigation",
    "u_art",
    "velocity_obstacle",
]
