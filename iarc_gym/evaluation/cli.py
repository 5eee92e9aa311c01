"""``iarc-gym benchmark``: policies on the same evaluation seeds, rows, summary, plots.

    iarc-gym benchmark --policies hover,greedy_touch,pfpn --episodes 100 --seed-set eval \\
        --out results/bench [--rules firmware] [--uav-model kinematic] [--obs-mode truth]

Writes ``OUT/episodes.csv`` (one row per episode, :data:`~iarc_gym.evaluation.run.ROW_FIELDS`,
appended as episodes finish), ``OUT/summary.json``, ``OUT/summary.md`` (means with 95%
intervals, paired differences against ``--baseline``, default the first policy) and the
plots ``OUT/score.png`` and ``OUT/herded.png``. ``OUT`` is checked before anything runs;
a rerun with the same settings skips the episodes already in ``episodes.csv`` (resume),
and one with other settings is refused. Bad arguments end with a one-line message and
exit status 2.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

__all__ = ["add_parser", "cmd_benchmark", "UsageError"]

ENVS = ("Mission7a-v0", "Intercept-v0", "mission7b_v0", "X8Velocity-v0", "Mission7aMacro-v0")


class UsageError(Exception):
    """A bad argument of a command: printed as one line, exit status 2."""


def add_parser(sub) -> None:
    """Add the ``benchmark`` subcommand to an argparse subparsers object."""
    from ..rules import preset_names

    b = sub.add_parser("benchmark", help="rank policies on the evaluation seeds")
    b.add_argument(
        "--policies",
        required=True,
        help="comma-separated policy names (or model files, with --trust-model)",
    )
    b.add_argument("--trust-model", action="store_true",
                   help="load model files that are not shipped policies; a Stable-Baselines3 "
                   ".zip holds pickled objects that can run code: only files you "
                   "trust")  # fmt: skip
    b.add_argument("--episodes", type=int, default=100, help="episodes (seeds) per policy")
    b.add_argument("--seed-set", default="eval", help="named seed set (eval, dev)")
    b.add_argument("--out", required=True, help="output folder")
    b.add_argument("--env", default="Mission7a-v0", choices=ENVS)
    b.add_argument("--rules", default="firmware", choices=preset_names())
    b.add_argument("--uav-model", default="kinematic")
    b.add_argument("--obs-mode", default="truth", choices=["truth", "perception"])
    b.add_argument("--opponent", default="pfpn",
                   help="mission7b_v0 only: the policy every one plays against")  # fmt: skip
    b.add_argument(
        "--layout",
        default="random",
        help="Intercept-v0 only: its layout (random: the Monte Carlo field)",
    )
    b.add_argument("--baseline", default=None, help="policy the others are compared with")
    b.add_argument("--batch", type=int, default=32, help="worlds stepped at once")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=cmd_benchmark)


def _settings(args) -> dict:
    out = {"env": args.env, "seed_set": args.seed_set, "uav_model": args.uav_model,
           "obs_mode": args.obs_mode}  # fmt: skip
    if args.env == "Intercept-v0":
        out["layout"] = args.layout
    else:
        out["rules"] = args.rules
    if args.env == "mission7b_v0":
        out["opponent"] = args.opponent
        del out["obs_mode"]
    if args.env == "X8Velocity-v0":
        out = {"env": args.env, "seed_set": args.seed_set}
    return out


def _check(args) -> tuple[list[str], list[int], Path]:
    from .. import agents
    from ..vehicle import uav_model_names
    from .run import NO_UAV
    from .seeds import seed_set

    policies = [p for p in args.policies.split(",") if p]
    valid = agents.names() + ([NO_UAV] if args.env == "Mission7a-v0" else [])
    files = [p for p in policies if p not in valid and p.endswith(".zip") and Path(p).is_file()]
    if files and not args.trust_model:
        from ..agents.learned import TRUST_HINT

        raise UsageError(f"refusing to load {files[0]}: {TRUST_HINT}")
    unknown = [p for p in policies if p not in valid and p not in files]
    if not policies or unknown:
        raise UsageError(f"unknown policy {', '.join(unknown) or '(none)'}; valid policies: "
                         f"{', '.join(valid)}")  # fmt: skip
    if args.baseline is not None and args.baseline not in policies:
        raise UsageError(f"--baseline {args.baseline} is not among --policies")
    if args.uav_model not in uav_model_names():
        raise UsageError(f"unknown --uav-model {args.uav_model}; valid: "
                         f"{', '.join(uav_model_names())}")  # fmt: skip
    if args.env == "mission7b_v0" and args.opponent not in agents.names():
        raise UsageError(f"unknown --opponent {args.opponent}; valid policies: "
                         f"{', '.join(agents.names())}")  # fmt: skip
    if args.env == "X8Velocity-v0" and (args.obs_mode != "truth" or args.uav_model != "kinematic"
                                        or args.rules != "firmware"):  # fmt: skip
        raise UsageError("X8Velocity-v0 flies the X8 itself: no --rules, --uav-model or --obs-mode")
    if args.env in ("mission7b_v0", "Mission7aMacro-v0") and args.obs_mode != "truth":
        raise UsageError(f"{args.env} is benchmarked with obs_mode truth")
    if args.env == "Intercept-v0":
        from ..sim.intercept import LAYOUTS

        if args.layout not in LAYOUTS:
            raise UsageError(f"unknown --layout {args.layout}; valid: {', '.join(LAYOUTS)}")
    if not 1 <= args.batch <= 4096:
        raise UsageError(f"--batch must be in [1, 4096], got {args.batch}")
    try:
        seeds = seed_set(args.seed_set, args.episodes)
    except ValueError as e:
        raise UsageError(str(e)) from None
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UsageError(f"cannot write to --out {out}: {e.strerror or e}") from None
    cfg = out / "config.json"
    if cfg.exists():
        try:
            old = json.loads(cfg.read_text())
        except (OSError, ValueError):
            raise UsageError(f"{cfg} is not a benchmark's settings file") from None
        if old != _settings(args):
            raise UsageError(f"{out} holds a benchmark with other settings ({old}); "
                             "use another --out")  # fmt: skip
    return policies, seeds, out


def _fields(env: str) -> list[str]:
    from .run import INTERCEPT_ROW_FIELDS, MATCH_ROW_FIELDS, ROW_FIELDS, X8_ROW_FIELDS

    return {"Intercept-v0": INTERCEPT_ROW_FIELDS, "mission7b_v0": MATCH_ROW_FIELDS,
            "X8Velocity-v0": X8_ROW_FIELDS}.get(env, ROW_FIELDS)  # fmt: skip


def _read_rows(path: Path, fields: list[str]) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != fields:
            raise UsageError(f"{path} has other columns than a benchmark's; use another --out")
        return list(reader)


def _runner(args):
    """(episodes(policy, seeds, **kw), summarize kwargs, markdown formatter, plotter) of
    ``args.env``."""
    from ..rules import get_rules
    from . import run, summary

    if args.env == "mission7b_v0":

        def episodes(p, seeds, **kw):
            return run.mission7b_matches(
                p,
                args.opponent,
                seeds,
                rules=args.rules,
                uav_model=args.uav_model,
                batch=args.batch,
                trust=args.trust_model,
                **kw,
            )

        stats = dict(metrics=summary.MATCH_METRICS, paired=("win", "score", "herded"))
        return episodes, stats, summary.format_match_markdown, lambda rows, out: []
    if args.env == "X8Velocity-v0":

        def episodes(p, seeds, **kw):
            return run.x8_episodes(p, seeds, batch=args.batch, trust=args.trust_model, **kw)

        stats = dict(metrics=summary.X8_METRICS, paired=("hover_drift", "step_error"))
        return episodes, stats, summary.format_x8_markdown, lambda rows, out: []
    if args.env == "Intercept-v0":

        def episodes(p, seeds, **kw):
            return run.intercept_episodes(
                p,
                seeds,
                layout=args.layout,
                uav_model=args.uav_model,
                obs_mode=args.obs_mode,
                batch=args.batch,
                trust=args.trust_model,
                **kw,
            )

        stats = dict(metrics=summary.INTERCEPT_METRICS, paired=("success", "time_to_contact"))
        return episodes, stats, summary.format_intercept_markdown, summary.plot_intercept

    def episodes(p, seeds, **kw):
        return run.mission7a_episodes(
            p,
            seeds,
            rules=args.rules,
            uav_model=args.uav_model,
            obs_mode=args.obs_mode,
            batch=args.batch,
            trust=args.trust_model,
            env_id=f"iarc_gym/{args.env}",
            **kw,
        )

    limit = get_rules(args.rules).time_limit
    return episodes, {}, summary.format_markdown, lambda rows, out: summary.plot(rows, out, limit)
    # fmt: skip


def _title(args) -> str:
    if args.env == "X8Velocity-v0":
        return "X8Velocity-v0, attitude actions: settle 3 s, hover hold 10 s, a 1 m/s step 5 s"
    if args.env == "mission7b_v0":
        return f"mission7b_v0 against {args.opponent}, rules {args.rules}, {args.uav_model}"
    what = f"layout {args.layout}" if args.env == "Intercept-v0" else f"rules {args.rules}"
    return f"{args.env}, {what}, {args.uav_model}, {args.obs_mode}"


def cmd_benchmark(args) -> int:
    try:
        policies, seeds, out = _check(args)
        fields = _fields(args.env)
        done_rows = _read_rows(out / "episodes.csv", fields)
    except UsageError as e:
        print(f"iarc-gym benchmark: error: {e}", file=sys.stderr)
        return 2
    from tqdm import tqdm

    from .summary import summarize, write_summary

    episodes, stats, fmt, plot = _runner(args)
    (out / "config.json").write_text(json.dumps(_settings(args), indent=2) + "\n")
    done = {(r["policy"], int(r["seed"])) for r in done_rows}
    todo = {p: [s for s in seeds if (p, s) not in done] for p in policies}
    if args.env == "mission7b_v0":  # a policy's matches replay whole: sides go by index
        todo = {p: (seeds if t else []) for p, t in todo.items()}
    total = sum(len(v) for v in todo.values())
    path = out / "episodes.csv"
    new = not path.exists()
    with path.open("a", newline="") as f, tqdm(total=total, desc="benchmark", unit="episode",
                                                 disable=args.quiet) as bar:  # fmt: skip
        writer = csv.DictWriter(f, fieldnames=fields)
        if new:
            writer.writeheader()

        def on_row(row):
            writer.writerow(row.as_dict())
            f.flush()

        for p in policies:
            if todo[p]:
                bar.set_postfix_str(p)
                try:
                    episodes(p, todo[p], on_row=on_row, progress=bar.update)
                except (TypeError, ValueError) as e:  # a policy for another env
                    bar.close()
                    print(f"iarc-gym benchmark: error: {p}: {e}", file=sys.stderr)
                    return 2
    wanted = set(seeds)
    rows = [r for r in _read_rows(path, fields) if r["policy"] in policies
            and int(r["seed"]) in wanted]  # fmt: skip
    summary = summarize(rows, baseline=args.baseline or policies[0], **stats)
    summary["settings"] = _settings(args)
    files = write_summary(summary, out, _title(args), fmt) + plot(rows, out)
    if not args.quiet:
        print((out / "summary.md").read_text())
    print(f"wrote {path} and {', '.join(p.name for p in files)} in {out}")
    return 0
