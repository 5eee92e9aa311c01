"""The benchmark's rows: one dataclass per env's episode (Mission 7a, Intercept, a
Mission 7b match, an X8 flight), its columns in order (``*_FIELDS``: the CSV's), and
the building of a Mission 7a row from an episode's end (:mod:`iarc_gym.evaluation.run`
flies the episodes)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ..sim import Edge, Fault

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


def _row(
    policy: str, seed: int, info: dict, i: int, ws: dict, steps: int, lat: list, end: str
) -> EpisodeRow:
    """World ``i``'s finished Mission 7a episode as a row: its figures from the step's
    ``info`` and the referee's from its world state ``ws``; ``lat`` its decision
    latencies, s."""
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


def _latency(lat) -> tuple[float, float]:
    """(mean, 99th percentile) of the latencies ``lat`` (s), ms; zeros for none."""
    ms = np.asarray(lat) * 1e3
    return (float(ms.mean()), float(np.percentile(ms, 99))) if ms.size else (0.0, 0.0)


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


NO_UAV = "no_uav"
"""The reference "policy" of an arena without a UAV: the targets and obstacles alone, on
the same seeds (what the targets do by themselves)."""


def _no_uav_row(st, i: int, seed: int, steps: int) -> EpisodeRow:
    """World ``i``'s run without a UAV (:data:`NO_UAV`) as a row, from the world's state
    ``st`` after ``steps`` steps: no faults, touches, blocks or latencies."""
    out = (st.target_exit_edge[i] == int(Edge.NORTH)) & ~st.target_in_play[i]
    times = np.sort(st.target_exit_time[i][out])
    return EpisodeRow(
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
        time_to_4=float(times[SUCCESS_HERDED - 1]) if len(times) >= SUCCESS_HERDED else np.nan,
        time=round(float(st.time[i]), 6),
        steps=steps,
        end="terminated" if st.terminated[i] else "truncated",
        latency_mean_ms=0.0,
        latency_p99_ms=0.0,
        herded_times=";".join(f"{t:.1f}" for t in times),
    )
