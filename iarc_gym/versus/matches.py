"""Mission 7b matches of two policies, sides swapped: the library of ``iarc-gym versus``
(:mod:`iarc_gym.versus`)."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..checks import check_int, check_seed
from ..multiagent.mission7b_v0 import AGENTS, ON_FAULT_MODES, Mission7bMatches

__all__ = ["MatchResult", "load_policy", "run_versus", "summarize"]

DEFAULT_MATCHES = 10
"""Matches without ``--episodes`` (with ``--seed-set START:COUNT``: COUNT)."""

MAX_MATCHES = 100_000
"""The most matches of one series (the size of a seed set)."""

MAX_PARALLEL = 4096
"""The most matches run at once."""


@dataclass
class MatchResult:
    """One match, from blue's and red's points of view."""

    match: int
    seed: int
    blue_side: str
    blue_score: float
    red_score: float
    blue_herded: int
    red_herded: int
    blue_lost: int
    red_lost: int
    blue_faults: int
    red_faults: int
    time: float
    winner: str


def load_policy(
    spec: str,
    rules=None,
    dt: float = 0.1,
    uav_model=None,
    *,
    trust: bool = False,
    algo: str | None = None,
) -> Callable[[np.ndarray], np.ndarray]:
    """A batched policy ``obs (n, 121) -> actions (n, 3)`` from a policy name (scripted or
    shipped) or a model file; a file that is not shipped needs ``trust=True``, and its
    algorithm comes from its card or ``algo`` (:mod:`iarc_gym.agents.learned`)."""
    from .. import agents
    from ..agents.learned import LearnedPolicy
    from ..multiagent.mission7b_v0 import Mission7bParallelEnv

    if spec in agents.names() or Path(spec).is_file():
        # policies read the 7b observation through its layout: Mission7a's fields, and the
        # opponent's (the planner keeps clear of it); a model trained on Mission7a-v0
        # reads the first 115 values
        proxy = Mission7bParallelEnv(rules=rules, dt=dt, uav_model=uav_model)
        if spec in agents.names():
            policy = agents.make(spec, proxy)
        else:
            policy = LearnedPolicy(proxy, spec, trust=trust, algo=algo)
        return lambda obs: np.asarray(policy(obs), np.float32).reshape(-1, 3)
    raise ValueError(
        f"unknown policy {spec!r}: not a policy name ({', '.join(agents.names())}) nor a model file"
    )


def run_versus(
    blue: str,
    red: str,
    episodes: int = 10,
    *,
    seed: int = 0,
    parallel: int = 64,
    rules=None,
    dt: float = 0.1,
    uav_model=None,
    progress: bool = True,
    on_result=None,
    trust: bool = False,
    first_match: int = 0,
    seeds: list[int] | None = None,
    on_fault: str = "leave",
) -> list[MatchResult]:
    """Play ``episodes`` matches of ``blue`` against ``red`` (module docstring): match i
    on seed ``seed + i`` (or ``seeds[i]``, when given: then ``len(seeds)`` matches), blue
    as ``uav_0`` when ``first_match + i`` is even (so a series cut into pieces keeps its
    sides); ``on_fault`` is the matches' (:data:`~iarc_gym.multiagent.mission7b_v0.
    ON_FAULT_MODES`); ``on_result`` gets each :class:`MatchResult` as its batch of
    matches ends."""
    seeds = _series_seeds(episodes, seed, seeds, first_match)
    episodes = len(seeds)
    parallel = check_int("parallel", parallel, 1, MAX_PARALLEL)
    if on_fault not in ON_FAULT_MODES:  # before any policy loads
        raise ValueError(f"on_fault must be one of {ON_FAULT_MODES}, got {on_fault!r}")
    # one policy object per side and seat: a policy with memory keeps one per world
    pol = {
        (who, k): load_policy(spec, rules, dt, uav_model, trust=trust)
        for who, spec in (("blue", blue), ("red", red))
        for k in range(len(AGENTS))
    }

    from tqdm import tqdm

    results: list[MatchResult] = []
    bar = tqdm(total=episodes, desc=f"{blue} vs {red}", unit="match", disable=not progress)
    for start in range(0, episodes, parallel):
        n = min(parallel, episodes - start)
        m = Mission7bMatches(n, rules=rules, dt=dt, uav_model=uav_model, on_fault=on_fault)
        for i in range(n):
            m.seed(i, seeds[start + i])
        m.reset()
        blue_side = (first_match + start + np.arange(n)) % 2  # 0: blue is uav_0
        _play(m, pol, blue_side, bar)
        for i in range(n):
            results.append(
                _result(
                    m.batch.state, i, int(blue_side[i]), first_match + start + i, seeds[start + i]
                )
            )
            if on_result is not None:
                on_result(results[-1])
    bar.close()
    return results


def _series_seeds(episodes, seed, seeds, first_match) -> list[int]:
    """The checked seeds of a series: ``seeds``, or ``episodes`` consecutive ones from
    ``seed``; ``ValueError`` or ``TypeError`` naming a bad argument."""
    if isinstance(first_match, bool) or not isinstance(first_match, int) or first_match < 0:
        raise ValueError(f"first_match must be an int >= 0, got {first_match!r}")
    if seeds is not None:
        seeds = [check_seed(s) for s in seeds]
        if None in seeds:
            raise TypeError("seeds must be ints >= 0, got None")
        episodes = len(seeds)
    episodes = check_int("episodes", episodes, 1, MAX_MATCHES)
    if check_seed(seed) is None:
        raise TypeError("seed must be an int >= 0, got None")
    return seeds if seeds is not None else [seed + i for i in range(episodes)]


def _play(m: Mission7bMatches, pol: dict, blue_side: np.ndarray, bar) -> None:
    """Step the batch of matches ``m`` until every match ended, each seat's action from
    ``pol[side, seat]`` (blue in seat ``blue_side[i]`` of match i); ``bar`` counts the
    matches that end."""
    n = len(blue_side)
    done = np.zeros(n, np.bool_)
    while not done.all():
        obs = m.observe()
        acts = {a: np.zeros((n, 3)) for a in AGENTS}
        for k, a in enumerate(AGENTS):
            is_blue = blue_side == k
            for who, sel in (("blue", is_blue), ("red", ~is_blue)):
                idx = np.flatnonzero(sel & ~done)
                if idx.size:
                    acts[a][idx] = pol[who, k](obs[k, idx])
        m.set_actions(acts)
        m.step()
        now = m.terminated() | m.truncated()
        bar.update(int((now & ~done).sum()))
        done = now


def _result(s, i: int, b: int, match: int, seed: int) -> MatchResult:
    """World ``i``'s match of the batch state ``s`` with blue in seat ``b``."""
    r = 1 - b
    bs, rs = float(s.score[i, b]), float(s.score[i, r])
    return MatchResult(
        match=match,
        seed=seed,
        blue_side=AGENTS[b],
        blue_score=bs,
        red_score=rs,
        blue_herded=int(s.herded[i, b]),
        red_herded=int(s.herded[i, r]),
        blue_lost=int(s.lost[i, b]),
        red_lost=int(s.lost[i, r]),
        blue_faults=int(s.uav_faults[i, b]),
        red_faults=int(s.uav_faults[i, r]),
        time=float(s.time[i]),
        winner="blue" if bs > rs else "red" if rs > bs else "draw",
    )


def summarize(results: list[MatchResult]) -> dict:
    """Wins, losses, draws and per-side means from blue's point of view."""
    n = len(results)
    out: dict = {"episodes": n}
    out["blue_wins"] = sum(r.winner == "blue" for r in results)
    out["red_wins"] = sum(r.winner == "red" for r in results)
    out["draws"] = sum(r.winner == "draw" for r in results)
    for who in ("blue", "red"):
        for key in ("score", "herded", "lost", "faults"):
            out[f"{who}_mean_{key}"] = float(np.mean([getattr(r, f"{who}_{key}") for r in results]))
    for side in AGENTS:
        sub = [r for r in results if r.blue_side == side]
        if sub:
            out[f"blue_as_{side}_mean_score"] = float(np.mean([r.blue_score for r in sub]))
            out[f"blue_as_{side}_mean_herded"] = float(np.mean([r.blue_herded for r in sub]))
    return out


def write_results(results: list[MatchResult], summary: dict, prefix: str | Path) -> list[Path]:
    """Write ``prefix.json`` (summary and matches) and ``prefix.csv`` (one row per match)."""
    prefix = Path(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    js = prefix.with_suffix(".json")
    js.write_text(
        json.dumps({"summary": summary, "matches": [asdict(r) for r in results]}, indent=2)
    )
    cs = prefix.with_suffix(".csv")
    with cs.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(asdict(results[0])))
        w.writeheader()
        for r in results:
            w.writerow(asdict(r))
    return [js, cs]


def format_summary(blue: str, red: str, s: dict) -> str:
    seeds = s.get("seeds")
    on = f" on seed set {seeds['text']}" if seeds else ""
    lines = [
        f"{s['episodes']} matches, sides swapped every match{on}",
        f"  blue ({blue}): {s['blue_wins']} wins   red ({red}): {s['red_wins']} wins   "
        f"draws: {s['draws']}",
        f"  {'':6s} {'mean score':>11s} {'herded':>7s} {'lost':>6s} {'faults':>7s}",
    ]
    for who, name in (("blue", blue), ("red", red)):
        lines.append(
            f"  {who:6s} {s[f'{who}_mean_score']:11.1f} {s[f'{who}_mean_herded']:7.2f} "
            f"{s[f'{who}_mean_lost']:6.2f} {s[f'{who}_mean_faults']:7.2f}  ({name})"
        )
    for side in AGENTS:
        if f"blue_as_{side}_mean_score" in s:
            lines.append(
                f"  blue as {side}: mean score {s[f'blue_as_{side}_mean_score']:.1f}, "
                f"herded {s[f'blue_as_{side}_mean_herded']:.2f}"
            )
    return "\n".join(lines)
