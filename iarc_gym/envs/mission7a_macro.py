"""Mission7aMacro-v0: Mission 7a with one decision per planner skill.

The task (:class:`MacroBatch`) wraps B Mission 7a worlds (:class:`~iarc_gym.envs.
mission7a.Mission7Batch`, ``obs_frame="relative"``) and flies each decision with the
herding planner's skills (:mod:`iarc_gym.planning.skills`), obstacle, pole, arena and
ceiling avoidance always on, at the worlds' 10 Hz, until the skill is done, its time
cap, or the next decision (``MacroParams.replan``, 0.5 s). :class:`Mission7aMacroEnv`'s
docstring is the specification.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces

from ..checks import check_discrete_actions, check_int, check_number, check_params
from ..planning.kernels import plan_record, skills_kernel
from ..planning.observation import velocity_to_action
from ..planning.skills import SkillParams, obstacle_velocity
from ..planning.strategies import PlannerParams
from ..rules import MissionRules, get_rules
from ..sim import TargetMode
from ..sim.world import PARALLEL_THRESHOLD
from ..vehicle import UAVModel
from .faces import TaskEnv, TaskVectorEnv
from .mission7a import Mission7Batch
from .obs import relative_order
from .task import Task

__all__ = ["MacroParams", "MacroBatch", "Mission7aMacroEnv", "Mission7aMacroVectorEnv"]


@dataclass(frozen=True)
class MacroParams:
    """Time caps and settings of the skills (s, m)."""

    skills: SkillParams = field(default_factory=SkillParams)
    touch_cap: float = 8.0
    """A touch ends when its target has been touched and has finished its spin, or after
    this, s."""
    block_cap: float = 12.0
    """A block ends when its target has bumped into the landed UAV and finished its
    reversal, or after this, s."""
    wait_time: float = 2.0
    """A wait holds the UAV where it is, at cruise height, this long, s."""
    replan: float | None = 0.5
    """Every skill also ends after this long, s, so that the agent decides again; choosing
    the same skill goes on with it (a touch or block keeps no state of its own). ``None``:
    each skill runs to its end or its cap. The targets change course every few seconds
    (noise, reversals, touches), and a skill that runs on meanwhile herds worse
    (docs/training.md, "Mission7aMacro-v0")."""

    def __post_init__(self) -> None:
        if not isinstance(self.skills, SkillParams):
            raise TypeError(f"MacroParams.skills must be SkillParams, got {self.skills!r}")
        for name in ("touch_cap", "block_cap", "wait_time"):
            check_number(f"MacroParams.{name}", getattr(self, name), 0.0, 600.0, low_open=True)
        if self.replan is not None:
            check_number("MacroParams.replan", self.replan, 0.0, 600.0, low_open=True)


class MacroBatch(Task):
    """B Mission 7a worlds, one skill per decision (a :class:`~iarc_gym.envs.task.Task`;
    the module docstring of :class:`Mission7aMacroEnv` for the arguments)."""

    render_modes = ("rgb_array",)
    n_agents = 1

    def __init__(
        self,
        n_worlds: int,
        *,
        rules: str | MissionRules | None = None,
        uav_model: str | UAVModel | None = None,
        shaping=None,
        n_targets: int | None = None,
        n_obstacles: int | None = None,
        airborne: bool = False,
        time_limit: float | None = None,
        max_faults: int | None = None,
        macro: MacroParams | Mapping | None = None,
    ) -> None:
        r = get_rules(rules)
        changes: dict[str, Any] = {}
        if n_targets is not None:
            changes["n_targets"] = check_int("n_targets", n_targets, 1, r.n_targets)
            changes["success_herded"] = min(r.success_herded, changes["n_targets"])
        if n_obstacles is not None:
            changes["n_obstacles"] = check_int("n_obstacles", n_obstacles, 0, r.n_obstacles)
        if time_limit is not None:
            changes["time_limit"] = check_number(
                "time_limit", time_limit, 0.0, r.time_limit, low_open=True
            )
        if max_faults is not None:
            changes["max_faults"] = check_int("max_faults", max_faults, 1, 1000)
        if not isinstance(airborne, bool):
            raise TypeError(f"airborne must be a bool, got {airborne!r}")
        if isinstance(macro, Mapping) and isinstance(macro.get("skills"), Mapping):
            macro = {**macro, "skills": check_params("macro.skills", macro["skills"], SkillParams)}
        self.p = check_params("macro", macro, MacroParams)
        self.rules = dataclasses.replace(r, **changes) if changes else r
        self.airborne = airborne
        self.inner = Mission7Batch(
            n_worlds, rules=self.rules, uav_model=uav_model, shaping=shaping, obs_frame="relative"
        )
        self.dt = self.inner.dt
        self.uav_model = self.inner.uav
        self.layout = self.inner.layout
        n = self.rules.n_targets
        self.n_actions = 2 * n + 1
        self.action_space = spaces.Discrete(self.n_actions)
        b = self.n_worlds
        self._action = np.full(b, self.n_actions - 1, np.int64)
        self._reward = np.zeros(b)
        self.skill_steps = np.zeros(b, np.int64)
        self.skill_done = np.zeros(b, np.bool_)
        self._skill_rec = plan_record(
            PlannerParams(skills=self.p.skills), self.rules, self.uav_model.body_radius, False
        )

    @property
    def n_worlds(self) -> int:
        return self.inner.n_worlds

    @property
    def rngs(self) -> list:
        return self.inner.rngs

    def seed(self, index: int, seed: int | None) -> None:
        self.inner.seed(index, seed)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Reset the worlds in ``mask``; with ``airborne`` the UAV starts at cruise height."""
        self.inner.reset(mask)
        if self.airborne:
            m = np.ones(self.n_worlds, np.bool_) if mask is None else mask
            self.inner.state.uav_pos[m, :, 2] = self.p.skills.cruise_altitude
        self._reward[mask if mask is not None else slice(None)] = 0.0

    def set_actions(self, actions) -> None:
        """``actions`` (B,) integers in [0, 2N]: touch target slot i (i < N), block slot
        i - N (N <= i < 2N), or wait (2N); an int dtype or integral floats
        (:func:`~iarc_gym.checks.check_discrete_actions`): ``TypeError`` for None, bool,
        complex, str or object, ``ValueError`` for another shape or value (shown as
        given); nothing changed then."""
        a = check_discrete_actions(actions, (self.n_worlds,), self.n_actions, "actions")
        self._action = a

    def action_masks(self) -> np.ndarray:
        """(B, 2N + 1) bool: the skills that can start now (a touch or block of a slot
        holding a target in play; the wait always)."""
        s = self.inner.state
        valid = np.take_along_axis(s.target_in_play, relative_order(s, 0), axis=1)
        return np.concatenate([valid, valid, np.ones((self.n_worlds, 1), np.bool_)], axis=1)

    def step(self, active: np.ndarray | None = None) -> None:
        """Fly each active world's skill until it ends (module docstring), summing the
        worlds' rewards; a world whose run ends meanwhile stops there."""
        inner, s, ru, p = self.inner, self.inner.state, self.rules, self.p
        b, n = self.n_worlds, ru.n_targets
        active = ~inner.world.done if active is None else active & ~inner.world.done
        order = relative_order(s, 0)
        slot = self._action % n
        kind = np.where(self._action == 2 * n, 2, self._action // n)  # 0 touch, 1 block, 2 wait
        target = order[np.arange(b), np.minimum(slot, n - 1)]
        kind = np.where((kind < 2) & ~s.target_in_play[np.arange(b), target], 2, kind)
        cap = np.choose(kind, [p.touch_cap, p.block_cap, p.wait_time])
        if p.replan is not None:
            cap = np.minimum(cap, p.replan)
        touches0 = s.uav_touches[:, 0].copy()
        blocks0 = s.uav_blocks[:, 0].copy()
        anchor = s.uav_pos[:, 0, :2].copy()
        running = active.copy()
        self._reward[:] = 0.0
        self.skill_steps[:] = 0
        idx = np.arange(b)
        steps_cap = np.maximum(1, np.round(cap / self.dt)).astype(np.int64)
        while running.any():
            cmd = self._command(kind, target, anchor)
            inner.set_actions(velocity_to_action(cmd, self.uav_model))
            inner.step(running)
            self._reward += np.where(running, inner.rewards(), 0.0)
            self.skill_steps += running
            mode = s.target_mode[idx, target]
            calm = mode == TargetMode.FORWARD
            done = inner.world.done | (self.skill_steps >= steps_cap)
            done |= (kind == 0) & (s.uav_touches[:, 0] > touches0) & calm
            done |= (kind == 1) & (s.uav_blocks[:, 0] > blocks0) & calm
            done |= (kind < 2) & ~s.target_in_play[idx, target]
            running &= ~done
        self.skill_done[:] = active

    def _command(self, kind, target, anchor) -> np.ndarray:
        """(B, 3) velocity commands, m/s, of every world's skill, made safe (the compiled
        skills and filter of :mod:`iarc_gym.planning.kernels`)."""
        s, ru, sp = self.inner.state, self.rules, self.p.skills
        b = self.n_worlds
        idx = np.arange(b)
        c = np.ascontiguousarray
        tp = c(s.target_pos[idx, target])
        head = c(s.target_dir[idx, target])
        mode = s.target_mode[idx, target]
        moving = (mode == TargetMode.FORWARD) | (mode == TargetMode.NOISE)
        tvel = np.where(moving[:, None], ru.target_speed * head, 0.0)
        spot = tp + sp.block_ahead * head
        obst = s.obstacle_pos
        ovel = np.where(
            s.obstacle_stopped[..., None], 0.0, obstacle_velocity(obst, ru.obstacle_speed)
        )
        reach = np.full(obst.shape[1], ru.obstacle_radius + self.uav_model.body_radius)
        out = np.empty((b, 3))
        skills_kernel(b >= PARALLEL_THRESHOLD)(
            c(kind, np.int64),
            c(s.uav_pos[:, 0]),
            c(s.uav_vel[:, 0]),
            tp,
            tvel,
            ~moving,
            head,
            spot,
            mode == TargetMode.REVERSE,
            c(anchor),
            c(obst),
            ovel,
            reach,
            self._skill_rec,
            out,
        )
        return out

    def observe(self, out: np.ndarray | None = None) -> np.ndarray:
        return self.inner.observe(out)

    def rewards(self) -> np.ndarray:
        return self._reward

    def terminated(self) -> np.ndarray:
        return self.inner.terminated()

    def truncated(self) -> np.ndarray:
        return self.inner.truncated()

    def info_arrays(self, agent: int = 0) -> dict[str, np.ndarray]:
        out = self.inner.info_arrays(agent)
        out["skill_steps"] = self.skill_steps.copy()
        out["skill_seconds"] = self.skill_steps * self.dt
        return out

    def info(self, index: int = 0, agent: int = 0) -> dict[str, Any]:
        out = self.inner.info(index, agent)
        out["skill_steps"] = int(self.skill_steps[index])
        out["skill_seconds"] = float(self.skill_steps[index] * self.dt)
        return out

    def world_state(self, index: int = 0) -> dict[str, Any]:
        return self.inner.world_state(index)

    def render(self, index: int, size: int) -> np.ndarray:
        return self.inner.render(index, size)


class Mission7aMacroEnv(TaskEnv):
    """Mission 7a with one decision per planner skill (``iarc_gym/Mission7aMacro-v0``).

    ## Description
    The world, rules, faults and score of Mission7a-v0. Each step is one skill of the
    herding planner (:mod:`iarc_gym.planning.skills`), flown at 10 Hz with obstacle, pole,
    arena and ceiling avoidance always on until it ends:

    - a **touch** of target slot i: over the target, onto its plate, up once it spins;
      ends when it has been touched and has finished its spin (or after ``touch_cap``,
      8 s);
    - a **block** of slot i: land ahead of its path and wait for its bumper; ends when it
      has reversed off the UAV (or after ``block_cap``, 12 s);
    - a **wait**: hold where the UAV is, at cruise height, for ``wait_time`` (2 s).

    Every skill also ends after ``replan`` (0.5 s), so that the agent decides again as the
    targets change course; choosing the same skill goes on with it. ``macro=MacroParams(
    replan=None)`` lets each skill run to its end.

    A touch or block of a slot without a target in play is a wait. The step's reward is
    the sum of Mission7a-v0's rewards over the skill (its ``shaping`` and defaults: a
    fault costs); ``info["skill_seconds"]`` is the skill's duration, for a discount of
    gamma ** (duration / 0.1 s) (a semi-Markov decision process).

    ## Action Space
    ``Discrete(2 N + 1)`` (21 with the ten targets): ``i < N`` touch slot i, ``N <= i <
    2N`` block slot i - N, ``2N`` wait. ``action_masks()`` ((2N + 1,) bool; (n, 2N + 1)
    on the vector env) marks the skills that can start: sb3-contrib's MaskablePPO reads
    it.

    ## Observation Space
    Mission7a-v0's ``obs_frame="relative"`` observation (187 values with the default
    rules): slot i is the i-th nearest target in play, which the actions name.

    ## Episode End
    As Mission7a-v0: a fault (up to ``max_faults``) or no target left in play
    terminates; the time limit truncates.

    ## Arguments
    | argument | default | meaning |
    | --- | --- | --- |
    | `rules` | "firmware" | preset name or MissionRules |
    | `uav_model` | "kinematic" | the vehicle |
    | `shaping` | None | Mission7a-v0's reward terms (docs/rewards.md) |
    | `n_targets` | None | curriculum: fewer targets (1-10) |
    | `n_obstacles` | None | curriculum: fewer obstacles (0-4) |
    | `airborne` | False | curriculum: the UAV starts at cruise height |
    | `time_limit` | None | curriculum: a shorter run, s |
    | `max_faults` | None | curriculum: faults before the run ends |
    | `macro` | MacroParams() | the skills' caps, gains and ``replan`` (or a mapping) |
    | `render_mode` | None | None or "rgb_array" |
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    task_class = MacroBatch

    def action_masks(self) -> np.ndarray:
        """(2N + 1,) bool, the skills that can start now."""
        return self.task.action_masks()[0]


class Mission7aMacroVectorEnv(TaskVectorEnv):
    """N Mission7aMacro-v0 worlds stepped together (see :class:`Mission7aMacroEnv`);
    ``action_masks()`` is (N, 2 n_targets + 1)."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": TaskVectorEnv.metadata["autoreset_mode"],
    }
    task_class = MacroBatch

    def action_masks(self) -> np.ndarray:
        """(N, 2 n_targets + 1) bool, the skills that can start in each world."""
        return self.task.action_masks()
