"""The Mission 7 task: :class:`Mission7Batch`, B worlds of Mission 7a (or of 7b, with
two UAVs) stepped together, with their reward terms and shaping, and the camera scene
that perception draws (:class:`Mission7Scene`). Its faces are in
:mod:`iarc_gym.envs.mission7a` (``Mission7a-v0``, which re-exports these names) and
:mod:`iarc_gym.multiagent.mission7b_v0`; docs/rewards.md gives the reward terms.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from ..checks import check_dt, check_number
from ..rules import MissionRules, get_rules
from ..sim import World
from ..sim.world import PARALLEL_THRESHOLD
from ..vehicle import UAVModel, make_uav_model
from ..vehicle.base import actions_to_commands
from . import kernels
from .obs import (
    KERNEL_FIELDS,
    OBS_FRAMES,
    fill_mission_obs,
    fill_perception_targets,
    fill_relative_obs,
    mission7a_layout,
    mission_scales,
    relative_args,
    relative_layout,
)
from .task import SeededWorlds, Task

__all__ = [
    "DEFAULT_SHAPING",
    "DEFAULT_TERMS",
    "Mission7Batch",
    "Mission7Scene",
    "SCORE_SCALE",
    "SHAPING_GAMMA",
    "SHAPING_TERMS",
    "resolve_shaping",
    "world_state_dict",
]

SHAPING_TERMS = {
    "fault": "-weight x the number of new faults this step (on by default)",
    "forfeit": "-weight x the targets still in play when a fault ends the run, each "
    "counted as lost through another edge (points_other / 1000; on by default)",
    "progress": "potential-based: gamma x phi(s') - phi(s), phi = weight x the mean over "
    "targets of their position toward the side's green line over the half size (a target "
    "out of play keeps its exit position; phi = 0 once the run terminates)",
    "proximity": "potential-based like progress, phi = -weight x the horizontal distance "
    "from the UAV to the nearest target in play over the arena size",
    "touch": "+weight x the number of top touches the UAV gave this step",
}
"""The reward terms beside the score (``shaping={"name": weight}``; docs/rewards.md)."""

DEFAULT_TERMS = {"fault": 1.0, "forfeit": 1.0}
"""The terms of the default reward (``shaping=None``): a fault is never free, and a run
ended by a fault is never worth more than any way hovering could end it."""

DEFAULT_SHAPING = {"fault": 1.0, "forfeit": 1.0, "progress": 1.0}
"""The weights ``shaping=True`` selects."""

SCORE_SCALE = 1e-3
"""Reward per point of the referee's score (+2 for a target herded, -1 for one lost)."""

SHAPING_GAMMA = 1.0
"""Discount of the potential-based ``progress`` term unless ``shaping_gamma`` is given: 1
makes the term telescope (its sum over a run is phi(end) - phi(start), within 2 x its
weight), so undiscounted returns keep their order; set it to the learner's discount for
the exact policy invariance of potential-based shaping (docs/rewards.md)."""


def resolve_shaping(shaping) -> dict[str, float]:
    """``None`` (:data:`DEFAULT_TERMS`), ``False`` (the referee's score alone: a crash
    then costs nothing), ``True`` (:data:`DEFAULT_SHAPING`) or a mapping of term to
    non-negative weight (``fault`` and ``forfeit`` keep their defaults unless named)."""
    if shaping is None:
        return dict(DEFAULT_TERMS)
    if shaping is False:
        return {}
    if shaping is True:
        return dict(DEFAULT_SHAPING)
    if not isinstance(shaping, Mapping):
        raise TypeError(
            f"shaping must be None, False, True or a mapping of term to weight, got "
            f"{type(shaping).__name__}"
        )
    out = dict(DEFAULT_TERMS)
    for name, w in shaping.items():
        if name not in SHAPING_TERMS:
            raise ValueError(
                f"unknown shaping term {name!r}; valid terms: {', '.join(SHAPING_TERMS)}"
            )
        if isinstance(w, bool) or not isinstance(w, (int, float, np.integer, np.floating)):
            raise TypeError(f"shaping weight for {name!r} must be a number, got {w!r}")
        w = float(w)
        if not math.isfinite(w) or w < 0:
            raise ValueError(f"shaping weight for {name!r} must be finite and >= 0, got {w}")
        out[name] = w
    return {k: v for k, v in out.items() if v > 0}


def world_state_dict(batch: Mission7Batch, b: int = 0) -> dict[str, Any]:
    """Copies of world ``b``'s state as named numpy arrays; with one UAV, its axis is
    dropped (see :meth:`Mission7aEnv.world_state`)."""
    d = batch.state.world(b)
    if batch.n_uavs == 1:
        for name, v in list(d.items()):
            if name.startswith("uav_"):
                d[name] = v[0]
        d["score"] = float(d["score"][0])
        d["herded"] = int(d["herded"][0])
        d["lost"] = int(d["lost"][0])
    d["time"] = float(d["time"])
    d["faults"] = d["uav_faults"]
    return d


class Mission7Scene:
    """The camera scene of Mission 7 (:class:`~iarc_gym.envs.task.SceneAdapter`): the
    arena, targets, obstacles and poles seen from UAV ``agent``, each agent in its own
    goal-oriented frame (side ``agent``)."""

    def __init__(self, batch: Mission7Batch) -> None:
        self.batch = batch
        self.rules = batch.rules
        self.n_slots = batch.rules.n_targets

    def perception_params(self, params):
        return params

    def rng_key(self, index: int) -> int:
        return int(self.batch.state.rng_key[index])

    def camera_inputs(self, i: int, agent: int) -> dict[str, Any]:
        from ..perception import uav_euler

        s = self.batch.state
        return dict(
            uav_pos=s.uav_pos[i, agent],
            euler=uav_euler(self.batch.uav, s.uav_extra[i, agent]),
            uav_vel=s.uav_vel[i, agent],
            target_pos=s.target_pos[i],
            target_dir=s.target_dir[i],
            target_in_play=s.target_in_play[i],
            obstacle_pos=s.obstacle_pos[i],
            pole_height=s.pole_height[i],
        )

    def fill_tracks(self, out, layout, tracks, *, params, agent: int) -> None:
        fill_perception_targets(out, layout, tracks, rules=self.rules, params=params, side=agent)


class Mission7Batch(SeededWorlds, Task):
    """B Mission 7 worlds with K UAVs and the task around them (a
    :class:`~iarc_gym.envs.task.Task`; K = 1 for 7a, 2 for Mission 7b's matches).

    Args:
        n_worlds: B.
        rules: preset name or :class:`~iarc_gym.rules.MissionRules`.
        dt: env step, s, in (0, 1].
        uav_model: name or :class:`~iarc_gym.vehicle.UAVModel`.
        shaping: see :func:`resolve_shaping`.
        shaping_gamma: the discount of the ``progress`` term, in (0, 1].
        obs_frame: ``"goal"`` (:func:`~iarc_gym.envs.obs.mission7a_layout`) or
            ``"relative"`` (:func:`~iarc_gym.envs.obs.relative_layout`; truth only).
        n_uavs: K.
    """

    hidden_kwargs = ("n_uavs",)
    render_modes = ("rgb_array",)
    scene = Mission7Scene  # each task builds its own, None for obs_frame="relative"

    def __init__(
        self,
        n_worlds: int,
        *,
        rules: str | MissionRules | None = None,
        dt: float = 0.1,
        uav_model: str | UAVModel | None = None,
        shaping=None,
        shaping_gamma: float = SHAPING_GAMMA,
        obs_frame: str = "goal",
        n_uavs: int = 1,
    ) -> None:
        if obs_frame not in OBS_FRAMES:
            raise ValueError(f"obs_frame must be one of {OBS_FRAMES}, got {obs_frame!r}")
        self.rules = get_rules(rules)
        self.dt = check_dt(dt)
        self.uav = make_uav_model(uav_model)
        self.shaping = resolve_shaping(shaping)
        self.shaping_gamma = check_number("shaping_gamma", shaping_gamma, 0.0, 1.0, low_open=True)
        self.world = World(
            n_worlds,
            n_uavs,
            self.rules,
            uav_radius=self.uav.body_radius,
            extra_size=self.uav.extra_size,
        )
        self._b, self._k = self.world.n_worlds, self.world.n_uavs
        self.state = self.world.state
        """The :class:`~iarc_gym.sim.WorldState` (the world's arrays, SI units)."""
        self.obs_frame = obs_frame
        if obs_frame == "goal":
            self.layout = mission7a_layout(self.rules, self.uav)
            self._offsets = self.layout.offsets(KERNEL_FIELDS)
            self._scales = mission_scales(self.layout)
        else:
            self.layout = relative_layout(self.rules, self.uav)
            self._relative_args = relative_args(self.layout)
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        # the camera writes its tracks into the goal frame's target fields
        self.scene = Mission7Scene(self) if obs_frame == "goal" else None
        b, k = n_worlds, n_uavs
        self._init_rngs(b)
        self._cmd = np.zeros((b, k, 3))
        self._prev_score = np.zeros((b, max(k, 1)))
        self._prev_faults = np.zeros((b, k), np.int32)
        self._prev_touches = np.zeros((b, k), np.int32)
        self._phi = np.zeros((b, max(k, 1)))
        self.reward_score = np.zeros((b, k))
        self.reward_shaping = np.zeros((b, k))
        # without shaping the reward is the score term itself
        self._reward = np.zeros((b, k)) if self.shaping else self.reward_score
        # the fused step (envs/kernels.py) writes the rewards, the info and the bound
        # observation of every world in the same call as the world's step
        self._info_f = np.zeros((k, b, len(kernels.INFO_FLOAT)))
        self._info_i = np.zeros((k, b, len(kernels.INFO_INT)), np.int64)
        self._tk = (
            self._cmd,
            self._prev_score,
            self._prev_faults,
            self._prev_touches,
            self._phi,
            self.reward_score,
            self.reward_shaping,
            self._reward,
            self._info_f,
            self._info_i,
        )
        self._tp = kernels.task_params(
            self.rules,
            weights=self.shaping,
            gamma=self.shaping_gamma,
            score_scale=SCORE_SCALE,
            obs_scales=mission_scales(self.layout),
        )
        self._veh, self._x8rec = kernels.vehicle_params(self.uav, self.dt)
        self._fused = kernels.fused_step(b >= PARALLEL_THRESHOLD)
        self._obs_k = -1  # no bound observation buffer
        self._obs_out = np.zeros((1, 1), np.float32)
        self._obs_off = np.zeros(len(KERNEL_FIELDS), np.int64)
        self._pack_args()

    def _pack_args(self) -> None:
        """The fused step's arguments but ``active`` (all fixed arrays), in one object."""
        w = self.world
        self._args = kernels.new_step_args(
            self._veh,
            self._x8rec,
            self.dt,
            w.uav_radius,
            w.params,
            w.packed,
            self.state.uav_extra,
            self._tk,
            self._tp,
            self._obs_k,
            self._obs_off,
            self._obs_out,
        )
        self._action_shape = (self._b, 3) if self._k == 1 else (self._b, self._k, 3)
        self._vmax_xy, self._vmax_z = float(self.uav.max_speed_xy), float(self.uav.max_speed_z)
        self._actions_3d = (self._b, self._k, 3)

    def __getstate__(self) -> dict:
        # the compiled step's argument object does not pickle: it is rebuilt from the arrays
        state = dict(self.__dict__)
        del state["_args"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._pack_args()

    @property
    def n_worlds(self) -> int:
        return self._b

    @property
    def n_uavs(self) -> int:
        return self._k

    n_agents = n_uavs

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Reset the worlds in ``mask`` (all when ``None``), drawing from their generators."""
        s = self.state
        if mask is None:
            mask = np.ones(self.n_worlds, np.bool_)
        self.world.reset(mask, rngs=self.rngs)
        self.uav.reset(mask, s.uav_pos, s.uav_vel, s.uav_extra)
        kernels.after_reset(
            np.asarray(mask, np.bool_),
            self.world.packed,
            self._tk,
            self._tp,
            self._obs_k,
            self._obs_off,
            self._obs_out,
        )

    def bind_observation(self, out: np.ndarray) -> bool:
        """Have every later :meth:`step` and :meth:`reset` write UAV 0's observations of
        every world into ``out`` ((B, layout.size) float32, C-contiguous), in the same
        compiled call as the world's step; fills it now. False (nothing bound) where the
        task cannot: the relative frame, or K > 1. The face that binds a buffer reads it
        instead of calling :meth:`observe`, and must not change the state in between."""
        ok = (
            self.obs_frame == "goal"
            and self._k == 1
            and isinstance(out, np.ndarray)
            and out.dtype == np.float32
            and out.shape == (self._b, self.layout.size)
            and out.flags.c_contiguous
            and out.flags.writeable
        )
        if ok:
            self._obs_out, self._obs_off, self._obs_k = out, self._offsets, 0
            self._pack_args()
            self.observe(out)
        return ok

    def set_actions(self, actions) -> None:
        """Turn ``actions`` ((B, 3), or (B, K, 3) with K > 1; world-frame velocity commands
        in [-1, 1]), as the face checked them, into the commands of the next :meth:`step`.
        Finite values outside [-1, 1] are clipped.
        """
        a = np.asarray(actions, np.float64).reshape(self._actions_3d)
        if self._veh[0] == kernels.VEHICLE_OTHER or (
            actions_to_commands(a, self._vmax_xy, self._vmax_z, self._cmd) >= 0
        ):  # the model's own method (for NaN/inf: its ValueError, nothing changed)
            self.uav.command_from_action(a, out=self._cmd)

    def step(self, active: np.ndarray | None = None) -> None:
        """Advance the worlds in ``active`` (all whose run has not ended when ``None``) by
        ``dt`` with the commands of the last :meth:`set_actions`; updates the rewards
        (docs/rewards.md), the info and a bound observation (:meth:`bind_observation`),
        all in one compiled call (:mod:`iarc_gym.envs.kernels`). The other worlds are
        left unchanged. (The world does not advance a world whose run has ended; the faces
        never pass one.) ``ValueError`` if ``active`` is not a (B,) bool array."""
        if active is None:
            active = ~self.world.done
        elif not (
            type(active) is np.ndarray and active.dtype == np.bool_ and active.shape == (self._b,)
        ):
            active = np.asarray(active)
            raise ValueError(
                f"active must be a ({self._b},) bool array, got shape "
                f"{active.shape} dtype {active.dtype}"
            )
        if self._veh[0] == kernels.VEHICLE_OTHER:
            s = self.state
            # a UAV that has left a match that goes on is held at rest (as in the kernel)
            held = (s.uav_faults >= self.rules.max_faults) & ~self.world.done[:, None]
            held &= active[:, None]
            kept = (s.uav_pos[held], s.uav_extra[held]) if held.any() else None
            self.uav.step(
                s.uav_pos,
                s.uav_vel,
                s.uav_extra,
                self._cmd,
                floor=s.uav_floor,
                active=active,
                dt=self.dt,
            )
            if kept is not None:
                s.uav_pos[held], s.uav_extra[held], s.uav_vel[held] = kept[0], kept[1], 0.0
        self._fused(self._args, active)

    def _potential(self) -> np.ndarray:
        """(B, S) phi of the potential-based terms (:data:`SHAPING_TERMS`) in the state as
        it is: ``progress`` x the mean over targets of their y (their exit position once
        out of play) toward side s's green line over the half size, less ``proximity`` x
        the distance from UAV s to the nearest target in play over the arena size; 0 where
        the run has terminated (:func:`~iarc_gym.envs.kernels.potential`)."""
        s = self.state
        out = np.zeros((self._b, max(self._k, 1)))
        return kernels.potentials(
            s.target_pos, s.uav_pos, s.target_in_play, s.terminated, s.uav_faults, self._tp, out
        )

    def observe(
        self, out: np.ndarray | None = None, k: int = 0, side: int | None = None
    ) -> np.ndarray:
        """Flat observations (B, layout.size) float32 of UAV k in side's frame (its own)."""
        if out is None:
            out = np.empty((self.n_worlds, self.layout.size), np.float32)
        side = k if side is None else side
        if self.obs_frame == "relative":
            return fill_relative_obs(
                out, self.layout, self.state, k=k, side=side, args=self._relative_args
            )
        fill_mission_obs(out, self._offsets, self.state, k=k, side=side, scales=self._scales)
        return out

    def rewards(self) -> np.ndarray:
        """The last step's rewards: score change / 1000 + shaping; (B,) with one UAV, else
        (B, K)."""
        return self._reward[:, 0] if self._k == 1 else self._reward

    def terminated(self) -> np.ndarray:
        return self.state.terminated

    def truncated(self) -> np.ndarray:
        return self.state.truncated

    def info_arrays(self, agent: int = 0) -> dict[str, np.ndarray]:
        """Per-world info of UAV ``agent``'s side as (B,) arrays (Mission7a-v0's Info), as
        the last step or reset left it (new arrays)."""
        f, i = self._info_f[agent], self._info_i[agent]
        return {
            "score": f[:, 0].copy(),
            "herded": i[:, 0].astype(np.int32),
            "lost": i[:, 1].astype(np.int32),
            "faults": i[:, 2].astype(np.int32),
            "touches": i[:, 3].astype(np.int32),
            "blocks": i[:, 4].astype(np.int32),
            "time": f[:, 1].copy(),
            "reward_score": f[:, 2].copy(),
            "reward_shaping": f[:, 3].copy(),
            "is_success": i[:, 5].astype(np.bool_),
        }

    def info(self, index: int = 0, agent: int = 0) -> dict[str, Any]:
        """World ``index``'s :meth:`info_arrays` as Python scalars."""
        f = self._info_f[agent, index].tolist()
        herded, lost, faults, touches, blocks, success = self._info_i[agent, index].tolist()
        return {
            "score": f[0],
            "herded": herded,
            "lost": lost,
            "faults": faults,
            "touches": touches,
            "blocks": blocks,
            "time": f[1],
            "reward_score": f[2],
            "reward_shaping": f[3],
            "is_success": success != 0,
        }

    def world_state(self, index: int = 0) -> dict[str, Any]:
        return world_state_dict(self, index)

    def render(self, index: int, size: int) -> np.ndarray:
        """World ``index`` seen from above, (size, size, 3) uint8 RGB, with the legend
        (:func:`~iarc_gym.render.topdown.render_topdown`, docs/rendering.md)."""
        from ..render.topdown import render_topdown

        ws = self.world_state(index)
        return render_topdown(ws, self.rules, self.uav.body_radius, size=size, legend=True)
