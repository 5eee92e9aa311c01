"""Episodes into rows: each policy flies the same seeds in a batched vector env.

:func:`mission7a_episodes` runs one policy on Mission7a-v0 over a list of seeds, ``batch``
worlds at a time (world i of a batch starts from its seed exactly as a single env
would), and hands each finished episode to ``on_row`` as an :class:`EpisodeRow` as soon
as it ends. The policy reads observations only; the runner, not the policy, reads the
world state at the end of an episode for the figures a referee would give (faults by
kind, the times at which targets crossed the green line).

Decision latency is the wall time of the policy's call for a step divided by the number
of worlds it decided for (with ``batch=1``: the latency of one world's decision), ms.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, fields

import gymnasium as gym
import numpy as np

from ..sim import Edge, Fault

__all__ = ["EpisodeRow", "ROW_FIELDS", "mission7a_episodes"]

SUCCESS_HERDED = 4
"""The time-to figure of a row is the time at which this many targets were herded."""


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


def _row(policy: str, seed: int, info: dict, i: int, ws: dict, steps: int, lat: list,
         end: str) -> EpisodeRow:  # fmt: skip
    flags = int(ws["uav_fault_flags"])
    out = (ws["target_exit_edge"] == int(Edge.NORTH)) & ~ws["target_in_play"]
    times = np.sort(ws["target_exit_time"][out])
    lat_ms = np.asarray(lat) * 1e3
    return EpisodeRow(
        policy=policy, seed=int(seed), herded=int(info["herded"][i]), lost=int(info["lost"][i]),
        score=float(info["score"][i]), faults=int(info["faults"][i]),
        faults_obstacle=int(bool(flags & Fault.OBSTACLE)),
        faults_ceiling=int(bool(flags & Fault.CEILING)),
        faults_arena=int(bool(flags & Fault.OUT_OF_ARENA)), touches=int(info["touches"][i]),
        blocks=int(info["blocks"][i]),
        time_to_4=float(times[SUCCESS_HERDED - 1]) if len(times) >= SUCCESS_HERDED else np.nan,
        time=round(float(info["time"][i]), 6), steps=steps,
        end=end,
        latency_mean_ms=float(lat_ms.mean()) if lat_ms.size else 0.0,
        latency_p99_ms=float(np.percentile(lat_ms, 99)) if lat_ms.size else 0.0,
        herded_times=";".join(f"{t:.1f}" for t in times),
    )  # fmt: skip


def mission7a_episodes(policy: str, seeds: Iterable[int], *, rules=None, uav_model=None,
                       obs_mode: str = "truth", batch: int = 32,
                       on_row: Callable[[EpisodeRow], None] | None = None,
                       progress: Callable[[int], None] | None = None,
                       ) -> list[EpisodeRow]:  # fmt: skip
    """Run ``policy`` (a name of :func:`iarc_gym.agents.names`) for one episode per seed
    on Mission7a-v0, ``batch`` worlds at a time; returns the rows in seed order."""
    from .. import agents

    seeds = [int(s) for s in seeds]
    rows: list[EpisodeRow] = []
    for start in range(0, len(seeds), batch):
        chunk = seeds[start : start + batch]
        n = len(chunk)
        venv = gym.make_vec("iarc_gym/Mission7a-v0", num_envs=n,
                            vectorization_mode="vector_entry_point", rules=rules,
                            uav_model=uav_model, obs_mode=obs_mode)  # fmt: skip
        u = venv.unwrapped
        act = agents.make(policy, venv)
        obs, _ = venv.reset(seed=chunk)
        running = np.ones(n, np.bool_)
        steps = np.zeros(n, np.int64)
        lat: list[list[float]] = [[] for _ in range(n)]
        got: dict[int, EpisodeRow] = {}
        while running.any():
            t0 = time.perf_counter()
            a = act(obs)
            per_world = (time.perf_counter() - t0) / n
            obs, _, te, tr, info = venv.step(a)
            for i in np.flatnonzero(running):
                lat[i].append(per_world)
            steps[running] += 1
            for i in np.flatnonzero(running & (te | tr)):
                end = "terminated" if te[i] else "truncated"
                got[i] = r = _row(policy, chunk[i], info, i, u.world_state(int(i)),
                                  int(steps[i]), lat[i], end)  # fmt: skip
                running[i] = False
                if on_row is not None:
                    on_row(r)
                if progress is not None:
                    progress(1)
        venv.close()
        rows += [got[i] for i in range(n)]
    return rows
