"""Episodes into rows: each policy flies the same seeds in a batched vector env.

:func:`mission7a_episodes` runs one policy on Mission7a-v0 over a list of seeds, ``batch``
worlds at a time (world i of a batch starts from its seed exactly as a single env
would), and hands each finished episode to ``on_row`` as an :class:`EpisodeRow` as soon
as it ends. The policy reads observations only; the runner, not the policy, reads the
world state at the end of an episode for the figures a referee would give (faults by
kind, the times at which targets crossed the green line).

Decision latency is the wall time of the policy's call for a step divided by the number
of worlds it decided for (with ``batch=1``: the latency of one world's decision), ms.

``progress`` is called with episodes done, in fractions: while a batch runs, each world
running is credited the share of its time limit it has flown (at most every
:data:`PROGRESS_INTERVAL` s), and an episode that ends gets the rest of its 1. A bar
fed by it moves steadily even though the worlds of a batch tend to end together.
"""

from __future__ import annotations

import time
import typing
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, fields

import gymnasium as gym
import numpy as np

from ..envs.ladder import rung_names
from ..sim import Edge, Fault

__all__ = [
    "EpisodeJob",
    "JOB_ENVS",
    "EpisodeRow",
    "InterceptRow",
    "MatchRow",
    "ROW_FIELDS",
    "INTERCEPT_ROW_FIELDS",
    "MATCH_ROW_FIELDS",
    "X8_ROW_FIELDS",
    "X8Protocol",
    "X8Row",
    "mission7a_episodes",
    "intercept_episodes",
    "mission7b_matches",
    "x8_episodes",
]

SUCCESS_HERDED = 4
"""The time-to figure of a row is the time at which this many targets were herded."""


PROGRESS_INTERVAL = 0.25
"""The most often, s, that a running batch credits its fractions of episodes."""


class _Credit:
    """Progress in fractions of episodes for the ``n`` worlds of a batch (module
    docstring): ``horizon`` is the steps of a whole episode (None: credit whole episodes
    only, at their ends)."""

    def __init__(self, progress, n: int, horizon: int | None) -> None:
        self.progress, self.horizon = progress, horizon
        self.given = np.zeros(n)
        self.next = time.monotonic() + PROGRESS_INTERVAL

    def step(self, steps: np.ndarray, running: np.ndarray) -> None:
        """Credit the running worlds for ``steps`` (n,) steps flown."""
        if self.progress is None or self.horizon is None or time.monotonic() < self.next:
            return
        self.next = time.monotonic() + PROGRESS_INTERVAL
        share = np.where(running, np.minimum(steps / self.horizon, 0.99), self.given)
        gain = float((share - self.given).sum())
        self.given = share
        if gain > 0.0:
            self.progress(gain)

    def end(self, i: int) -> None:
        """World ``i``'s episode ended: the rest of its 1."""
        if self.progress is not None:
            self.progress(1.0 - float(self.given[i]))
            self.given[i] = 1.0


def _horizon(u) -> int | None:
    """Steps of a whole episode of env ``u`` (its rules' or parameters' ``time_limit``
    over its ``dt``), or None when it does not say."""
    limit = getattr(getattr(u, "rules", None), "time_limit", None)
    if limit is None:
        limit = getattr(getattr(u, "params", None), "time_limit", None)
    dt = getattr(u, "dt", None)
    if not isinstance(limit, int | float) or not isinstance(dt, int | float) or dt <= 0:
        return None
    return max(1, int(round(limit / dt)))


@dataclass(frozen=True)
class EpisodeRow:
    """One episode of one policy (SI units; times in s, latencies in ms).

    ``faults_<kind>`` is 1 when a fault of that kind happened (``Fault``); ``time_to_4``
    is the time of the fourth target out through the green line (NaN when fewer);
    ``herded_times`` the times of every target out through it, ';'-separated.
    """

    policy: str
    seed: int
    herded: int
    lost: int
    score: float
    faults: int
    faults_obstacle: int
    faults_ceiling: int
    faults_arena: int
    touches: int
    blocks: int
    time_to_4: float
    time: float
    steps: int
    end: str
    latency_mean_ms: float
    latency_p99_ms: float
    herded_times: str

    def as_dict(self) -> dict:
        return asdict(self)


ROW_FIELDS = [f.name for f in fields(EpisodeRow)]
"""The columns of ``episodes.csv``, in order."""


def _row(
    policy: str, seed: int, info: dict, i: int, ws: dict, steps: int, lat: list, end: str
) -> EpisodeRow:
    flags = int(ws["uav_fault_flags"])
    out = (ws["target_exit_edge"] == int(Edge.NORTH)) & ~ws["target_in_play"]
    times = np.sort(ws["target_exit_time"][out])
    mean, p99 = _latency(lat)
    return EpisodeRow(
        policy=policy,
        seed=int(seed),
        herded=int(info["herded"][i]),
        lost=int(info["lost"][i]),
        score=float(info["score"][i]),
        faults=int(info["faults"][i]),
        faults_obstacle=int(bool(flags & Fault.OBSTACLE)),
        faults_ceiling=int(bool(flags & Fault.CEILING)),
        faults_arena=int(bool(flags & Fault.OUT_OF_ARENA)),
        touches=int(info["touches"][i]),
        blocks=int(info["blocks"][i]),
        time_to_4=float(times[SUCCESS_HERDED - 1]) if len(times) >= SUCCESS_HERDED else np.nan,
        time=round(float(info["time"][i]), 6),
        steps=steps,
        end=end,
        latency_mean_ms=mean,
        latency_p99_ms=p99,
        herded_times=";".join(f"{t:.1f}" for t in times),
    )


NO_UAV_DT = 0.1
"""The step of the arena without a UAV, s (Mission7a-v0's default)."""

NO_UAV = "no_uav"
"""The reference "policy" of an arena without a UAV: the targets and obstacles alone, on
the same seeds (what the targets do by themselves)."""


def no_uav_episodes(
    seeds: Iterable[int],
    *,
    rules=None,
    batch: int = 32,
    on_row: Callable[[EpisodeRow], None] | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[EpisodeRow]:
    """One 600 s run per seed of the world with no UAV (:data:`NO_UAV`), seeded as
    Mission7a-v0 seeds its world (the same targets' noise and the same pole heights)."""
    from gymnasium.utils import seeding

    from ..rules import get_rules
    from ..sim import World

    ru = get_rules(rules)
    seeds = [int(s) for s in seeds]
    rows: list[EpisodeRow] = []
    for start in range(0, len(seeds), batch):
        chunk = seeds[start : start + batch]
        w = World(len(chunk), 0, ru, uav_radius=0.3)
        w.reset(rngs=[seeding.np_random(s)[0] for s in chunk])
        steps = 0
        credit = _Credit(progress, len(chunk), int(round(ru.time_limit / NO_UAV_DT)))
        while not w.done.all():
            w.step(NO_UAV_DT)
            steps += 1
            credit.step(np.full(len(chunk), steps), ~w.done)
        st = w.state
        for i, seed in enumerate(chunk):
            out = (st.target_exit_edge[i] == int(Edge.NORTH)) & ~st.target_in_play[i]
            times = np.sort(st.target_exit_time[i][out])
            r = EpisodeRow(
                policy=NO_UAV,
                seed=seed,
                herded=int(st.herded[i, 0]),
                lost=int(st.lost[i, 0]),
                score=float(st.score[i, 0]),
                faults=0,
                faults_obstacle=0,
                faults_ceiling=0,
                faults_arena=0,
                touches=0,
                blocks=0,
                time_to_4=float(times[SUCCESS_HERDED - 1])
                if len(times) >= SUCCESS_HERDED
                else np.nan,
                time=round(float(st.time[i]), 6),
                steps=steps,
                end="terminated" if st.terminated[i] else "truncated",
                latency_mean_ms=0.0,
                latency_p99_ms=0.0,
                herded_times=";".join(f"{t:.1f}" for t in times),
            )
            rows.append(r)
            if on_row is not None:
                on_row(r)
            credit.end(i)
    return rows


def mission7a_episodes(
    policy: str,
    seeds: Iterable[int],
    *,
    rules=None,
    uav_model=None,
    obs_mode: str = "truth",
    batch: int = 32,
    on_row: Callable[[EpisodeRow], None] | None = None,
    progress: Callable[[float], None] | None = None,
    trust: bool = False,
    env_id: str = "iarc_gym/Mission7a-v0",
) -> list[EpisodeRow]:
    """Run ``policy`` (a name of :func:`iarc_gym.agents.names`) for one episode per seed
    on Mission7a-v0, ``batch`` worlds at a time; returns the rows in seed order.
    :data:`NO_UAV` runs the arena without a UAV instead. ``env_id``
    ``"iarc_gym/Mission7aMacro-v0"`` runs a macro-action policy on the same worlds (a seed
    makes the same arena in both; latencies are then per decision); a rung of the ladder
    (``"iarc_gym/Mission7a-Herd1-v0"``, :mod:`iarc_gym.envs.ladder`) runs its level, with
    ``rules`` as the base of its changes (:data:`NO_UAV` too, on Mission7a-v0's rungs)."""
    from ..envs.ladder import base_id, rung

    if policy == NO_UAV:
        if base_id(env_id) != "iarc_gym/Mission7a-v0":
            raise ValueError(f"{NO_UAV} runs on Mission7a-v0 and its rungs, not {env_id}")
        if env_id != "iarc_gym/Mission7a-v0":
            rules = rung(env_id).rules(rules)
        return no_uav_episodes(seeds, rules=rules, batch=batch, on_row=on_row, progress=progress)

    def make_row(seed, info, i, u, *, steps, lat, end):
        return _row(policy, seed, info, i, u.world_state(int(i)), steps, lat, end)

    kw = dict(rules=rules, uav_model=uav_model)
    if base_id(env_id) == "iarc_gym/Mission7a-v0":
        kw["obs_mode"] = obs_mode
    elif obs_mode != "truth":
        raise ValueError(f"{env_id} is benchmarked with obs_mode truth")
    return _run(env_id, policy, seeds, make_row, batch, on_row, progress, trust, **kw)


@dataclass(frozen=True)
class InterceptRow:
    """One Intercept-v0 episode of one policy (SI units; latencies in ms).

    ``success`` is 1 for a rendezvous; ``outcome`` the
    :class:`~iarc_gym.sim.intercept.Outcome` name; ``time_to_contact`` is NaN without a
    target contact; ``min_clearance`` the smallest gap to an obstacle's surface (inf
    without obstacles).
    """

    policy: str
    seed: int
    success: int
    outcome: str
    time_to_contact: float
    path_length: float
    min_clearance: float
    time: float
    steps: int
    latency_mean_ms: float
    latency_p99_ms: float

    def as_dict(self) -> dict:
        return asdict(self)


INTERCEPT_ROW_FIELDS = [f.name for f in fields(InterceptRow)]


OBS_KWARGS = ("obs_frame",)
"""The env keywords of a learned policy's card that the benchmark's worlds take for it:
they change what the policy observes, never the world, its rules or its scoring."""


def policy_obs_kwargs(policy: str, trust: bool = False) -> dict:
    """:data:`OBS_KWARGS` of the card of the learned policy ``policy`` (a shipped name, or
    with ``trust`` a model file), so that a policy trained with ``obs_frame="relative"``
    is benchmarked in that frame on the same arenas; {} for a scripted policy."""
    from pathlib import Path

    from ..agents import learned

    if policy in learned.shipped_names():
        card = learned.shipped_card(policy)
    elif trust and Path(policy).is_file():
        card = learned._card_of(Path(policy))[0] or {}
    else:
        return {}
    env_kw = card.get("env_kwargs") or {}
    return {k: env_kw[k] for k in OBS_KWARGS if k in env_kw}


def _run(
    env_id: str,
    policy: str,
    seeds,
    make_row,
    batch: int,
    on_row,
    progress,
    trust: bool = False,
    **kw,
):
    """One episode per seed of ``policy`` on ``env_id``, ``batch`` worlds at a time; each
    finished episode becomes
    ``make_row(seed, info, i, venv, steps=steps, lat=latencies, end=end)``.
    ``policy`` may be a model file (``.zip``) when ``trust`` is true."""
    from .. import agents

    pkw = {"trust": True} if trust and policy not in agents.names() else {}
    kw = {**kw, **policy_obs_kwargs(policy, trust)}
    seeds = [int(s) for s in seeds]
    rows: list = []
    for start in range(0, len(seeds), batch):
        chunk = seeds[start : start + batch]
        n = len(chunk)
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
        act = agents.make(policy, venv, **pkw)
        obs, _ = venv.reset(seed=chunk)
        running = np.ones(n, np.bool_)
        steps = np.zeros(n, np.int64)
        credit = _Credit(progress, n, _horizon(venv.unwrapped))
        lat: list[float] = []  # per step; world i ran the first steps[i] of them
        got: dict[int, object] = {}
        while running.any():
            t0 = time.perf_counter()
            a = act(obs)
            per_world = (time.perf_counter() - t0) / n
            obs, _, te, tr, info = venv.step(a)
            lat.append(per_world)
            steps[running] += 1
            credit.step(steps, running)
            for i in np.flatnonzero(running & (te | tr)):
                end = "terminated" if te[i] else "truncated"
                got[i] = r = make_row(
                    chunk[i],
                    info,
                    i,
                    venv.unwrapped,
                    steps=int(steps[i]),
                    lat=lat[: steps[i]],
                    end=end,
                )
                running[i] = False
                if on_row is not None:
                    on_row(r)
                credit.end(i)
        venv.close()
        rows += [got[i] for i in range(n)]
    return rows


def _latency(lat) -> tuple[float, float]:
    ms = np.asarray(lat) * 1e3
    return (float(ms.mean()), float(np.percentile(ms, 99))) if ms.size else (0.0, 0.0)


def intercept_episodes(
    policy: str,
    seeds: Iterable[int],
    *,
    layout: str = "random",
    uav_model=None,
    obs_mode: str = "truth",
    batch: int = 32,
    on_row: Callable[[InterceptRow], None] | None = None,
    progress: Callable[[float], None] | None = None,
    trust: bool = False,
) -> list[InterceptRow]:
    """Run ``policy`` for one Intercept-v0 episode per seed (``layout``, random target
    motion with ``"random"``); returns the rows in seed order."""
    from ..sim.intercept import Outcome

    def make_row(seed, info, i, u, *, steps, lat, end):
        mean, p99 = _latency(lat)
        ttc = float(info["time_to_contact"][i])
        return InterceptRow(
            policy=policy,
            seed=int(seed),
            success=int(bool(info["is_success"][i])),
            outcome=Outcome(int(info["outcome"][i])).name.lower(),
            time_to_contact=ttc if np.isfinite(ttc) else np.nan,
            path_length=round(float(info["path_length"][i]), 6),
            min_clearance=float(info["min_clearance"][i]),
            time=round(float(info["time"][i]), 6),
            steps=steps,
            latency_mean_ms=mean,
            latency_p99_ms=p99,
        )

    kw = dict(layout=layout, uav_model=uav_model, obs_mode=obs_mode)
    if layout == "random":
        kw["target_motion"] = "random"
    return _run(
        "iarc_gym/Intercept-v0", policy, seeds, make_row, batch, on_row, progress, trust, **kw
    )


@dataclass(frozen=True)
class MatchRow:
    """One Mission 7b match of ``policy`` against ``opponent`` (sides swapped from match
    to match): ``result`` win, loss or draw by score; ``side`` the policy's agent."""

    policy: str
    opponent: str
    seed: int
    side: str
    result: str
    win: int
    score: float
    opponent_score: float
    herded: int
    lost: int
    faults: int
    opponent_faults: int
    time: float

    def as_dict(self) -> dict:
        return asdict(self)


MATCH_ROW_FIELDS = [f.name for f in fields(MatchRow)]


def mission7b_matches(
    policy: str,
    opponent: str,
    seeds: list[int],
    *,
    rules=None,
    uav_model=None,
    batch: int = 32,
    on_row: Callable[[MatchRow], None] | None = None,
    progress: Callable[[float], None] | None = None,
    trust: bool = False,
    first_match: int = 0,
) -> list[MatchRow]:
    """``policy`` against ``opponent`` in Mission 7b, one match per seed of the
    consecutive ``seeds``, ``batch`` matches at once (:func:`iarc_gym.versus.run_versus`);
    ``seeds[0]`` is match ``first_match`` of the series (the sides alternate by match)."""
    from ..versus import run_versus

    if seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError("mission7b_matches plays consecutive seeds")
    rows: list[MatchRow] = []

    def on_result(m):
        r = MatchRow(
            policy=policy,
            opponent=opponent,
            seed=m.seed,
            side=m.blue_side,
            result={"blue": "win", "red": "loss"}.get(m.winner, "draw"),
            win=int(m.winner == "blue"),
            score=m.blue_score,
            opponent_score=m.red_score,
            herded=m.blue_herded,
            lost=m.blue_lost,
            faults=m.blue_faults,
            opponent_faults=m.red_faults,
            time=round(m.time, 6),
        )
        rows.append(r)
        if on_row is not None:
            on_row(r)
        if progress is not None:
            progress(1)

    run_versus(
        policy,
        opponent,
        len(seeds),
        seed=seeds[0],
        parallel=batch,
        rules=rules,
        uav_model=uav_model,
        progress=False,
        on_result=on_result,
        trust=trust,
        first_match=first_match,
    )
    return rows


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


@dataclass(frozen=True)
class X8Row:
    """One X8Velocity-v0 flight of :class:`X8Protocol` (m, s, m/s; latencies in ms).

    ``hover_drift`` is the largest distance from the position at the end of ``settle``
    during ``hold`` (``hover_drift_xy`` and ``hover_drift_z`` its parts); ``rise_time``
    the time from 10% to 90% of the step's speed; ``overshoot`` the peak x speed over the
    step's speed, minus 1; ``step_error`` the mean speed error over the step's ``tail``;
    ``failed`` 1 when the flight ended early (tilt, crash, out of the box).
    """

    policy: str
    seed: int
    failed: int
    hover_drift: float
    hover_drift_xy: float
    hover_drift_z: float
    rise_time: float
    overshoot: float
    step_error: float
    latency_mean_ms: float
    latency_p99_ms: float

    def as_dict(self) -> dict:
        return asdict(self)


X8_ROW_FIELDS = [f.name for f in fields(X8Row)]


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
        n = len(chunk)
        venv = X8VelocityVectorEnv(num_envs=n, episode_seconds=total + 1.0)
        task = venv.task
        act = agents.make(policy, venv, **pkw)
        venv.reset(seed=chunk)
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
            task.set_actions(a)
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
        venv.close()
        vx, err = np.array(vx), np.array(err).mean(axis=0)
        mean, p99 = _latency(lat)
        for i, seed in enumerate(chunk):
            v = vx[:, i] / pr.step_speed
            lo, hi = np.argmax(v >= 0.1), np.argmax(v >= 0.9)
            rise = (hi - lo) * dt if (v >= 0.9).any() and (v >= 0.1).any() else np.nan
            failed = not alive[i]
            nan = np.nan
            r = X8Row(
                policy=policy,
                seed=seed,
                failed=int(failed),
                hover_drift=nan if failed else float(drift[i, 2]),
                hover_drift_xy=nan if failed else float(drift[i, 0]),
                hover_drift_z=nan if failed else float(drift[i, 1]),
                rise_time=nan if failed else float(rise),
                overshoot=nan if failed else float(v.max() - 1.0),
                step_error=nan if failed else float(err[i]),
                latency_mean_ms=mean,
                latency_p99_ms=p99,
            )
            rows.append(r)
            if on_row is not None:
                on_row(r)
            if progress is not None:
                progress(1)
    return rows


@dataclass(frozen=True)
class EpisodeJob:
    """The benchmark's settings as a picklable function of a piece of work: called with a
    policy, its seeds and the episode index of the first seed in its seed set, it runs one
    episode per seed on ``env`` (:func:`mission7a_episodes`, :func:`intercept_episodes`,
    :func:`mission7b_matches` against ``opponent``, :func:`x8_episodes`) and returns the
    rows as dicts of the env's columns (:data:`ROW_FIELDS` and its kin), in seed order.

    The rows of a seed depend on the settings and the seed only (never on the process
    that runs them), except the ``latency_*`` columns: wall-time measurements.
    """

    env: str = "Mission7a-v0"
    rules: str | None = None
    uav_model: str | None = None
    obs_mode: str = "truth"
    opponent: str = "pfpn"
    layout: str = "random"
    batch: int = 32
    trust: bool = False

    def __post_init__(self) -> None:
        if self.env not in JOB_ENVS:
            raise ValueError(f"unknown env {self.env!r}; valid: {', '.join(JOB_ENVS)}")
        if isinstance(self.batch, bool) or not isinstance(self.batch, int) or self.batch < 1:
            raise ValueError(f"batch must be an int >= 1, got {self.batch!r}")

    @property
    def row_class(self) -> type:
        """The dataclass of this env's rows."""
        return {"Intercept-v0": InterceptRow, "mission7b_v0": MatchRow, "X8Velocity-v0": X8Row}.get(
            self.env, EpisodeRow
        )

    @property
    def fields(self) -> list[str]:
        """The columns of this env's rows."""
        return [f.name for f in fields(self.row_class)]

    @property
    def types(self) -> dict[str, type]:
        """Each column's type (``int``, ``float`` or ``str``)."""
        return typing.get_type_hints(self.row_class)

    def __call__(
        self,
        policy: str,
        seeds: list[int],
        first_index: int = 0,
        progress: Callable[[float], None] | None = None,
    ) -> list[dict]:
        try:
            return self._rows(policy, [int(s) for s in seeds], first_index, progress)
        except (TypeError, ValueError) as e:  # a policy for another env: say which
            raise type(e)(f"{policy}: {e}") from e

    def _rows(self, policy, seeds, first_index, progress) -> list[dict]:
        kw = dict(batch=self.batch, trust=self.trust, progress=progress)
        if self.env == "mission7b_v0":
            rows = mission7b_matches(
                policy,
                self.opponent,
                seeds,
                rules=self.rules,
                uav_model=self.uav_model,
                first_match=first_index,
                **kw,
            )
        elif self.env == "X8Velocity-v0":
            rows = x8_episodes(policy, seeds, **kw)
        elif self.env == "Intercept-v0":
            rows = intercept_episodes(
                policy,
                seeds,
                layout=self.layout,
                uav_model=self.uav_model,
                obs_mode=self.obs_mode,
                **kw,
            )
        else:
            rows = mission7a_episodes(
                policy,
                seeds,
                rules=self.rules,
                uav_model=self.uav_model,
                obs_mode=self.obs_mode,
                env_id=f"iarc_gym/{self.env}",
                **kw,
            )
        return [r.as_dict() for r in rows]


JOB_ENVS = (
    "Mission7a-v0",
    "Intercept-v0",
    "mission7b_v0",
    "X8Velocity-v0",
    "Mission7aMacro-v0",
    *rung_names(),
)
"""The envs an :class:`EpisodeJob` runs (the ladder's rungs as their family's env)."""
