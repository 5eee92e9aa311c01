"""The X8Velocity-v0 benchmark: every policy flies the same protocol
(:class:`X8Protocol`: settle, hover hold, a speed step) from the same seeds, into
:class:`~iarc_gym.evaluation.rows.X8Row` rows (docs/x8.md)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from ..checks import check_actions
from .rows import X8Row, _latency


@dataclass(frozen=True)
class X8Protocol:
    """The X8Velocity-v0 benchmark's flight, the same for every policy and seed.

    From the env's disturbed start (its seed), the setpoint is zero for ``settle`` s, then
    zero for ``hold`` s (the hover hold: how far the X8 drifts from where it was), then a
    step of ``step_speed`` m/s along world x for ``step`` s. Times in s.
    """

    settle: float = 3.0
    hold: float = 10.0
    step: float = 5.0
    step_speed: float = 1.0
    tail: float = 2.0
    """the step's last seconds over which its steady error is averaged."""


def x8_episodes(
    policy: str,
    seeds: Iterable[int],
    *,
    protocol: X8Protocol | None = None,
    batch: int = 32,
    on_row: Callable[[X8Row], None] | None = None,
    progress: Callable[[float], None] | None = None,
    trust: bool = False,
) -> list[X8Row]:
    """Fly ``policy`` through :class:`X8Protocol` on X8Velocity-v0 (attitude actions),
    one flight per seed, ``batch`` at a time; the setpoint is the protocol's, written
    into the task before every observation. Returns the rows in seed order."""
    from .. import agents
    from ..envs.x8_velocity import X8VelocityVectorEnv

    pr = protocol or X8Protocol()
    seeds = [int(s) for s in seeds]
    pkw = {"trust": True} if trust and policy not in agents.names() else {}
    rows: list[X8Row] = []
    total = pr.settle + pr.hold + pr.step
    for start in range(0, len(seeds), batch):
        chunk = seeds[start : start + batch]
        venv = X8VelocityVectorEnv(num_envs=len(chunk), episode_seconds=total + 1.0)
        act = agents.make(policy, venv, **pkw)
        venv.reset(seed=chunk)
        dt = venv.task.dt
        flown = _fly(venv.task, act, pr)
        venv.close()
        for i, seed in enumerate(chunk):
            r = _x8_row(policy, seed, i, pr, dt, flown)
            rows.append(r)
            if on_row is not None:
                on_row(r)
            if progress is not None:
                progress(1)
    return rows


def _fly(task, act, pr: X8Protocol) -> dict:
    """Fly the worlds of ``task`` through the protocol ``pr`` with the batched policy
    ``act``: whether each is still flying (``alive``), its largest hover drift (xy, z,
    3d, m), its x speeds over the step and its mean speed error over the step's tail
    (m/s), and the (mean, 99th percentile) per-world latency of a decision (ms)."""
    n = len(task.pos)
    total = pr.settle + pr.hold + pr.step
    dt, steps = task.dt, int(round(total / task.dt))
    alive = np.ones(n, np.bool_)
    anchor = task.pos.copy()
    drift = np.zeros((n, 3))  # xy, z, 3d
    vx, err, lat = [], [], []
    for k in range(steps):
        t = k * dt
        task.v_ref[:] = 0.0
        if t >= pr.settle + pr.hold - 1e-9:
            task.v_ref[:, 0] = pr.step_speed
        task.next_setpoint[:] = task.time + task.setpoint_period  # no draws
        obs = task.observe()
        t0 = time.perf_counter()
        a = act(obs)
        lat.append((time.perf_counter() - t0) / n)
        # the policy's output, checked as a face checks it: the task takes checked actions
        task.set_actions(check_actions(a, (n, *task.action_space.shape), "the policy's actions"))
        task.step(alive)
        alive &= ~task.terminated()
        t1 = t + dt
        if abs(t1 - pr.settle) < dt / 2:
            anchor = task.pos.copy()
        if pr.settle < t1 <= pr.settle + pr.hold + 1e-9:
            d = task.pos - anchor
            drift[:, 0] = np.maximum(drift[:, 0], np.hypot(d[:, 0], d[:, 1]))
            drift[:, 1] = np.maximum(drift[:, 1], np.abs(d[:, 2]))
            drift[:, 2] = np.maximum(drift[:, 2], np.linalg.norm(d, axis=1))
        if t1 > pr.settle + pr.hold + 1e-9:
            vx.append(task.vel[:, 0].copy())
            if t1 > total - pr.tail - 1e-9:
                err.append(np.linalg.norm(task.vel - task.v_ref, axis=1))
    return dict(
        alive=alive,
        drift=drift,
        vx=np.array(vx),
        err=np.array(err).mean(axis=0),
        latency=_latency(lat),
    )


def _x8_row(policy: str, seed: int, i: int, pr: X8Protocol, dt: float, flown: dict) -> X8Row:
    """World ``i``'s flight of :func:`_fly` as a row (NaN figures for a failed one)."""
    mean, p99 = flown["latency"]
    v = flown["vx"][:, i] / pr.step_speed
    lo, hi = np.argmax(v >= 0.1), np.argmax(v >= 0.9)
    rise = (hi - lo) * dt if (v >= 0.9).any() and (v >= 0.1).any() else np.nan
    failed = not flown["alive"][i]
    drift, nan = flown["drift"], np.nan
    return X8Row(
        policy=policy,
        seed=seed,
        failed=int(failed),
        hover_drift=nan if failed else float(drift[i, 2]),
        hover_drift_xy=nan if failed else float(drift[i, 0]),
        hover_drift_z=nan if failed else float(drift[i, 1]),
        rise_time=nan if failed else float(rise),
        overshoot=nan if failed else float(v.max() - 1.0),
        step_error=nan if failed else float(flown["err"][i]),
        latency_mean_ms=mean,
        latency_p99_ms=p99,
    )
