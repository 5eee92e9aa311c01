"""Strategies: which target each UAV works on, and with which skill.

:class:`GreedyPlanner` decides afresh at every step from the observation alone (so it
needs no memory and flies the single env, the vector env and the SB3 adapter alike, and
either side of Mission 7b in its own frame). For every target in play it predicts
(:mod:`~iarc_gym.planning.predict`) the turn that points it at the green line, the cost
of giving that turn by top touches or by a block followed by touches, whether it will
leave through another edge before its next reversal (urgent), and whether, once turned,
it reaches the green line before that reversal. It works on the target of least cost:
travel time + turn time + ``north_weight`` times its distance to the green line, less
the bonuses for urgency, for a herd within the leg, and for being the target it already
works on. That last one is its only memory: one index per world, forgotten when the
world's ``time_left`` goes up (a new episode) or the batch changes size.

It flies as one compiled call per step (:mod:`~iarc_gym.planning.kernels`, world by
world); :meth:`GreedyPlanner.reference_command` is the same decision in numpy, the
readable reference the kernel is held to.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from ..sim import TargetMode
from .kernels import layout_args, plan_kernel, plan_record
from .memory import MemoryParams, TargetMemory
from .observation import MISSION7, EnvView, VelocityPolicy
from .predict import (
    aim_bias,
    exit_in,
    noise_drift_rate,
    noise_spread,
    off_north,
    rotate,
    touches_needed,
)
from .skills import SkillParams, block, hold, obstacle_velocity, safe, touch

__all__ = ["GreedyPlanner", "PlannerParams", "SEARCH_LOOP", "PLAN_PARALLEL_THRESHOLD"]

PLAN_PARALLEL_THRESHOLD = 64
"""Batches of this many worlds or more run the planner's parallel kernel. The compiled
planner costs about 1.5 us per world on one core, and a parallel region tens of
microseconds to start and join (its threads waiting passively, :mod:`iarc_gym._jit`), so
below this the serial kernel is as fast (docs/benchmark.md, "The planner")."""

SEARCH_LOOP = np.array(
    [[0.0, 0.0], [0.4, 0.3], [0.0, 0.5], [-0.4, 0.3], [-0.4, -0.3], [0.0, -0.5], [0.4, -0.3]]
)
"""Where the UAV looks for targets with the camera, over the half size (a loop around the
centre, where the targets start and spend the most time)."""


@dataclass(frozen=True)
class PlannerParams:
    """Constants of the greedy strategy (s, m, rad)."""

    skills: SkillParams = field(default_factory=SkillParams)
    heading_tolerance: float = np.pi / 8
    """A heading within this of north needs no turn, rad."""
    touch_overhead: float = 0.7
    """Time one top touch costs besides the target's spin, s (descend, climb); see
    :meth:`touch_time`."""
    block_overhead: float = 1.05
    """Time a block costs besides the target's reversal spin, s (land ahead, wait for the
    bumper, lift off); see :meth:`block_time`."""
    travel_speed: float = 3.5
    """Speed assumed for the travel to a target, m/s."""
    north_weight: float = 12.0
    """Cost per metre from the target to the green line, s/m."""
    urgent_bonus: float = 40.0
    """Cost taken off a target about to leave through another edge, s."""
    urgent_horizon: float = 15.0
    """A target is about to leave when it crosses another edge within this (and before its
    next reversal), s."""
    herd_bonus: float = 15.0
    """Cost taken off a target that, once turned, crosses the green line before its next
    reversal, s."""
    reversal_guard: float = 1.0
    """A target that reverses before the UAV gets to it plus this is judged by its heading
    after the reversal, s."""
    block_clearance: float = 1.4
    """A block lands only this far from every obstacle (centre to centre) and from the
    arena's edges, m."""
    search_altitude: float = 2.7
    """Cruise height with the camera (``obs_mode="perception"``): its footprint grows
    with height, m (the ceiling is 3 m)."""
    camera_travel_speed: float = 2.0
    """With the camera, the speed assumed for the travel to a target, m/s: lower than
    ``travel_speed``, so that the UAV prefers the targets near it, whose tracks are fresh
    (a far track is old, and its target may be elsewhere)."""
    camera_clear_altitude: float = 0.9
    """With the camera, the height above the plate the UAV climbs to after a touch, where
    the camera's footprint keeps the spinning target in view, m."""
    memory: MemoryParams = field(default_factory=MemoryParams)
    """The camera's target memory (:mod:`~iarc_gym.planning.memory`)."""
    search_dwell: float = 4.0
    """With the camera and no target to work on, the UAV flies to the next point of
    :data:`SEARCH_LOOP` every this many seconds, s."""
    camera_age_weight: float = 0.5
    """With the camera, cost added per second since a belief was last seen, s/s."""
    camera_age_cap: float = 60.0
    """With the camera, the age that ``camera_age_weight`` counts at most, s (the memory
    forgets a target unseen for ``MemoryParams.forget_s``, 60 s by default)."""
    camera_stale_s: float = 2.5
    """With the camera, a target unseen for longer than this is approached at cruise
    height (its camera footprint finds it again) instead of touched, s."""
    commit_bonus: float = 8.0
    """Cost taken off the target the UAV is already working on, s: it keeps its target
    unless another is clearly better."""
    idle_inset: float = 2.0
    """With no target to work on, the point the UAV holds stays this far inside the
    arena's edges, m."""

    def touch_time(self, rules) -> float:
        """Time one top touch costs under ``rules``, s: ``touch_overhead`` plus the
        target's ``touch_duration`` spin, none with ``instant_turns`` (``docs/rules.md``,
        "Target robot")."""
        return self.touch_overhead + _spin(rules, rules.touch_duration)

    def block_time(self, rules) -> float:
        """Time a block costs under ``rules``, s: ``block_overhead`` plus the target's
        ``reverse_duration`` spin, none with ``instant_turns``."""
        return self.block_overhead + _spin(rules, rules.reverse_duration)

    def leg_time(self, rules) -> float:
        """Time a target drives after a timed reversal until the next one under ``rules``,
        s: ``reverse_period`` less the reversal's spin (``docs/rules.md``, "Target
        robot"; the reversal timer runs during the spin)."""
        return rules.reverse_period - _spin(rules, rules.reverse_duration)


def _spin(rules, duration: float) -> float:
    """Time a spin of ``duration`` s takes under ``rules``: 0 with ``instant_turns``."""
    return 0.0 if rules.instant_turns else float(duration)


class GreedyPlanner(VelocityPolicy):
    """The greedy herder (module docstring) as a policy: ``policy(obs) -> action``. In
    Mission 7b it keeps clear of the opponent as of an obstacle; give each agent its own
    planner (the memory is per world)."""

    parallel_threshold: int = PLAN_PARALLEL_THRESHOLD
    """Batches of this many worlds or more run the parallel kernel (a thread per core)."""

    def __init__(self, env, params: PlannerParams | None = None) -> None:
        self.view = EnvView(env)
        if self.view.kind != MISSION7:
            raise TypeError(
                "the herding planner flies Mission7a-v0 and either side of mission7b_v0"
            )
        self.p = params or PlannerParams()
        self.rules = self.view.rules
        self.camera = "target_seen" in self.view.layout  # obs_mode="perception"
        if self.camera:
            a = self.p.search_altitude
            top = min(a + 0.15, self.rules.ceiling - 0.1)
            sp = dataclasses.replace(
                self.p.skills,
                cruise_altitude=a,
                clear_altitude=self.p.camera_clear_altitude,
                max_altitude=max(top, self.p.skills.max_altitude),
                ceiling_brake=True,
            )
            self.p = dataclasses.replace(self.p, skills=sp, travel_speed=self.p.camera_travel_speed)
        body = self.view.uav_model.body_radius
        self.memory = TargetMemory(self.rules, body, self.p.memory) if self.camera else None
        self._target = np.zeros(0, np.int64)
        self._time_left = np.zeros(0)
        self._off, self._scale = layout_args(self.view.layout)
        self._rec = plan_record(self.p, self.rules, body, self.camera)
        self._n_targets = int(self._off[-2])
        self._no_force = np.zeros(0, np.int64)
        self._no_beliefs = (
            np.zeros((1, 1, 2)),
            np.zeros((1, 1, 2)),
            np.zeros((1, 1), np.bool_),
            np.zeros((1, 1), np.int64),
            np.zeros((1, 1), np.bool_),
            np.zeros((1, 1)),
        )

    def command(self, obs: np.ndarray, force: np.ndarray | None = None) -> np.ndarray:
        """(n, 3) velocity commands, m/s, for (n, size) observations. ``force`` (n,): a
        target each world works on while it is a candidate (-1: the greedy choice); the
        look-ahead planner's plans. After the call ``self.cost`` (n, N) holds each
        candidate's cost (inf: none), ``self.target`` (n,) the target worked on (-1:
        none) and ``self.blocking`` (n,) bool whether it is a block (else a touch).

        One compiled call (:mod:`~iarc_gym.planning.kernels`) reads the observation rows
        and decides every world; it equals :meth:`reference_command`, the numpy form."""
        obs = np.asarray(obs)
        if obs.dtype != np.float32:
            obs = obs.astype(np.float64)
        if obs.ndim != 2 or obs.shape[1] != self.view.layout.size:
            raise ValueError(
                f"observations have shape {obs.shape}; expected (n, {self.view.layout.size})"
            )
        obs = np.ascontiguousarray(obs)
        n = obs.shape[0]
        beliefs = self._beliefs(obs) if self.camera else self._no_beliefs
        if self._target.shape != (n,):
            self._target = np.full(n, -1, np.int64)
            self._time_left = np.full(n, np.inf)
        if force is None:
            if self._no_force.shape != (n,):
                self._no_force = np.full(n, -1, np.int64)
            force = self._no_force
        else:
            force = np.ascontiguousarray(force, np.int64)
            if force.shape != (n,) or (force >= self._n_targets).any():
                raise ValueError(
                    f"force must be ({n},) target indices below {self._n_targets} (-1: none)"
                )
        cmd = np.empty((n, 3))
        self.cost = np.empty((n, self._n_targets))
        self.target = np.empty(n, np.int64)
        self.blocking = np.empty(n, np.bool_)
        kernel = plan_kernel(n >= self.parallel_threshold)
        kernel(
            obs,
            self._off,
            self._scale,
            self._rec,
            SEARCH_LOOP,
            force,
            self._target,
            self._time_left,
            *beliefs,
            cmd,
            self.cost,
            self.target,
            self.blocking,
        )
        return cmd

    def _beliefs(self, obs: np.ndarray) -> tuple:
        """With the camera: the memory's beliefs of the targets after this observation
        (positions, headings, heading known, modes, alive, ages since last seen;
        :mod:`~iarc_gym.planning.memory`)."""
        lay, val, n = self.view.layout, self.view.value, obs.shape[0]
        elapsed = self.rules.time_limit - val(obs, "time_left")[:, 0]
        last = self._target if self._target.shape == (n,) else None
        tp, th, known, mode = self.memory.update(
            elapsed,
            val(obs, "uav_pos"),
            val(obs, "target_pos"),
            lay.slice(obs, "target_heading").astype(np.float64),
            play=lay.slice(obs, "target_in_play") > 0.5,
            seen=lay.slice(obs, "target_seen") > 0.5,
            target=last,
        )
        c = np.ascontiguousarray
        return (
            c(tp, np.float64),
            c(th, np.float64),
            c(known, np.bool_),
            c(mode, np.int64),
            c(self.memory.alive, np.bool_),
            c(self.memory.age, np.float64),
        )

    def reference_command(self, obs: np.ndarray, force: np.ndarray | None = None) -> np.ndarray:
        """(n, 3) velocity commands, m/s, for (n, size) observations. ``force`` (n,): a
        target each world works on while it is a candidate (-1: the greedy choice); the
        look-ahead planner's plans. After the call ``self.cost`` (n, N) holds each
        candidate's cost (inf: none), ``self.target`` (n,) the target worked on (-1:
        none) and ``self.blocking`` (n,) bool whether it is a block (else a touch).

        The numpy form of :meth:`command` (the readable reference the kernels are held
        to); it keeps the same memory, so a planner runs one or the other. Its steps:
        what is known of the targets (:meth:`_ref_targets`), what working on each would
        cost (:meth:`_ref_costs`), the choice (:meth:`_ref_choose`), the skill's command
        (:meth:`_ref_skill`) and the safety filter (:meth:`_ref_safe`)."""
        t = self._ref_targets(obs)
        c = self._ref_costs(obs, t)
        j, have = self._ref_choose(obs, t, c, force)
        cmd = self._ref_skill(t, c, j, have)
        return self._ref_safe(obs, t, cmd)

    def _ref_targets(self, obs: np.ndarray) -> SimpleNamespace:
        """What the UAV knows of the targets: from the observation, or with the camera the
        memory's beliefs (the timer and modes of its firmware model)."""
        lay, ru = self.view.layout, self.rules
        val = self.view.value
        n = obs.shape[0]
        uav = val(obs, "uav_pos")
        tp = val(obs, "target_pos")
        th = lay.slice(obs, "target_heading").astype(np.float64)
        play = lay.slice(obs, "target_in_play") > 0.5
        mode = np.argmax(lay.slice(obs, "target_mode"), axis=-1)
        rev_in = val(obs, "target_reverse_in")
        elapsed = ru.time_limit - val(obs, "time_left")[:, :1]
        known = play
        age = None
        if self.camera:  # the camera sees no timer or mode: the memory's firmware model
            rev_in = np.broadcast_to(
                ru.reverse_period - np.mod(elapsed, ru.reverse_period), rev_in.shape
            )
            last = self._target if self._target.shape == (n,) else None
            tp, th, known, mode = self.memory.update(
                elapsed[:, 0],
                uav,
                tp,
                th,
                play=play,
                seen=lay.slice(obs, "target_seen") > 0.5,
                target=last,
            )
            play = self.memory.alive.copy()  # beliefs: tracks and remembered targets
            age = self.memory.age
        return SimpleNamespace(
            n=n,
            uav=uav,
            tp=tp,
            th=th,
            play=play,
            mode=mode,
            rev_in=rev_in,
            elapsed=elapsed,
            known=known,
            age=age,
            obst=val(obs, "obstacle_pos"),
        )

    def _ref_costs(self, obs: np.ndarray, t: SimpleNamespace) -> SimpleNamespace:
        """Each target's cost (s, less the bonuses; inf: not a candidate), whether it is
        worked on by a block, and what the skills need to fly it."""
        ru, p, sp = self.rules, self.p, self.p.skills
        uav, tp, th, play, rev_in = t.uav, t.tp, t.th, t.play, t.rev_in
        known, mode, obst = t.known, t.mode, t.obst
        half, v_t = ru.half_size, ru.target_speed
        moving = known & (mode <= TargetMode.NOISE)
        t_vel = np.where(moving[..., None], v_t * th, 0.0)
        # the heading that counts: after a reversal that comes before we could act
        dist = np.linalg.norm(tp - uav[:, None, :2], axis=-1)
        travel = dist / p.travel_speed
        soon = moving & (rev_in < travel + p.reversal_guard)
        head = np.where(soon[..., None], -th, th)
        # aim counter-clockwise of north by half the noise's mean drift on the way to the
        # green line (thesis: clockwise only), so that the drift carries it through north
        leg = p.leg_time(ru)
        bias = aim_bias(half - tp[..., 1], v_t, noise_drift_rate(ru), leg)
        off = np.mod(off_north(head) - bias, 2 * np.pi)
        k_touch = touches_needed(off, ru.touch_angle, p.heading_tolerance)
        k_after_block = touches_needed(
            np.mod(off - np.pi, 2 * np.pi), ru.touch_angle, p.heading_tolerance
        )
        t_touch = p.touch_time(ru)
        cost_touch = k_touch * t_touch
        cost_block = p.block_time(ru) + k_after_block * t_touch
        # a block lands ahead of the target's path; for one that reverses first, ahead of
        # the point where it reverses, on its path after the reversal
        turn_at = tp + np.where(soon, v_t * rev_in, 0.0)[..., None] * th
        spot = turn_at + sp.block_ahead * head
        spot_ok = (
            np.linalg.norm(spot[:, :, None] - obst[:, None], axis=-1).min(axis=-1, initial=np.inf)
            > p.block_clearance
        ) & (np.abs(spot).max(axis=-1) < half - p.block_clearance)

        use_block = moving & spot_ok & (cost_block < cost_touch)
        if self.camera:  # on the floor the camera sees nothing: touches only
            use_block[:] = False
        fix = np.where(use_block, cost_block, cost_touch)
        t_exit, edge = exit_in(tp, t_vel, half)
        # a target that crosses the green line before its next reversal needs no turn (not
        # with the camera: a remembered heading may be stale)
        home = (edge == 0) & (t_exit < rev_in) & (not self.camera)
        need = play & moving & (k_touch > 0) & ~home
        horizon = np.minimum(rev_in, p.urgent_horizon)
        urgent = moving & (edge > 0) & (t_exit < horizon)
        # or once its noise has turned it one standard deviation either way
        spread = noise_spread(ru, horizon) * (not self.camera)
        for sgn in (1.0, -1.0):
            t_r, e_r = exit_in(tp, v_t * rotate(th, sgn * spread), half)
            urgent |= moving & (e_r > 0) & (t_r < horizon)
        left = np.where(soon, leg, rev_in) - travel - fix
        herd_now = (half - tp[..., 1]) < v_t * np.maximum(left, 0.0)
        cost = travel + fix + p.north_weight * (half - tp[..., 1])
        cost = cost - p.urgent_bonus * urgent - p.herd_bonus * herd_now
        if self.camera:  # an old belief may be wrong: the fresh ones first
            cost = cost + p.camera_age_weight * np.minimum(t.age, p.camera_age_cap)
        return SimpleNamespace(
            cost=cost,
            need=need,
            urgent=urgent,
            moving=moving,
            t_vel=t_vel,
            dist=dist,
            head=head,
            spot=spot,
            use_block=use_block,
        )

    def _ref_choose(self, obs, t: SimpleNamespace, c: SimpleNamespace, force) -> tuple:
        """(j, have): the target each world works on and whether it has one. The target
        worked on keeps a bonus, and stays a candidate while it spins; sets ``self.cost``,
        ``self.target``."""
        p, n, known = self.p, t.n, t.known
        idx = np.arange(n)
        prev = self._remember(n, self.view.layout.slice(obs, "time_left")[:, 0])
        kept = prev >= 0
        # the target being worked on stays one while it spins (a touch, a block's reversal)
        held = np.zeros_like(t.play)
        held[idx[kept], prev[kept]] = True
        cand = c.need | (c.urgent & known) | (held & known & ~c.moving)
        cost = np.where(cand, c.cost, np.inf)
        cost[idx[kept], prev[kept]] -= p.commit_bonus
        self.cost = cost.copy()
        if force is not None:
            f = (force >= 0) & np.isfinite(cost[idx, np.maximum(force, 0)])
            cost[idx[f], force[f]] = -np.inf
        j = np.argmin(cost, axis=1)
        have = cost[idx, j] < np.inf
        self._target = np.where(have, j, -1)
        self.target = self._target.copy()
        return j, have

    def _ref_skill(self, t: SimpleNamespace, c: SimpleNamespace, j, have) -> np.ndarray:
        """(n, 3) m/s: each world's skill toward its target (touch or block), or with none
        a hold over the targets in play (with the camera: a look or the search loop);
        sets ``self.blocking``."""
        ru, p, sp = self.rules, self.p, self.p.skills
        uav, tp, play, dist, half = t.uav, t.tp, t.play, c.dist, ru.half_size
        idx = np.arange(t.n)
        cmd = np.zeros((t.n, 3))
        spinning = ~c.moving[idx, j]
        body = self.view.uav_model.body_radius
        if ru.instant_turns:  # no spin to see: on the plate means touched, so climb off it
            on_plate = (uav[:, 2] <= ru.target_height + ru.touch_tolerance) & (
                dist[idx, j] < ru.target_radius + body
            )
            spinning = spinning | on_plate
        tj, vj = tp[idx, j], c.t_vel[idx, j]
        blk = have & c.use_block[idx, j]
        self.blocking = blk
        tch = have & ~blk
        if tch.any():
            cmd[tch] = touch(
                uav[tch], tj[tch], vj[tch], spinning[tch], plate_height=ru.target_height, p=sp
            )
        if self.camera:  # to a target not seen lately: over it at cruise height, to find it
            look = have & (t.age[idx, j] > p.camera_stale_s)
            if look.any():
                cmd[look, 2] = hold(uav[look], tj[look], sp)[:, 2]
        if blk.any():
            rev = t.mode[idx, j][blk] == TargetMode.REVERSE
            cmd[blk] = block(
                uav[blk], tj[blk], c.head[idx, j][blk], c.spot[idx, j][blk], reversing=rev, p=sp
            )
        idle = ~have
        if idle.any():
            if self.camera:  # look at a track of unknown heading, else search the loop
                k = (t.elapsed[idle, 0] // p.search_dwell).astype(np.int64) % len(SEARCH_LOOP)
                point = SEARCH_LOOP[k] * half
                unk = play[idle] & ~t.known[idle]
                du = np.where(unk, dist[idle], np.inf)
                ju = np.argmin(du, axis=1)
                look = np.isfinite(du[np.arange(len(ju)), ju])
                point[look] = tp[idle][look, ju[look]]
            else:
                w = play[idle].astype(float)
                point = (tp[idle] * w[..., None]).sum(1) / np.maximum(w.sum(1), 1)[:, None]
            inner = half - p.idle_inset
            cmd[idle] = hold(uav[idle], np.clip(point, -inner, inner), sp)
        return cmd

    def _ref_safe(self, obs: np.ndarray, t: SimpleNamespace, cmd: np.ndarray) -> np.ndarray:
        """``cmd`` through the safety filter: obstacles (and in Mission 7b the other UAV),
        poles, arena and ceiling."""
        lay, ru, sp, val = self.view.layout, self.rules, self.p.skills, self.view.value
        obst = t.obst
        body = self.view.uav_model.body_radius
        ob_vel = obstacle_velocity(obst, ru.obstacle_speed)
        reach = np.full(obst.shape[1], ru.obstacle_radius + body)
        if "opponent_pos" in lay:  # Mission 7b: the other UAV is an obstacle too
            obst = np.concatenate([obst, val(obs, "opponent_pos")[:, None, :2]], axis=1)
            ob_vel = np.concatenate([ob_vel, val(obs, "opponent_vel")[:, None, :2]], axis=1)
            reach = np.append(reach, 2.0 * body)
        uav_vel = val(obs, "uav_vel")
        return safe(cmd, t.uav, obst, ob_vel, reach=reach, half=ru.half_size, p=sp, uav_vel=uav_vel)

    def _remember(self, n: int, time_left: np.ndarray) -> np.ndarray:
        """(n,) the target each world worked on at the last call (-1: none, or forgotten)."""
        if self._target.shape != (n,):
            self._target = np.full(n, -1, np.int64)
            self._time_left = np.full(n, np.inf)
        fresh = time_left > self._time_left
        self._time_left = time_left.astype(np.float64)
        return np.where(fresh, -1, self._target)
