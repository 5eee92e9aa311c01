"""``mission7b_v0``: IARC Mission 7b, two UAVs herding head to head (PettingZoo).

    from iarc_gym.multiagent import mission7b_v0
    env = mission7b_v0.parallel_env(render_mode="rgb_array")
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

Agents ``uav_0`` (green line y = +10) and ``uav_1`` (green line y = -10) share the arena of
Mission7a-v0 (same rules, targets and obstacles). Each observes and acts in its own
goal-oriented frame (the world turned by pi for ``uav_1``): the observation is
Mission7a-v0's 115 values followed by the opponent's position and velocity (121 values),
and the action is Mission7a-v0's velocity command, so one policy can play either side.
``state()`` is the global state for centralised critics: the same 121 values in the world
frame (it equals ``uav_0``'s observation).

Rewards: each side's own score change / 1000 (+2 for a target out through its green
line, -1 for one out through any other edge, the opponent's green line included), plus
optional shaping; ``zero_sum=True`` gives each agent its reward minus the opponent's.
A UAV-UAV collision is a fault of both (``uav_collision="end"``) or costs each
``collision_penalty`` and the match goes on (``"penalty"``).

Faults (docs/rules.md, "UAV faults"): as in Mission7a-v0 a fault (up to the rules'
``max_faults``) ends the team's own run. With ``on_fault="leave"`` (the default) the
faulted agent leaves the match: it is terminated with its final reward (the fault and
forfeit terms included) and removed from ``env.agents``, and its UAV takes no further
part in the world (held at rest where it faulted; it touches, blocks and collides with
nothing) while the other plays on. A side keeps the score it had when it left: targets
that exit afterwards, through its green line or any other edge, no longer count for it
(its run is over). ``on_fault="end"`` is the older rule: the match ends for both agents
at the first UAV's last fault, so a side that faults while ahead keeps its win. The
match ends (terminated) once both UAVs have left or no target is in play, and is
truncated at 600 s or after ``max_cycles`` steps. A collision that faults both ends it
in either mode.

Arguments: ``render_mode`` (None, "rgb_array" or "human"), ``rules``, ``dt``, ``uav_model``,
``obs_format`` ("flat" or "dict"), ``shaping``, ``zero_sum``, ``uav_collision``,
``collision_penalty``, ``on_fault`` ("leave" or "end"), ``max_cycles``, ``render_size``,
``obs_mode``, ``camera_size``, ``perception``, ``degradations``.

Observation modes (thesis chapter 5), as in Mission7a-v0: ``obs_mode="truth"`` (the
default) is the above; ``"perception"``: each UAV has its own downward camera, detector
and tracker, the target fields come from its confirmed tracks in its own frame, and
``target_seen``, ``target_age``, ``target_sigma`` (10 each) follow the 121 values (151 in
all); ``"camera"``: each agent's image, ``Box(0, 255, (H, W, 3), uint8)`` RGB at
``camera_size``. ``state()`` and ``world_state()`` stay the ground truth.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from ..checks import check_actions, check_int, check_number, check_seed
from ..envs.faces import _Face, face_init
from ..envs.mission7a import Mission7Batch, Mission7Scene
from ..envs.obs import mission7a_layout, opponent_fields
from ..envs.task import Task
from ..layout import ObsLayout
from ..rules import MissionRules, get_rules
from ..vehicle import UAVModel

__all__ = [
    "env",
    "parallel_env",
    "raw_env",
    "Mission7bParallelEnv",
    "Mission7bMatches",
    "AGENTS",
    "COLLISION_MODES",
    "ON_FAULT_MODES",
    "mission7b_layout",
]

AGENTS = ("uav_0", "uav_1")
"""Agent names; index k is side k (green line y = +10 for 0, y = -10 for 1)."""

_TURNED = np.array([-1.0, -1.0, 1.0])
"""The world turned by pi about the vertical, as uav_1 sees it (x and y negated)."""

COLLISION_MODES = ("end", "penalty")
"""``uav_collision="end"``: a UAV-UAV collision is a fault of both (at the rules'
``max_faults`` of 1 both leave, which ends the match);
``"penalty"``: it costs each UAV ``collision_penalty`` reward and the match goes on."""

ON_FAULT_MODES = ("leave", "end")
"""``on_fault="leave"`` (the default): a UAV whose faults reach the rules' ``max_faults``
leaves the match (its team's run ends, as a fault ends the run in 7a) and the other plays
on; ``"end"``: the match ends for both (the rules' ``fault_ends_match``; docs/rules.md,
"UAV faults")."""


def mission7b_layout(rules, uav_model) -> ObsLayout:
    """Mission7a's layout (in the agent's own frame) followed by the opponent UAV.

    The first fields are exactly Mission7a-v0's, so a Mission7a policy reads
    ``obs[..., :115]``.
    """
    return mission7a_layout(rules, uav_model).extend(opponent_fields(rules, uav_model))


class Mission7bMatches(Task):
    """N Mission 7b matches stepped together (a :class:`~iarc_gym.envs.task.Task` with two
    agents: actions (N, 2, 3), observations (2, N, size), rewards (N, 2)).

    Args:
        num_matches: N.
        rules, dt, uav_model, shaping: as Mission7a-v0 (shaping per side, in its frame).
        zero_sum: if true, each agent's reward is its own minus the opponent's.
        uav_collision: one of :data:`COLLISION_MODES`.
        collision_penalty: reward each UAV loses per collision in ``"penalty"`` mode.
        max_cycles: optional step limit per match (truncation), on top of 600 s.
        on_fault: one of :data:`ON_FAULT_MODES` (it sets the rules' ``fault_ends_match``).

    Rewards per side: the change of that side's score / 1000: +2 for a target out
    through its own green line, -1 for one out through any other edge (the opponent's
    green line and the two white edges), plus shaping. With ``on_fault="leave"`` a seat
    whose UAV has left (:meth:`left`) is paid its final reward at the step of its last
    fault, then 0 until the match ends (its action is ignored, its UAV held at rest where
    it left, its score kept as it was, its observation still the world seen from it); a
    match is terminated once both UAVs have left or no target is in play.
    """

    n_agents = 2
    render_modes = ("rgb_array", "human")
    scene = Mission7Scene  # each task has its batch's (Task.scene)

    def __init__(
        self,
        num_matches: int = 1,
        *,
        rules: str | MissionRules | None = None,
        dt: float = 0.1,
        uav_model: str | UAVModel | None = None,
        shaping=None,
        zero_sum: bool = False,
        uav_collision: str = "end",
        collision_penalty: float = 1.0,
        max_cycles: int | None = None,
        on_fault: str = "leave",
    ) -> None:
        if uav_collision not in COLLISION_MODES:
            raise ValueError(
                f"uav_collision must be one of {COLLISION_MODES}, got {uav_collision!r}"
            )
        if not isinstance(on_fault, str) or on_fault not in ON_FAULT_MODES:
            raise ValueError(f"on_fault must be one of {ON_FAULT_MODES}, got {on_fault!r}")
        self.collision_penalty = check_number("collision_penalty", collision_penalty, 0.0, 1e6)
        self.max_cycles = (
            None if max_cycles is None else check_int("max_cycles", max_cycles, 1, 1 << 40)
        )
        n = check_int("num_matches", num_matches, 1, 1 << 20)
        r = get_rules(rules)
        if uav_collision == "penalty":
            r = r.replace(uav_collision_is_fault=False)
        if r.fault_ends_match != (on_fault == "end"):
            r = r.replace(fault_ends_match=on_fault == "end")
        self.zero_sum = bool(zero_sum)
        self.uav_collision = uav_collision
        self.on_fault = on_fault
        self.batch = Mission7Batch(
            n, rules=r, dt=dt, uav_model=uav_model, shaping=shaping, n_uavs=2
        )
        self.rules, self.uav, self.dt = self.batch.rules, self.batch.uav, self.batch.dt
        self.layout = mission7b_layout(self.rules, self.uav)
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.scene = self.batch.scene
        self.num_matches = self.n_worlds = n
        self._obs7a = np.zeros((n, self.batch.layout.size), np.float32)
        self._obs = np.zeros((2, n, self.layout.size), np.float32)
        self._steps = np.zeros(n, np.int64)
        self._prev_latch = np.zeros((n, 2), np.bool_)
        self._rewards = np.zeros((n, 2))

    @property
    def rngs(self) -> list:
        return self.batch.rngs

    def seed(self, index: int, seed: int | None) -> None:
        self.batch.seed(index, seed)

    def reset(self, mask: np.ndarray | None = None) -> None:
        mask = np.ones(self.num_matches, np.bool_) if mask is None else mask
        self.batch.reset(mask)
        self._steps[mask] = 0
        self._prev_latch[mask] = False
        self._rewards[mask] = 0.0

    def check_action(self, agent: str, action) -> np.ndarray:
        """``agent``'s action in one match, (3,) own-frame, checked: a ``TypeError`` naming
        the agent for None or a dtype that is not a float or int (bool, complex, str,
        object), a ``ValueError`` naming it for any other shape or NaN/inf."""
        if agent not in AGENTS:
            raise ValueError(f"unknown agent {agent!r}; agents: {list(AGENTS)}")
        return check_actions(action, (3,), f"action of {agent}")

    def set_actions(self, actions) -> None:
        """Check ``actions``: (N, 2, 3) own-frame actions (agent k along axis 1), or
        ``{agent: (N, 3)}``, and turn them into world-frame commands.

        ``ValueError`` naming the agent for a missing or unknown agent, another shape, or
        NaN/inf, ``TypeError`` naming it for None or a dtype that is not a float or int
        (:func:`~iarc_gym.checks.check_actions`); nothing is changed then.
        """
        n = self.num_matches
        if isinstance(actions, dict):
            unknown = [k for k in actions if k not in AGENTS]
            if unknown:
                raise ValueError(f"unknown agent(s) {unknown}; agents: {list(AGENTS)}")
            missing = [a for a in AGENTS if a not in actions]
            if missing:
                raise ValueError(f"missing action for agent(s) {missing}")
            a = np.stack(
                [check_actions(actions[name], (n, 3), f"action of {name}") for name in AGENTS],
                axis=1,
            )
        else:
            a = check_actions(actions, (n, 2, 3))
        self.set_checked_actions(a)

    def set_checked_actions(self, actions: np.ndarray) -> None:
        """:meth:`set_actions` of (N, 2, 3) own-frame actions a face has already checked
        (:meth:`check_action` of each agent's, or :func:`~iarc_gym.checks.check_actions`):
        no check again."""
        a = np.array(actions, np.float64)
        a[:, 1, :2] *= -1.0  # uav_1 acts in the frame turned by pi
        self.batch.set_actions(a)

    def left(self) -> np.ndarray:
        """(N, 2) bool: the UAV of seat k has left match i (its faults reached the rules'
        ``max_faults``; with ``on_fault="end"`` that ends the match)."""
        return self.batch.state.uav_faults >= self.rules.max_faults

    def step(self, active: np.ndarray | None = None) -> None:
        """Advance the matches in ``active`` (all running ones when ``None``)."""
        batch = self.batch
        active = ~batch.world.done if active is None else active & ~batch.world.done
        gone = self.left()  # before the step: a seat leaving now gets its final reward
        batch.step(active)
        self._steps[active] += 1
        r = batch.reward_score + batch.reward_shaping
        if self.uav_collision == "penalty":
            latch = batch.state.uav_uav_latch
            new = latch & ~self._prev_latch
            r = r - self.collision_penalty * new
            self._prev_latch[:] = latch
        if self.zero_sum:
            r = np.stack([r[:, 0] - r[:, 1], r[:, 1] - r[:, 0]], axis=1)
        r[~active] = 0.0
        r[gone] = 0.0
        self._rewards[:] = r

    def rewards(self) -> np.ndarray:
        """(N, 2) the last step's reward of each agent."""
        return self._rewards

    def terminated(self) -> np.ndarray:
        return self.batch.state.terminated.copy()

    def truncated(self) -> np.ndarray:
        tr = self.batch.state.truncated.copy()
        if self.max_cycles is not None:
            tr |= (self._steps >= self.max_cycles) & ~self.batch.state.terminated
        return tr

    def observe(self, out: np.ndarray | None = None) -> np.ndarray:
        """(2, N, size) float32: each agent's observation in its own frame (into ``out``,
        or into a buffer of the task's that the next call overwrites)."""
        if out is None:
            out = self._obs
        s, put = self.batch.state, self.layout.put
        n7a = self.batch.layout.size
        for k in range(2):
            out[k, :, :n7a] = self.batch.observe(self._obs7a, k=k, side=k)
            q = 1 - k
            pos, vel = s.uav_pos[:, q], s.uav_vel[:, q]
            if k == 1:  # uav_1 sees the world turned by pi
                pos, vel = pos * _TURNED, vel * _TURNED
            put(out[k], "opponent_pos", pos, clip=True)
            put(out[k], "opponent_vel", vel, clip=True)
        return out

    def info_arrays(self, agent: int = 0) -> dict[str, np.ndarray]:
        """Agent ``agent``'s (N,) arrays: score, herded, lost, faults, touches, time,
        reward terms, is_success, reward, uav_collision (the collision flag), left (its
        UAV has left the match, :meth:`left`)."""
        d = self.batch.info_arrays(agent)
        d["reward"] = self._rewards[:, agent].copy()
        d["uav_collision"] = (self.batch.state.uav_fault_flags[:, agent] & 8) != 0
        d["left"] = self.left()[:, agent]
        return d

    def infos(self) -> list[dict[str, np.ndarray]]:
        """:meth:`info_arrays` of each agent."""
        return [self.info_arrays(k) for k in range(2)]

    def world_state(self, index: int = 0) -> dict[str, Any]:
        return self.batch.world_state(index)

    def render(self, index: int, size: int) -> np.ndarray:
        return self.batch.render(index, size)


class Mission7bParallelEnv(_Face, ParallelEnv):
    """The Mission 7b parallel env (module docstring). Its keywords are the face's
    (:class:`~iarc_gym.envs.faces._Face`: ``obs_format``, ``obs_mode``, ``camera_size``,
    ``perception``, ``degradations``, ``render_size``) and :class:`Mission7bMatches`',
    built and checked by the same code as the Gymnasium faces'."""

    metadata = {
        "name": "mission7b_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 10,
        "is_parallelizable": True,
    }
    task_class = Mission7bMatches

    @face_init
    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self._build(1, render_mode, kwargs)
        self.core = self.task
        self.perception = self.obs.views
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self._obs_spaces = {a: self.obs.space for a in AGENTS}
        self._act_spaces = {a: spaces.Box(-1.0, 1.0, (3,), np.float32) for a in AGENTS}
        self.state_space = self.core.layout.box()
        self._np_random = None
        self._one = np.ones(1, np.bool_)
        self._rest = np.zeros(3)  # the ignored action of an agent that has left

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[self._check_agent(agent)]

    @staticmethod
    def _check_agent(agent: str) -> str:
        if agent not in AGENTS:
            raise KeyError(f"unknown agent {agent!r}; agents: {list(AGENTS)}")
        return agent

    # ------------------------------------------------------------------ API
    def reset(self, seed: int | None = None, options: dict | None = None):
        check_seed(seed)  # options: none are used (PettingZoo's API test passes some)
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
            self.core.rngs[0] = self._np_random
        self.core.reset(self._one)
        self.obs.reset(self._one)
        self.agents = list(AGENTS)
        return self._observations(0.0), self._infos()

    def step(self, actions: dict[str, Any]):
        """Step the match with ``{agent: action}`` for every agent in :attr:`agents` (an
        action for an agent that has left is ignored). Returns the dicts of the agents
        that were in the match before the step: one that left at this step (its fault)
        has its final reward and is terminated, and is no longer in :attr:`agents`."""
        if not self.agents:
            raise RuntimeError("the match has ended (no agents left); call reset()")
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict keyed by agent, got {type(actions).__name__}")
        unknown = [k for k in actions if k not in AGENTS]
        if unknown:
            raise ValueError(f"unknown agent(s) {unknown}; agents: {list(AGENTS)}")
        live = self.agents
        missing = [a for a in live if a not in actions]
        if missing:
            raise ValueError(f"missing action for agent(s) {missing}")
        check = self.core.check_action
        checked = [check(a, actions[a]) if a in live else self._rest for a in AGENTS]
        self.core.set_checked_actions(np.stack(checked)[None])
        self.core.step(self._one)
        obs = self._observations(self.core.dt)
        te = bool(self.core.terminated()[0])
        tr = bool(self.core.truncated()[0]) and not te
        left = self.core.left()[0]
        rew = self.core.rewards()[0]
        infos = self._infos()
        k_of = {a: k for k, a in enumerate(AGENTS)}
        terms = {a: te or bool(left[k_of[a]]) for a in live}
        truncs = {a: tr and not terms[a] for a in live}
        out = (
            {a: obs[a] for a in live},
            {a: float(rew[k_of[a]]) for a in live},
            terms,
            truncs,
            {a: infos[a] for a in live},
        )
        self.agents = [a for a in live if not (terms[a] or truncs[a])]
        return out

    def state(self) -> np.ndarray:
        return self.core.observe()[0, 0].copy()

    def render(self):
        """``rgb_array``: the top-down image; ``human``: shows it in an OpenCV window
        (needs an OpenCV build with a GUI; with the headless build it warns once) and
        returns None."""
        if self.render_mode is None:
            return None
        from ..render.topdown import show

        img = self.core.render(0, self.render_size)
        if self.render_mode == "human":
            show(img, "mission7b_v0", 1000 // self.metadata["render_fps"])
            return None
        return img

    def close(self) -> None:
        pass

    def world_state(self) -> dict[str, Any]:
        """The world's full state as named numpy arrays (world frame, UAV axis kept)."""
        return self.core.world_state(0)

    # ------------------------------------------------------------------ helpers
    def _observations(self, dt: float) -> dict[str, Any]:
        per_agent = self.obs.get(dt)
        out = {}
        for a, o in zip(AGENTS, per_agent, strict=True):
            out[a] = {k: v[0].copy() for k, v in o.items()} if isinstance(o, dict) else o[0]
        return out

    def _infos(self) -> dict[str, dict[str, Any]]:
        return {
            a: {key: val[0].item() for key, val in d.items()}
            for a, d in zip(AGENTS, self.core.infos(), strict=True)
        }


class Mission7bAEC(parallel_to_aec_wrapper):
    """The AEC form: PettingZoo's conversion, with each action checked when its agent
    sends it, so a bad action raises at that agent (a ``ValueError`` or ``TypeError``
    naming it) and the agent may act again; nothing is stored or stepped then."""

    def step(self, action):
        agent = self.agent_selection
        if not (self.terminations[agent] or self.truncations[agent]):
            self.env.core.check_action(agent, action)
        super().step(action)


def parallel_env(**kwargs: Any) -> Mission7bParallelEnv:
    """The parallel (simultaneous-move) form of Mission 7b."""
    return Mission7bParallelEnv(**kwargs)


def raw_env(**kwargs: Any) -> Mission7bAEC:
    """The AEC form without PettingZoo's order-enforcing wrapper."""
    return Mission7bAEC(parallel_env(**kwargs))


def env(**kwargs: Any):
    """The AEC form (:class:`Mission7bAEC` in PettingZoo's order-enforcing wrapper)."""
    return OrderEnforcingWrapper(raw_env(**kwargs))
