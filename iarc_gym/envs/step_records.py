"""The numbers the fused step of Mission 7 reads (:mod:`iarc_gym.envs.kernels`), built
once per task: the task's record (:func:`task_params`: the reward scale, the shaping
weights, the observation's scales), the vehicle's (:func:`vehicle_params`) and the
columns of the info buffer. :mod:`iarc_gym.envs.kernels` re-exports these names.
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle.kinematic import KinematicUAV
from ..vehicle.x8 import X8Model, X8Params

__all__ = [
    "VEHICLE_OTHER",
    "VEHICLE_KINEMATIC",
    "VEHICLE_X8",
    "INFO_FLOAT",
    "INFO_INT",
    "task_params",
    "vehicle_params",
]


VEHICLE_OTHER, VEHICLE_KINEMATIC, VEHICLE_X8 = -1, 0, 1
"""Which vehicle model the fused step runs: another model moves the UAVs itself first."""

INFO_FLOAT = ("score", "time", "reward_score", "reward_shaping")
"""The float columns of the info buffer (K, B, 4) float64, in order."""
INFO_INT = ("herded", "lost", "faults", "touches", "blocks", "is_success")
"""The integer columns of the info buffer (K, B, 6) int64, in order (is_success 0/1)."""

_TASK_FIELDS = (
    "score_scale",
    "shaping",
    "potential",
    "w_fault",
    "w_forfeit",
    "w_progress",
    "w_proximity",
    "w_touch",
    "gamma",
    "forfeit_points",
    "half_size",
    "arena_size",
    "obs_half",
    "obs_ceiling",
    "obs_vmax_xy",
    "obs_vmax_z",
    "obs_reverse_period",
    "obs_time_limit",
    "obs_bound",
    "success_herded",
    "max_faults",
)


def task_params(
    rules, *, weights: dict, gamma: float, score_scale: float, obs_scales: tuple
) -> np.ndarray:
    """The task's numbers as a one-element numpy record for the kernels: the reward
    ``score_scale`` (reward per point), the shaping weights (0 for a term not in use) and
    ``gamma``, the forfeit per target in play (-points_other x score_scale), the rules'
    sizes the potentials divide by (docs/rewards.md), and ``obs_scales``, the scales and
    bound of the observation (:func:`~iarc_gym.envs.obs.mission_scales` of its layout)."""
    half, ceiling, vmax_xy, vmax_z, reverse_period, time_limit, bound = obs_scales
    w = {
        k: float(weights.get(k, 0.0))
        for k in ("fault", "forfeit", "progress", "proximity", "touch")
    }
    values = dict(
        score_scale=score_scale,
        shaping=1.0 if weights else 0.0,
        potential=1.0 if (w["progress"] or w["proximity"]) else 0.0,
        w_fault=w["fault"],
        w_forfeit=w["forfeit"],
        w_progress=w["progress"],
        w_proximity=w["proximity"],
        w_touch=w["touch"],
        gamma=gamma,
        forfeit_points=-rules.points_other * score_scale,
        half_size=rules.half_size,
        arena_size=rules.arena_size,
        obs_half=half,
        obs_ceiling=ceiling,
        obs_vmax_xy=vmax_xy,
        obs_vmax_z=vmax_z,
        obs_reverse_period=reverse_period,
        obs_time_limit=time_limit,
        obs_bound=bound,
        success_herded=rules.success_herded,
        max_faults=rules.max_faults,
    )
    rec = np.zeros(1, np.dtype([(k, np.float64) for k in _TASK_FIELDS]))
    for k in _TASK_FIELDS:
        rec[0][k] = float(values[k])
    return rec


_X8_DEFAULT_RECORD: np.ndarray | None = None


def vehicle_params(uav_model, dt: float) -> tuple[tuple, np.ndarray]:
    """(veh, x8_record) for the fused step: veh = (kind, kinematic decay exp(-dt / tau),
    its velocity change bounds per step (m/s), X8 substeps, substep s, motor-lag factor)
    (:mod:`iarc_gym.vehicle.kinematic`, :mod:`iarc_gym.vehicle.x8`); a model of another
    type is ``VEHICLE_OTHER`` (it moves the UAVs before the kernel)."""
    global _X8_DEFAULT_RECORD
    if _X8_DEFAULT_RECORD is None:  # the record type the kernel is compiled for
        _X8_DEFAULT_RECORD = X8Params().record()
    if type(uav_model) is KinematicUAV:
        p = uav_model.params
        veh = (
            VEHICLE_KINEMATIC,
            math.exp(-dt / p.tau),
            p.max_accel_xy * dt,
            p.max_accel_z * dt,
            1,
            0.0,
            0.0,
        )
        return veh, _X8_DEFAULT_RECORD
    if type(uav_model) is X8Model:
        n, h, decay = uav_model.substeps(dt)
        return (VEHICLE_X8, 0.0, 0.0, 0.0, n, h, decay), uav_model._rec
    return (VEHICLE_OTHER, 0.0, 0.0, 0.0, 1, 0.0, 0.0), _X8_DEFAULT_RECORD
