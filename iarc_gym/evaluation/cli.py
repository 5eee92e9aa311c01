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

ENVS = ("Mission7a-v0", "Intercept-v0")


class UsageError(Exception):
    """A bad argument of a command: printed as one line, exit status 2."""


def add_parser(sub) -> None:
    """Add the ``benchmark`` subcommand to an argparse subparsers object."""
    from ..rules import preset_names

    b = sub.add_parser("benchmark", help="rank policies on the evaluation seeds")
    b.add_argument("--policies", required=True, help="comma-separated policy names")
    b.add_argument("--episodes", type=int, default=100, help="episodes (seeds) per policy")
    b.add_argument("--seed-set", default="eval", help="named seed set (eval, dev)")
    b.add_argument("--out", required=True, help="output folder")
    b.add_argument("--env", default="Mission7a-v0", choices=ENVS)
    b.add_argument("--rules", default="firmware", choices=preset_names())
    b.add_argument("--uav-model", default="kinematic")
    b.add_argument("--obs-mode", default="truth", choices=["truth", "perception"])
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
    return out


def _check(args) -> tuple[list[str], list[int], Path]:
    from .. import agents
    from ..vehicle import uav_model_names
    from .seeds import seed_set

    policies = [p for p in args.policies.split(",") if p]
    unknown = [p for p in policies if p not in agents.names()]
    if not policies or unknown:
        raise UsageError(f"unknown policy {', '.join(unknown) or '(none)'}; valid policies: "
                         f"{', '.join(agents.names())}")  # fmt: skip
    if args.baseline is not None and args.baseline not in policies:
        raise UsageError(f"--baseline {args.baseline} is not among --policies")
    if args.uav_model not in uav_model_names():
        raise UsageError(f"unknown --uav-model {args.uav_model}; valid: "
                         f"{', '.join(uav_model_names())}")  # fmt: skip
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
    from .run import INTERCEPT_ROW_FIELDS, ROW_FIELDS

    return INTERCEPT_ROW_FIELDS if env == "Intercept-v0" else ROW_FIELDS


def _read_rows(path: Path, fields: list[str]) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != fields:
            raise UsageError(f"{path} has other columns than a benchmark's; use another --out")
        return list(reader)


def cmd_benchmark(args) -> int:
    try:
        policies, seeds, out = _check(args)
        done_rows = _read_rows(out / "episodes.csv", _fields(args.env))
    except UsageError as e:
        print(f"iarc-gym benchmark: error: {e}", file=sys.stderr)
        return 2
    from tqdm import tqdm

    from ..rules import get_rules
    from .run import intercept_episodes, mission7a_episodes
    from .summary import (
        INTERCEPT_METRICS,
        format_intercept_markdown,
        plot,
        plot_intercept,
        summarize,  # fmt: skip
        write_summary,
    )

    fields = _fields(args.env)
    if args.env == "Intercept-v0":

        def episodes(p, seeds, **kw):
            return intercept_episodes(
                p,
                seeds,
                layout=args.layout,
                uav_model=args.uav_model,
                obs_mode=args.obs_mode,
                batch=args.batch,
                **kw,
            )
    else:

        def episodes(p, seeds, **kw):
            return mission7a_episodes(
                p,
                seeds,
                rules=args.rules,
                uav_model=args.uav_model,
                obs_mode=args.obs_mode,
                batch=args.batch,
                **kw,
            )
    # fmt: skip

    (out / "config.json").write_text(json.dumps(_settings(args), indent=2) + "\n")
    done = {(r["policy"], int(r["seed"])) for r in done_rows}
    todo = {p: [s for s in seeds if (p, s) not in done] for p in policies}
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
                episodes(p, todo[p], on_row=on_row, progress=bar.update)
    wanted = set(seeds)
    rows = [r for r in _read_rows(path, fields) if r["policy"] in policies
            and int(r["seed"]) in wanted]  # fmt: skip
    base = args.baseline or policies[0]
    if args.env == "Intercept-v0":
        summary = summarize(rows, baseline=base, metrics=INTERCEPT_METRICS,
                            paired=("success", "time_to_contact"))  # fmt: skip
        summary["settings"] = _settings(args)
        title = f"{args.env}, layout {args.layout}, {args.uav_model}, {args.obs_mode}"
        files = write_summary(summary, out, title, format_intercept_markdown)
        files += plot_intercept(rows, out)
    else:
        summary = summarize(rows, baseline=base)
        summary["settings"] = _settings(args)
        title = f"{args.env}, rules {args.rules}, {args.uav_model}, {args.obs_mode}"
        files = write_summary(summary, out, title)
        files += plot(rows, out, get_rules(args.rules).time_limit)
    if not args.quiet:
        print((out / "summary.md").read_text())
    print(f"wrote {path} and {', '.join(p.name for p in files)} in {out}")
    return 0
