"""Guidance laws as pure, batched functions of positions and velocities (thesis ch. 3).

``fields``: attractive and repulsive potential fields; ``navigation``: pursuit, parallel
navigation, true and augmented proportional navigation, the intercept bound; ``pfpn``:
the combined law, its rivals by name (:func:`reference_velocity`) and their gains
(:class:`GuidanceParams`).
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

__all__ = [
    "LAWS",
    "GuidanceParams",
    "artificial_potential",
    "artificial_target",
    "attractive_field",
    "attractive_field_velocity",
    "attractive_potential",
    "attractive_speed",
    "augmented_proportional_navigation",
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
    "true_proportional_navigation",
    "u_art",
]
