"""The Mission 7b league: every policy against every other, on the same seeds, both sides.

    iarc-gym league --seed-set eval --seeds 20 --out baselines/mission7b/league

Each pair of policies plays each seed twice, once with each policy as ``uav_0``
(:func:`~iarc_gym.versus.run_versus`; a match is won by the higher score, equal scores
are a draw). The standings (docs/benchmark.md, "Mission 7b league") give each policy's
wins, draws and losses, its win rate (wins over matches) with a 95% Wilson score
interval, its mean score, herded targets and faults per match, and a rating on the Elo
scale fitted to every match at once by maximum likelihood (:func:`bradley_terry`), so
that it does not depend on the order in which the matches were played.

Writes ``OUT.md`` (the standings and the head-to-head records), ``OUT.csv`` (one row per
match) and ``OUT.json`` (settings, standings, records and matches).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "DEFAULT_POLICIES",
    "LeagueMatch",
    "Standing",
    "run_league",
    "standings",
    "bradley_terry",
    "wilson",
    "write_league",
]

DEFAULT_POLICIES = (
    "planner",
    "ppo_selfplay_7b",
    "rllib_selfplay_7b",
    "pfpn",
    "pfpn_safe",
    "greedy_touch",
    "hover",
)
"""The Mission 7b policies of the suite: the herding planner, the two shipped self-play
learners (residuals on the planner), the PF-PN guidance law with and without its safety
filter, and the two simple baselines (the other guidance laws play too, with
``--policies``)."""

DEFAULT_SEEDS = 20
"""Seeds per pair without ``--seeds`` (each played twice: 40 matches per pair)."""

Z95 = 1.959963984540054
"""The standard normal quantile of a two-sided 95% interval."""

ELO_SCALE = 400.0 / math.log(10.0)
"""Rating points per unit of log-strength: a lead of 400 points is odds of 10 to 1."""

ELO_MEAN = 1500.0
"""The mean rating of a league's policies."""

PRIOR_DRAWS = 1.0
"""Virtual drawn matches added to every pair before the rating fit: without them a policy
that never wins (or never loses) has no finite maximum-likelihood rating."""


@dataclass
class LeagueMatch:
    """One league match, from policy ``a``'s and policy ``b``'s points of view (``a``
    is the first of the pair in the league's order)."""

    a: str
    b: str
    seed: int
    a_side: str
    a_score: float
    b_score: float
    a_herded: int
    b_herded: int
    a_faults: int
    b_faults: int
    time: float
    winner: str  # a, b or draw


@dataclass
class Standing:
    """One policy's line of the standings."""

    policy: str
    matches: int
    wins: int
    draws: int
    losses: int
    win_rate: float
    win_rate_low: float
    win_rate_high: float
    mean_score: float
    mean_herded: float
    faults_per_match: float
    rating: float


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a proportion ``k`` of ``n`` (docs/benchmark.md):
    (p + z^2 / 2n +/- z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n), p = k / n;
    ``ValueError`` unless 0 <= k <= n and n >= 1."""
    if not (isinstance(n, (int, np.integer)) and isinstance(k, (int, np.integer))):
        raise TypeError(f"k and n must be ints, got {type(k).__name__}, {type(n).__name__}")
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k={k}, n={n}")
    p, z2 = k / n, z * z
    den = 1.0 + z2 / n
    mid = (p + z2 / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def bradley_terry(
    wins: np.ndarray, prior_draws: float = PRIOR_DRAWS, tol: float = 1e-12, max_iter: int = 100_000
) -> np.ndarray:
    """Ratings (Elo scale, mean :data:`ELO_MEAN`) of the Bradley-Terry model fitted by
    maximum likelihood to ``wins`` ((P, P): ``wins[i, j]`` the matches i won against j,
    a draw counted half to each), after ``prior_draws`` virtual draws per pair that has
    played (docs/benchmark.md, "Mission 7b league"). P(i beats j) = g_i / (g_i + g_j),
    rating = :data:`ELO_SCALE` ln g; the fit is Hunter's minorise-maximise iteration
    g_i <- W_i / sum_j n_ij / (g_i + g_j), which climbs the likelihood to its unique
    maximum, whatever the order of the matches."""
    w = np.asarray(wins, np.float64)
    if w.ndim != 2 or w.shape[0] != w.shape[1] or not np.all(np.isfinite(w)) or (w < 0).any():
        raise ValueError("wins must be a square array of finite counts >= 0")
    p = w.shape[0]
    played = (w + w.T) > 0
    np.fill_diagonal(played, False)
    w = w + 0.5 * prior_draws * played
    np.fill_diagonal(w, 0.0)
    n = w + w.T
    total = w.sum(axis=1)
    g = np.ones(p)
    for _ in range(max_iter):
        new = np.where(
            total > 0, total / np.maximum((n / (g[:, None] + g[None, :])).sum(1), 1e-300), 0.0
        )
        new /= math.exp(np.mean(np.log(np.maximum(new, 1e-300))))
        done = np.max(np.abs(np.log(np.maximum(new, 1e-300)) - np.log(g))) < tol
        g = new
        if done:
            break
    r = ELO_SCALE * np.log(np.maximum(g, 1e-300))
    return r - r.mean() + ELO_MEAN


def standings(policies: list[str], matches: list[LeagueMatch]) -> tuple[list[Standing], np.ndarray]:
    """The standings, best rating first, and the (P, P) record ``wins[i, j]`` (matches
    policy i won against j; draws as halves) in the order of ``policies``."""
    idx = {name: i for i, name in enumerate(policies)}
    p = len(policies)
    wins = np.zeros((p, p))
    rec = {
        name: {"w": 0, "d": 0, "l": 0, "score": [], "herded": [], "faults": []} for name in policies
    }
    for m in matches:
        i, j = idx[m.a], idx[m.b]
        for me, score, herded, faults in (
            (m.a, m.a_score, m.a_herded, m.a_faults),
            (m.b, m.b_score, m.b_herded, m.b_faults),
        ):
            rec[me]["score"].append(score)
            rec[me]["herded"].append(herded)
            rec[me]["faults"].append(faults)
        if m.winner == "draw":
            wins[i, j] += 0.5
            wins[j, i] += 0.5
            rec[m.a]["d"] += 1
            rec[m.b]["d"] += 1
        else:
            win, lose = (m.a, m.b) if m.winner == "a" else (m.b, m.a)
            wins[idx[win], idx[lose]] += 1.0
            rec[win]["w"] += 1
            rec[lose]["l"] += 1
    ratings = bradley_terry(wins)
    out = []
    for name in policies:
        r = rec[name]
        n = r["w"] + r["d"] + r["l"]
        if n == 0:
            continue
        lo, hi = wilson(r["w"], n)
        out.append(
            Standing(
                policy=name,
                matches=n,
                wins=r["w"],
                draws=r["d"],
                losses=r["l"],
                win_rate=r["w"] / n,
                win_rate_low=lo,
                win_rate_high=hi,
                mean_score=float(np.mean(r["score"])),
                mean_herded=float(np.mean(r["herded"])),
                faults_per_match=float(np.mean(r["faults"])),
                rating=float(ratings[idx[name]]),
            )
        )
    out.sort(key=lambda s: (-s.rating, s.policy))
    return out, wins


def run_league(
    policies: list[str],
    seeds: list[int],
    *,
    rules=None,
    uav_model=None,
    on_fault: str = "leave",
    parallel: int = 64,
    trust: bool = False,
    progress: bool = True,
    log=None,
) -> list[LeagueMatch]:
    """Every pair of ``policies`` (in their order: the first is ``a``) on every seed of
    ``seeds``, twice: ``a`` as ``uav_0``, then as ``uav_1``. ``log(text)`` gets a line per
    pair as it ends."""
    from ..versus import run_versus

    if len(set(policies)) != len(policies) or len(policies) < 2:
        raise ValueError(f"a league needs at least two different policies, got {policies}")
    twice = [s for s in seeds for _ in range(2)]  # match 2i: a as uav_0; 2i + 1: as uav_1
    out: list[LeagueMatch] = []
    for a, b in itertools.combinations(policies, 2):
        t0 = time.perf_counter()
        res = run_versus(
            a,
            b,
            seeds=twice,
            parallel=parallel,
            rules=rules,
            uav_model=uav_model,
            progress=progress,
            trust=trust,
            on_fault=on_fault,
        )
        for r in res:
            win = {"blue": "a", "red": "b"}.get(r.winner, "draw")
            out.append(
                LeagueMatch(
                    a=a,
                    b=b,
                    seed=r.seed,
                    a_side=r.blue_side,
                    a_score=r.blue_score,
                    b_score=r.red_score,
                    a_herded=r.blue_herded,
                    b_herded=r.red_herded,
                    a_faults=r.blue_faults,
                    b_faults=r.red_faults,
                    time=r.time,
                    winner=win,
                )
            )
        if log is not None:
            w = sum(r.winner == "blue" for r in res)
            lo = sum(r.winner == "red" for r in res)
            log(
                f"{a} vs {b}: {w}-{len(res) - w - lo}-{lo} (win-draw-loss of {a}), "
                f"{time.perf_counter() - t0:.0f} s"
            )
    return out


def _fmt_rate(s: Standing) -> str:
    return f"{s.win_rate:.2f} [{s.win_rate_low:.2f}, {s.win_rate_high:.2f}]"


def league_markdown(
    policies: list[str],
    table: list[Standing],
    wins: np.ndarray,
    matches: list[LeagueMatch],
    *,
    settings: dict,
) -> str:
    """The league's page: the standings, then each pair's record."""
    n_pairs = len(policies) * (len(policies) - 1) // 2
    lines = [
        "# Mission 7b league",
        "",
        f"Every policy against every other on the same {settings['seeds']['count']} seeds "
        f"({settings['seeds']['text']}), each seed played twice per pair, once with each "
        f"policy as `uav_0`: {len(matches)} matches ({n_pairs} pairs x "
        f"{2 * settings['seeds']['count']}). Rules `{settings['rules']}`, "
        f'`{settings["uav_model"]}` UAVs, `on_fault="{settings["on_fault"]}"`'
        + (
            " (a UAV that faults leaves the match with the score it had; the other plays on)"
            if settings["on_fault"] == "leave"
            else " (the first fault ends the match)"
        )
        + ". A match is won by the higher score, equal scores are a draw.",
        "",
        "Win rate: wins over matches, with its 95% Wilson interval. Rating: Bradley-Terry "
        "fitted by maximum likelihood to all matches at once (a draw counts half a win to "
        f"each, {PRIOR_DRAWS:g} virtual draw added per pair), on the Elo scale (400 points: "
        f"odds of 10 to 1), mean {ELO_MEAN:.0f}. Regenerate with `{settings['command']}`.",
        "",
        "| rank | policy | rating | matches | wins | draws | losses | win rate [95%] "
        "| mean score | herded | faults / match |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r, s in enumerate(table, 1):
        lines.append(
            f"| {r} | `{s.policy}` | {s.rating:.0f} | {s.matches} | {s.wins} | "
            f"{s.draws} | {s.losses} | {_fmt_rate(s)} | {s.mean_score:.0f} | "
            f"{s.mean_herded:.2f} | {s.faults_per_match:.2f} |"
        )
    if settings.get("skipped"):
        lines += [
            "",
            "Not in the league (they did not load here): "
            + "; ".join(f"`{k}` ({v})" for k, v in settings["skipped"].items())
            + ".",
        ]
    order = [s.policy for s in table]
    idx = {name: i for i, name in enumerate(policies)}
    lines += [
        "",
        "## Head to head",
        "",
        "Points of the row's policy against the column's (wins + draws / 2, of "
        f"{2 * settings['seeds']['count']} matches).",
        "",
        "| | " + " | ".join(f"`{p}`" for p in order) + " |",
        "| --- |" + " --- |" * len(order),
    ]
    for p in order:
        cells = []
        for q in order:
            cells.append("" if p == q else f"{wins[idx[p], idx[q]]:g}")
        lines.append(f"| `{p}` | " + " | ".join(cells) + " |")
    lines.append(f"\nWall time: {settings['wall_s']:.0f} s.")
    return "\n".join(lines) + "\n"


def write_league(
    prefix: str | Path, policies: list[str], matches: list[LeagueMatch], settings: dict
) -> list[Path]:
    """Write ``prefix.md``, ``prefix.csv`` (one row per match) and ``prefix.json``."""
    prefix = Path(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    table, wins = standings(policies, matches)
    md = prefix.with_suffix(".md")
    md.write_text(league_markdown(policies, table, wins, matches, settings=settings))
    cs = prefix.with_suffix(".csv")
    with cs.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[k for k in LeagueMatch.__dataclass_fields__])
        w.writeheader()
        for m in matches:
            w.writerow(asdict(m))
    js = prefix.with_suffix(".json")
    js.write_text(
        json.dumps(
            {
                "settings": settings,
                "policies": policies,
                "standings": [asdict(s) for s in table],
                "wins": wins.tolist(),
                "matches": [asdict(m) for m in matches],
            },
            indent=1,
        )
    )
    return [md, cs, js]


def add_parser(sub) -> None:
    """Add the ``league`` subcommand to an argparse subparsers object."""
    from ..checks import arg_count
    from ..multiagent.mission7b_v0 import ON_FAULT_MODES
    from ..rules import preset_names
    from ..seeds import arg_seed_set, parse_seed_set
    from ..versus import MAX_PARALLEL, arg_prefix

    g = sub.add_parser("league", help="every Mission 7b policy against every other")
    g.add_argument(
        "--policies",
        default=",".join(DEFAULT_POLICIES),
        help="comma-separated policy names (default: the suite's 7b policies)",
    )
    g.add_argument(
        "--seed-set",
        type=arg_seed_set,
        default=parse_seed_set("eval"),
        help="eval (default), dev or a range START:COUNT",
    )
    g.add_argument(
        "--seeds",
        type=arg_count(10_000),
        default=None,
        help=f"seeds of the set per pair, each played on both sides (default "
        f"{DEFAULT_SEEDS}; with a range START:COUNT, COUNT)",
    )
    g.add_argument("--rules", default="firmware", choices=preset_names())
    g.add_argument("--uav-model", default="kinematic")
    g.add_argument("--on-fault", choices=ON_FAULT_MODES, default="leave")
    g.add_argument(
        "--parallel", type=arg_count(MAX_PARALLEL), default=64, help="matches run at once"
    )
    g.add_argument(
        "--out", type=arg_prefix, default="league", help="output prefix for .md, .csv and .json"
    )
    g.add_argument("--quiet", action="store_true", help="no progress bars")
    g.add_argument(
        "--skip-missing",
        action="store_true",
        help="leave out a policy that does not load here (named in OUT.md) instead of stopping",
    )
    g.add_argument(
        "--trust-model",
        action="store_true",
        help="load model files that are not shipped (loading a .zip can run code)",
    )
    g.set_defaults(func=cmd_league)


def cmd_league(args) -> int:
    from .. import agents
    from ..checks import UsageError
    from ..versus import check_out_prefix, load_policy

    policies = [p.strip() for p in args.policies.split(",") if p.strip()]
    if len(set(policies)) != len(policies):
        raise UsageError(f"--policies names a policy twice: {args.policies}")
    sset = args.seed_set
    n = args.seeds or (DEFAULT_SEEDS if sset.named else sset.size)
    if n > sset.size:
        raise UsageError(
            f"--seeds {n} is more than the {sset.size} seeds of --seed-set {sset.name}"
        )
    try:
        check_out_prefix(args.out)
    except ValueError as e:
        raise UsageError(str(e)) from None
    skipped: dict[str, str] = {}
    for p in policies:
        try:
            load_policy(p, args.rules, 0.1, args.uav_model, trust=args.trust_model)
        except (ValueError, TypeError, ImportError) as e:
            if not args.skip_missing or p not in agents.names():
                raise UsageError(f"policy {p}: {e}") from None
            skipped[p] = str(e).splitlines()[0]
    playing = [p for p in policies if p not in skipped]
    if len(playing) < 2:
        raise UsageError(f"a league needs at least two policies that load, got {playing}")
    seeds = sset.seeds(n)
    t0 = time.perf_counter()
    matches = run_league(
        playing,
        seeds,
        rules=args.rules,
        uav_model=args.uav_model,
        on_fault=args.on_fault,
        parallel=args.parallel,
        trust=args.trust_model,
        progress=not args.quiet,
        log=lambda s: print(s, flush=True),
    )
    command = (
        f"iarc-gym league --seed-set {sset.name} --seeds {n} --rules {args.rules} "
        f"--uav-model {args.uav_model} --on-fault {args.on_fault} --out {args.out}"
    )
    if args.policies != ",".join(DEFAULT_POLICIES):
        command += f" --policies {args.policies}"
    settings = {
        "seeds": sset.describe(n),
        "rules": args.rules,
        "uav_model": args.uav_model,
        "on_fault": args.on_fault,
        "skipped": skipped,
        "command": command,
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    for p in write_league(args.out, playing, matches, settings):
        print(f"wrote {p}")
    table, _ = standings(playing, matches)
    for r, s in enumerate(table, 1):
        print(
            f"{r:2d} {s.policy:20s} {s.rating:6.0f}  {s.wins}-{s.draws}-{s.losses}  "
            f"{_fmt_rate(s)}  score {s.mean_score:.0f}",
            file=sys.stdout,
        )
    return 0
