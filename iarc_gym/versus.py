"""Head-to-head Mission 7b matches between two policies: ``iarc-gym versus``.

    iarc-gym versus --blue pfpn --red greedy_touch --episodes 100 --out results/versus

Blue plays ``uav_0`` in even-numbered matches and ``uav_1`` in odd ones, so each policy
plays each side half of the time; match i is seeded with ``seed + i`` (``--seed``, default
0), or with the i-th seed of ``--seed-set`` (``eval``, ``dev`` or ``START:COUNT``, as the
benchmark's: :mod:`iarc_gym.seeds`). The matches run
in batches over one batched world. A policy is any scripted policy name
(``iarc_gym.agents.names()``, the shipped learned ones included) or the path of a saved
Stable-Baselines3 model (``.zip``, with ``--trust-model``: loading one can run code);
a model trained on Mission7a-v0 (115 inputs) reads the first 115 values of the Mission 7b
observation, which are Mission7a's layout in the agent's own frame.

A match is won by the side with the higher score; equal scores are a draw. A UAV that
faults leaves the match and keeps its score while the other plays on (``--on-fault
leave``, the default; ``end``: the first fault ends the match for both; docs/rules.md,
"UAV faults").
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .checks import SEED_MAX, UsageError, arg_count, check_int, check_seed
from .multiagent.mission7b_v0 import AGENTS, ON_FAULT_MODES, Mission7bMatches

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
    from . import agents
    from .agents.learned import LearnedPolicy
    from .multiagent.mission7b_v0 import Mission7bParallelEnv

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
    if isinstance(first_match, bool) or not isinstance(first_match, int) or first_match < 0:
        raise ValueError(f"first_match must be an int >= 0, got {first_match!r}")
    if seeds is not None:
        seeds = [check_seed(s) for s in seeds]
        if None in seeds:
            raise TypeError("seeds must be ints >= 0, got None")
        episodes = len(seeds)
    episodes = check_int("episodes", episodes, 1, MAX_MATCHES)
    parallel = check_int("parallel", parallel, 1, MAX_PARALLEL)
    if check_seed(seed) is None:
        raise TypeError("seed must be an int >= 0, got None")
    if seeds is None:
        seeds = [seed + i for i in range(episodes)]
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
        s = m.batch.state
        for i in range(n):
            b = int(blue_side[i])
            r = 1 - b
            bs, rs = float(s.score[i, b]), float(s.score[i, r])
            results.append(
                MatchResult(
                    match=first_match + start + i,
                    seed=seeds[start + i],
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
            )
            if on_result is not None:
                on_result(results[-1])
    bar.close()
    return results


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


def arg_prefix(text: str) -> str:
    """An argparse ``type`` for ``--out``: the prefix of PREFIX.json and PREFIX.csv, not
    empty and not a folder."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a file prefix, got an empty string")
    if os.path.isdir(text) or text.endswith(("/", os.sep)):
        raise argparse.ArgumentTypeError(
            f"{text} is a folder; give a file prefix such as {os.path.join(text, 'versus')}"
        )
    return text


def add_parser(sub) -> None:
    """Add the ``versus`` subcommand to an argparse subparsers object."""
    from .rules import preset_names

    v = sub.add_parser("versus", help="play two policies head to head in Mission 7b")
    v.add_argument("--blue", required=True, help="policy name or SB3 model path")
    v.add_argument("--red", required=True, help="policy name or SB3 model path")
    from .seeds import arg_seed_set

    v.add_argument(
        "--episodes",
        type=arg_count(MAX_MATCHES),
        default=None,
        help=f"matches (default {DEFAULT_MATCHES}; with --seed-set START:COUNT, COUNT)",
    )
    seeds = v.add_mutually_exclusive_group()
    seeds.add_argument(
        "--seed",
        type=arg_count(SEED_MAX, low=0),
        default=None,
        help="match i plays seed SEED + i (default 0)",
    )
    seeds.add_argument(
        "--seed-set",
        type=arg_seed_set,
        default=None,
        help="match i plays the i-th seed of eval, dev or a range START:COUNT",
    )
    v.add_argument(
        "--parallel", type=arg_count(MAX_PARALLEL), default=64, help="matches run at once"
    )
    v.add_argument("--rules", default="firmware", choices=preset_names())
    v.add_argument("--uav-model", default="kinematic")
    v.add_argument(
        "--out", type=arg_prefix, default="versus", help="output prefix for .json and .csv"
    )
    v.add_argument(
        "--on-fault",
        choices=ON_FAULT_MODES,
        default="leave",
        help="leave: a UAV that faults leaves and the other plays on (default); "
        "end: the first fault ends the match",
    )
    v.add_argument("--quiet", action="store_true", help="no progress bar")
    v.add_argument(
        "--trust-model",
        action="store_true",
        help="load a model file that is not shipped (loading a .zip can run code)",
    )
    v.set_defaults(func=cmd_versus)


def check_out_prefix(prefix: str | Path) -> None:
    """``ValueError`` unless ``prefix.json`` and ``prefix.csv`` can be written (checked
    before any match is played)."""
    prefix = Path(prefix)
    try:
        prefix.parent.mkdir(parents=True, exist_ok=True)
        probe = prefix.with_suffix(".write-test")
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"cannot write --out {prefix}: {e.strerror or e}") from None


def _seeds(args) -> tuple[int, int, dict]:
    """(first seed, matches, the seeds described) of ``--seed`` or ``--seed-set``;
    :class:`~iarc_gym.checks.UsageError` for more matches than seeds."""
    sset = args.seed_set
    if sset is not None:
        n = args.episodes or (DEFAULT_MATCHES if sset.named else sset.size)
        if n > sset.size:
            raise UsageError(
                f"--episodes {n} is more than the {sset.size} seeds of --seed-set {sset.name}"
            )
        return sset.first, n, sset.describe(n)
    seed, n = args.seed or 0, args.episodes or DEFAULT_MATCHES
    if seed + n - 1 > SEED_MAX:
        raise UsageError(f"--seed {seed} with --episodes {n} goes past the last seed {SEED_MAX}")
    text = f"--seed {seed}: seeds {seed:,} to {seed + n - 1:,}"
    return seed, n, {"name": None, "first": seed, "last": seed + n - 1, "count": n, "text": text}


def cmd_versus(args) -> int:
    seed, n, described = _seeds(args)
    try:
        check_out_prefix(args.out)
        for spec in (args.blue, args.red):
            load_policy(spec, args.rules, 0.1, args.uav_model, trust=args.trust_model)
    except (ValueError, TypeError, ImportError) as e:
        print(f"iarc-gym versus: error: {e}", file=sys.stderr)
        return 2
    results = run_versus(
        args.blue,
        args.red,
        n,
        seed=seed,
        parallel=args.parallel,
        rules=args.rules,
        uav_model=args.uav_model,
        progress=not args.quiet,
        trust=args.trust_model,
        on_fault=args.on_fault,
    )
    summary = summarize(results)
    summary["seeds"] = described
    print(format_summary(args.blue, args.red, summary))
    for p in write_results(results, summary, args.out):
        print(f"wrote {p}")
    return 0
