"""The look-ahead strategy: the simulator as its own model.

Every ``replan`` s, :class:`LookaheadPlanner` rebuilds each world from its observation
alone, C = K candidate plans x M noise samples times over, in one batch of the suite's
own Mission 7 worlds (:class:`~iarc_gym.envs.mission7a.Mission7Batch`), and flies each
copy for ``horizon`` s with the greedy planner (:mod:`~iarc_gym.planning.strategies`),
forced onto the plan's target. A round runs whole at its replan, or (``spread=True``,
for a real vehicle's latency) alongside the flight, one chunk of its steps per call, its
copies first flying the plan being flown for the ``replan`` s the round takes, so that
each candidate starts from where the world will be when the round's choice is adopted.
A plan is one of the K targets the greedy planner ranks cheapest (its own choice among
them, and the plan being flown).
What the observation does not say is sampled per copy: the targets' noise timers and
the random stream of their noise turns (so M copies of a plan see M futures), and how
far a turn in progress has come. A copy is scored by the referee's points it gains plus
the value of where it leaves the targets (heading to the green line, and how far up the
field: :class:`LookaheadParams`); the plan of the best mean score (the one being flown
gets ``keep_margin``) is flown until the next round ends (the greedy planner keeps it
while it is a candidate). The noise samples are drawn per round for the whole batch: the
same seeds and the same batch give the same flight. The copies fly the kinematic vehicle
whatever the env's model.

It plans for Mission7a-v0 with the truth observation; with the camera, and in Mission 7b
(whose opponent it cannot roll forward), it is the greedy planner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim import TargetMode
from .observation import EnvView, VelocityPolicy
from .strategies import GreedyPlanner, PlannerParams

__all__ = ["LookaheadParams", "LookaheadPlanner"]


@dataclass(frozen=True)
class LookaheadParams:
    """Size and scoring of the look-ahead (s, points)."""

    candidates: int = 4
    """K, the plans compared: the greedy planner's K cheapest targets."""
    samples: int = 2
    """M, noise samples per plan."""
    horizon: float = 12.0
    """How far each copy is flown, s."""
    replan: float = 2.0
    """Time between two plans, s."""
    heading_value: float = 400.0
    """Value of a target in play heading straight at the green line at the horizon
    (times the squared cosine of its heading off north, when positive), points."""
    progress_value: float = 400.0
    """Value of a target in play per arena length up the field, points."""
    spread: bool = False
    """Spread each round over the calls of the next ``replan`` s, one chunk per call, its
    copies first flying the plan being flown for that time (no call then waits for a
    whole round: the latency a real vehicle needs); else each round runs whole at its
    replan, from the present observation (better plans, a long call every ``replan``
    s)."""
    keep_margin: float = 300.0
    """The plan being flown is kept unless another scores this much more, points."""
    fault_cost: float = 4000.0
    """Cost of a fault in a copy, points (the planner must never fault)."""

    def __post_init__(self) -> None:
        for name in ("candidates", "samples"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"LookaheadParams.{name} must be an int >= 1, got {v!r}")
        for name in ("horizon", "replan"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 < v <= 60):
                raise ValueError(f"LookaheadParams.{name} must be in (0, 60] s, got {v!r}")


class _Face:
    """What the rollout planner reads of the rollout batch (its layout, rules, model)."""

    def __init__(self, batch) -> None:
        self.layout, self.rules, self.uav_model = batch.layout, batch.rules, batch.uav


class LookaheadPlanner(VelocityPolicy):
    """The look-ahead herder (module docstring) as a policy: ``policy(obs) -> action``.

    Args:
        env: Mission7a-v0 (any face) or either side of mission7b_v0.
        rollout: ``rollout(n) -> batch``, n Mission 7 worlds with one UAV, the env's
            rules and step (:class:`~iarc_gym.envs.mission7a.Mission7Batch`, which sits
            above this layer: :func:`iarc_gym.agents.make` passes it).
        params: :class:`LookaheadParams`.
        planner: the greedy planner's :class:`PlannerParams` (for the env and the copies).
        seed: the seed of the noise samples.
    """

    def __init__(
        self,
        env,
        rollout,
        params: LookaheadParams | None = None,
        planner: PlannerParams | None = None,
        seed: int = 0,
    ) -> None:
        self.greedy = GreedyPlanner(env, planner)
        self.view: EnvView = self.greedy.view
        self.p = params or LookaheadParams()
        self.rules = self.greedy.rules
        self.dt = float(getattr(getattr(env, "unwrapped", env), "dt", 0.1))
        self.active = not self.greedy.camera and "opponent_pos" not in self.view.layout
        self._rng = np.random.default_rng(seed)
        self._make_rollout = rollout
        self._batch = None
        self._round = None
        self._calls = 0
        self._plan = np.zeros(0, np.int64)
        self._time_left = np.zeros(0)

    def command(self, obs: np.ndarray) -> np.ndarray:
        """(n, 3) velocity commands, m/s, for (n, size) observations (module docstring;
        with ``spread`` a world that starts a new run while a round is in flight gets no
        plan from it)."""
        if not self.active:
            return self.greedy.command(obs)
        n = obs.shape[0]
        if self._plan.shape != (n,):
            self._plan = np.full(n, -1, np.int64)
            self._round = None
        time_left = self.view.value(obs, "time_left")[:, 0]
        fresh = time_left > self._time_left + 1e-9 if self._time_left.shape == (n,) else True
        self._plan = np.where(fresh, -1, self._plan)
        self._time_left = time_left.astype(np.float64)
        cmd = self.greedy.command(obs, force=self._plan)
        if self.p.spread:
            if self._round is None:
                self._start(obs, self.greedy.cost, lead=True)
            self._advance()
            return cmd
        self._calls += 1
        if (self._calls - 1) % max(1, round(self.p.replan / self.dt)) == 0:
            self._start(obs, self.greedy.cost, lead=False)
            self._advance()  # the whole round at once
            cmd = self.greedy.command(obs, force=self._plan)
        return cmd

    def _start(self, obs: np.ndarray, cost: np.ndarray, lead: bool) -> None:
        """Build a round: each world's K plans (the greedy planner's K cheapest targets,
        with the plan being flown always among them) x M copies."""
        p = self.p
        n, n_t = cost.shape
        k = min(p.candidates, n_t)
        order = np.argsort(cost, axis=1)[:, :k]
        now = self._plan
        live = (now >= 0) & np.isfinite(cost[np.arange(n), np.maximum(now, 0)])
        missing = live & ~(order == now[:, None]).any(axis=1)
        order[missing, -1] = now[missing]
        ok = np.isfinite(np.take_along_axis(cost, order, axis=1))
        plans = np.where(ok, order, -1)
        m = p.samples
        batch = self._rollout_batch(n * k * m)
        self._rebuild(batch, np.repeat(obs, k * m, axis=0))
        # the copies first fly the plan being flown, for as long as the round takes, so
        # that each candidate starts from where the real world will be when it is adopted
        calls = max(1, round(p.replan / self.dt))
        lead = calls if lead else 0
        steps = lead + max(1, round(p.horizon / self.dt))
        self._round = dict(
            plans=plans,
            batch=batch,
            start=batch.state.score[:, 0].copy(),
            force=np.repeat(plans.reshape(-1), m),
            steps=steps,
            chunk=-(-steps // calls) if lead else steps,
            lead=np.repeat(now, k * m),
            lead_steps=lead,
            done=0,
            planner=GreedyPlanner(_Face(batch), self.greedy.p),
            time_left=self._time_left.copy(),
            buf=np.empty((batch.n_worlds, batch.layout.size), np.float32),
        )

    def _advance(self) -> None:
        """Fly the round's copies one chunk on; at its end, adopt its plans."""
        r = self._round
        batch, roll = r["batch"], r["planner"]
        for _ in range(min(r["chunk"], r["steps"] - r["done"])):
            o = batch.observe(r["buf"])
            force = r["lead"] if r["done"] < r["lead_steps"] else r["force"]
            batch.set_actions(roll.view.to_action(roll.command(o, force=force)))
            batch.step()
            r["done"] += 1
        if r["done"] < r["steps"]:
            return
        self._round = None
        plans = r["plans"]
        n, k = plans.shape
        value = self._value(batch, r["start"]).reshape(n, k, self.p.samples).mean(axis=2)
        value = np.where(plans >= 0, value, -np.inf)
        value += np.where(plans == self._plan[:, None], self.p.keep_margin, 0.0)
        best = plans[np.arange(n), np.argmax(value, axis=1)]
        same_run = self._time_left <= r["time_left"] + 1e-9
        self._plan = np.where(same_run & (plans[:, 1:] >= 0).any(axis=1), best, -1)

    def _value(self, batch, start: np.ndarray) -> np.ndarray:
        """(copies,) the points each copy gained plus the value of where it leaves the
        targets, less its faults (:class:`LookaheadParams`)."""
        p, ru, s = self.p, self.rules, batch.state
        h = ru.half_size
        north = np.maximum(s.target_dir[..., 1], 0.0) ** 2
        up = (s.target_pos[..., 1] + h) / (2 * h)
        left = np.where(s.target_in_play, p.heading_value * north + p.progress_value * up, 0.0)
        return s.score[:, 0] - start + left.sum(axis=1) - p.fault_cost * s.uav_faults[:, 0]

    def _rollout_batch(self, copies: int):
        if self._batch is None or self._batch.n_worlds != copies:
            self._batch = self._make_rollout(copies)
        return self._batch

    def _rebuild(self, batch, obs: np.ndarray) -> None:
        """Write each copy's world from its observation (module docstring); the rest is
        sampled."""
        ru, val, lay = self.rules, self.view.value, self.view.layout
        s, c = batch.state, obs.shape[0]
        rng = self._rng
        s.time[:] = 0.0
        s.rng_key[:] = rng.integers(0, 2**63, c, dtype=np.int64).astype(np.uint64)
        s.target_pos[:] = val(obs, "target_pos")
        head = lay.slice(obs, "target_heading").astype(np.float64)
        head /= np.maximum(np.linalg.norm(head, axis=-1, keepdims=True), 1e-9)
        s.target_dir[:] = head
        s.target_heading[:] = np.arctan2(head[..., 1], head[..., 0])
        mode = np.argmax(lay.slice(obs, "target_mode"), axis=-1).astype(np.int8)
        s.target_mode[:] = mode
        rev_in = val(obs, "target_reverse_in")
        since = np.clip(ru.reverse_period - rev_in, 0.0, ru.reverse_period)
        s.target_reverse_elapsed[:] = since
        s.target_noise_elapsed[:] = rng.uniform(0.0, ru.noise_period, since.shape)
        s.target_noise_count[:] = 0
        left = np.zeros(since.shape)
        rate = np.zeros(since.shape)
        rev = mode == TargetMode.REVERSE
        left[rev] = np.clip(ru.reverse_duration - since[rev], 0.05, ru.reverse_duration)
        rate[rev] = -ru.reverse_angle / ru.reverse_duration
        tch = mode == TargetMode.TOUCH
        left[tch] = 0.5 * ru.touch_duration
        rate[tch] = -ru.touch_angle / ru.touch_duration
        nse = mode == TargetMode.NOISE
        left[nse] = 0.5 * ru.noise_duration
        s.target_maneuver_left[:] = left
        s.target_turn_rate[:] = rate
        s.target_in_play[:] = lay.slice(obs, "target_in_play") > 0.5
        s.target_exit_edge[:] = 0
        s.target_exit_time[:] = np.nan
        ob = val(obs, "obstacle_pos")
        s.obstacle_pos[:] = ob
        s.obstacle_heading[:] = np.arctan2(-ob[..., 0], ob[..., 1])  # clockwise tangent
        s.obstacle_stopped[:] = False
        s.pole_height[:] = ru.pole_height_max  # unknown: every pole tall
        s.uav_pos[:, 0] = val(obs, "uav_pos")
        s.uav_vel[:, 0] = val(obs, "uav_vel")
        s.uav_extra[:] = 0.0
        s.uav_floor[:] = 0.0
        up = s.uav_pos[:, 0]
        d = np.linalg.norm(s.target_pos - up[:, None, :2], axis=-1)
        band = up[:, 2] <= ru.target_height + ru.touch_tolerance
        s.uav_touch_latch[:, 0] = band[:, None] & (d < ru.target_radius + batch.uav.body_radius)
        s.uav_obstacle_latch[:] = False
        s.uav_ceiling_latch[:] = False
        s.uav_uav_latch[:] = False
        s.uav_outside_time[:] = 0.0
        for name in (
            "uav_faults",
            "uav_fault_flags",
            "uav_touches",
            "uav_blocks",
            "edge_exits",
            "herded",
            "lost",
        ):
            getattr(s, name)[:] = 0
        s.score[:] = 0.0
        s.terminated[:] = False
        s.truncated[:] = False
