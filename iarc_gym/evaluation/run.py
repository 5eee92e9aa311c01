"""Episodes into rows: each policy flies the same seeds in a batched vector env (the
rows: :mod:`iarc_gym.evaluation.rows`; the X8 flights: :mod:`iarc_gym.evaluation.x8`).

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
from dataclasses import dataclass, fields

import gymnasium as gym
import numpy as np

from ..envs.ladder import rung_names
from .rows import (  # noqa: F401  (the rows, importable from here as before)
    INTERCEPT_ROW_FIELDS,
    MATCH_ROW_FIELDS,
    NO_UAV,
    ROW_FIELDS,
    SUCCESS_HERDED,
    X8_ROW_FIELDS,
    EpisodeRow,
    InterceptRow,
    MatchRow,
    X8Row,
    _latency,
    _no_uav_row,
    _row,
)
from .x8 import X8Protocol, x8_episodes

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


NO_UAV_DT = 0.1
"""The step of the arena without a UAV, s (Mission7a-v0's default)."""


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
            r = _no_uav_row(st, i, seed, steps)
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
