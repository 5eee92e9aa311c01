"""Simple scripted policies for Mission7a-v0, reading only the observation.

Each maps a flat observation (..., 115), single or batched, to an action (..., 3) in
[-1, 1]. They read the observation through the env's public layout and its scales
(:class:`~iarc_gym.planning.observation.EnvView`), so they work unchanged on the single env,
the vector env and the SB3 adapter. On Intercept-v0, ``hover`` holds its altitude and
``greedy_touch`` pursues the target (the ``pf`` guidance law: pursuit at the
velocity-aware attractive speed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..planning.observation import INTERCEPT, EnvView, select_target

__all__ = [
    "RandomPolicy",
    "HoverPolicy",
    "GreedyTouchPolicy",
    "GreedyTouchParams",
    "X8VelocityPD",
    "X8VelocityPDParams",
]


def env_task(env):
    """The task (:class:`~iarc_gym.envs.task.Task`) under ``env`` (single, vector or SB3
    adapter), or None."""
    u = getattr(env, "unwrapped", env)
    return getattr(u, "task", None) or getattr(getattr(u, "venv", None), "task", None)


def _x8_task(env):
    """The X8Velocity-v0 task under ``env``, or None."""
    task = env_task(env)
    return task if task is not None and hasattr(task, "thrust_max") else None


class RandomPolicy:
    """Uniform random actions in [-1, 1] of the env's action width (3, or 4 on
    X8Velocity-v0) from a ``numpy`` generator seeded with ``seed`` (0 by default, so runs
    repeat; ``None`` for fresh entropy). On a discrete env (Mission7aMacro-v0) a uniform
    choice among the actions its ``action_masks()`` allows."""

    def __init__(self, env, seed: int | None = 0) -> None:
        self.rng = np.random.default_rng(seed)
        space = getattr(env, "single_action_space", None) or env.action_space
        if callable(space):  # a PettingZoo env: each agent's space
            space = space(env.possible_agents[0])
        self.n = int(space.n) if hasattr(space, "n") else None
        self.width = None if self.n is not None else int(space.shape[-1])
        self._masks = getattr(getattr(env, "unwrapped", env), "action_masks", None)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.n is None:
            shape = np.shape(obs)[:-1] + (self.width,)
            return self.rng.uniform(-1.0, 1.0, shape).astype(np.float32)
        lead = np.shape(obs)[:-1]
        rows = int(np.prod(lead))
        masks = (
            np.ones((rows, self.n), np.bool_)
            if self._masks is None
            else np.asarray(self._masks(), np.bool_).reshape(rows, self.n)
        )
        score = self.rng.random((rows, self.n)) * masks  # an allowed action scores > 0
        return np.argmax(score, axis=1).reshape(lead)


class HoverPolicy:
    """Climb to ``altitude`` m and hold position (on any env of the suite with a UAV); on
    X8Velocity-v0 (attitude actions) the hover action: level, hover thrust."""

    def __init__(self, env, altitude: float = 1.5) -> None:
        self.altitude = float(altitude)
        task = _x8_task(env)
        self._hover = None if task is None else task.hover_action.astype(np.float32)
        if self._hover is None:
            self.view = EnvView(env)

    def __call__(self, obs):
        if self._hover is not None:
            return np.broadcast_to(self._hover, np.shape(obs)[:-1] + (4,)).copy()
        obs = self.view.check(obs)
        z = self.view.value(obs, "uav_pos")[..., 2]
        vel = np.zeros(obs.shape[:-1] + (3,))
        vel[..., 2] = 1.5 * (self.altitude - z)
        return self.view.to_action(vel)


@dataclass(frozen=True)
class GreedyTouchParams:
    """Constants of :class:`GreedyTouchPolicy` (m, m/s, s, rad)."""

    cruise_altitude: float = 1.2
    cruise_speed: float = 3.0
    descend_radius: float = 0.25
    descend_speed: float = 1.5
    good_heading: float = np.pi / 4
    lead_time: float = 0.4
    obstacle_clearance: float = 1.6
    arena_inset: float = 0.6


class GreedyTouchPolicy:
    """The simple scripted herder.

    It picks the target in play nearest to the UAV among those not heading within
    ``good_heading`` of the green line (+y), flies above a point a little ahead of it at
    ``cruise_altitude``, and when within ``descend_radius`` horizontally descends onto its
    top plate; a target that spins after a touch sends the UAV back up. It pushes away
    from obstacles closer than ``obstacle_clearance`` and stays inside the arena. On
    Intercept-v0 it pursues the target (the ``pf`` guidance law).
    """

    def __init__(self, env, params: GreedyTouchParams | None = None) -> None:
        self.view = EnvView(env)
        self._pursuit = None
        if self.view.kind == INTERCEPT:
            from .laws import GuidancePolicy

            self._pursuit = GuidancePolicy(env, "pf")
            return
        self.rules = self.view.rules
        self.p = params or GreedyTouchParams()

    def __call__(self, obs):
        if self._pursuit is not None:
            return self._pursuit(obs)
        obs = self.view.check(obs)
        single = obs.ndim == 1
        obs2 = obs.reshape(-1, obs.shape[-1])
        p = self.p
        uav = self.view.value(obs2, "uav_pos")
        n = obs2.shape[0]
        vel = np.zeros((n, 3))
        _, have, tp, th, mode = select_target(self.view, obs2, uav[:, :2], p.good_heading)
        aim = tp + self.rules.target_speed * p.lead_time * th
        rel = aim - uav[:, :2]
        r = np.linalg.norm(rel, axis=1)
        speed = np.minimum(p.cruise_speed, 1.5 * r)
        vel[:, :2] = rel * (speed / np.maximum(r, 1e-9))[:, None]
        close = (r < p.descend_radius) & (mode <= 1)
        z_goal = np.where(close, 0.0, p.cruise_altitude)
        vel[:, 2] = np.where(close, -p.descend_speed, 1.5 * (z_goal - uav[:, 2]))
        # idle: hover over the centre
        idle = ~have
        vel[idle, :2] = -uav[idle, :2]
        vel[idle, 2] = 1.5 * (p.cruise_altitude - uav[idle, 2])
        # obstacles: push away horizontally
        off = uav[:, None, :2] - self.view.value(obs2, "obstacle_pos")
        od = np.linalg.norm(off, axis=-1)
        push = np.clip(p.obstacle_clearance - od, 0.0, None) / np.maximum(od, 1e-9)
        vel[:, :2] += 4.0 * (off * push[..., None]).sum(axis=1)
        # arena: stay inside
        lim = self.rules.half_size - p.arena_inset
        vel[:, :2] += 2.0 * (
            np.clip(-lim - uav[:, :2], 0, None) - np.clip(uav[:, :2] - lim, 0, None)
        )
        act = self.view.to_action(vel)
        return act[0] if single else act


@dataclass(frozen=True)
class X8VelocityPDParams:
    """Constants of :class:`X8VelocityPD`.

    Attributes:
        gain: velocity-error gain, 1/s (the commanded acceleration is ``gain * (v_ref -
            v)``, m/s^2).
        tilt_scale: the roll and pitch an action of 1 commands in X8Velocity-v0's
            attitude mode, rad (pi/8).
    """

    gain: float = 2.0
    tilt_scale: float = np.pi / 8


class X8VelocityPD:
    """A velocity loop for X8Velocity-v0's attitude actions (``action_mode="attitude"``).

    The commanded acceleration a = ``gain * (v_ref - v)`` (m/s^2, world frame) becomes a
    thrust ``m (g + a_z)`` and the roll and pitch that tilt it toward ``(a_x, a_y)``, by
    the small-angle inverse of the thrust direction (thesis eq. 2.9) turned into the
    body frame by the yaw: phi = (sin psi a_x - cos psi a_y) / (g + a_z), theta = (cos psi
    a_x + sin psi a_y) / (g + a_z). Yaw rate 0. It reads only the observation.
    """

    def __init__(self, env, params: X8VelocityPDParams | None = None) -> None:
        task = _x8_task(env)
        if task is None:
            u = getattr(env, "unwrapped", env)
            raise TypeError(f"x8_pd drives X8Velocity-v0; {type(u).__name__} is another env")
        if task.action_mode != "attitude":
            raise ValueError(f"x8_pd needs action_mode='attitude', got {task.action_mode!r}")
        self.layout, self.x8 = task.layout, task.params.plant
        self.thrust_max = float(task.thrust_max)
        self.p = params or X8VelocityPDParams()

    def __call__(self, obs):
        o = np.asarray(obs, np.float64)
        single = o.ndim == 1
        o = o.reshape(-1, o.shape[-1])
        lay, x8, p = self.layout, self.x8, self.p
        acc = p.gain * (lay.value(o, "v_ref") - lay.value(o, "vel"))
        yaw = lay.slice(o, "yaw")
        c, s = yaw[:, 0], yaw[:, 1]
        a_t = x8.gravity + acc[:, 2]
        a = np.zeros((len(o), 4), np.float32)
        a[:, 0] = np.clip((s * acc[:, 0] - c * acc[:, 1]) / a_t / p.tilt_scale, -1, 1)
        a[:, 1] = np.clip((c * acc[:, 0] + s * acc[:, 1]) / a_t / p.tilt_scale, -1, 1)
        a[:, 3] = np.clip(2 * x8.mass * a_t / self.thrust_max - 1, -1, 1)
        return a[0] if single else a
