"""``iarc-gym benchmark``: policies on the same evaluation seeds, rows, summary, plots.

    iarc-gym benchmark --policies hover,greedy_touch,pfpn --episodes 100 --seed-set eval \\
        --out results/bench [--rules firmware] [--uav-model kinematic] [--obs-mode truth] \\
        [--backend serial|processes|ray] [--workers N] [--ray-address ADDR] [--chunk-size 32]

``--seed-set`` is ``eval`` (the default: the held-out evaluation set), ``dev`` or a range
``START:COUNT`` (:mod:`iarc_gym.seeds`); the run takes its first
``--episodes`` seeds (100; all of a range). The episodes run in chunks
(:mod:`iarc_gym.evaluation.backends`) on the ``--backend``; each chunk's rows land in
their own file under ``OUT/chunks/``, with its hash, as it finishes. At the end the
command writes ``OUT/episodes.csv`` (one row per episode,
:data:`~iarc_gym.evaluation.run.ROW_FIELDS`, by policy in ``--policies`` order, then by
seed), ``OUT/summary.json``, ``OUT/summary.md`` (the seed set, means with 95% intervals,
paired differences against ``--baseline``, default the first policy) and the plots
``OUT/score.png`` and ``OUT/herded.png``. These files are the same, bit for bit, for every
backend and number of workers, except the measured decision latencies. ``OUT`` is checked
before anything runs; a rerun with the same settings skips the episodes already stored
(resume) and reruns, naming it on stderr, every chunk that does not match its hash; one
with other settings is refused. Bad arguments end with a one-line message and exit status
2; a Ray address where no cluster answers, with status 1.
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from pathlib import Path

from ..checks import UsageError, arg_count, arg_out
from ..envs.ladder import rung, rung_names
from .arguments import DEFAULT_EPISODES, _check, _settings

__all__ = ["add_parser", "cmd_benchmark", "UsageError"]

ENVS = (
    "Mission7a-v0",
    "Intercept-v0",
    "mission7b_v0",
    "X8Velocity-v0",
    "Mission7aMacro-v0",
    *rung_names(),
)
"""``--env`` choices: the suite's envs and the ladder's rungs (:mod:`iarc_gym.envs.ladder`)."""


MAX_BATCH = 4096
"""The most worlds stepped at once (``--batch``)."""

BAR_FORMAT = (
    "{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total_fmt} episodes{postfix} "
    "[{elapsed}<{remaining}, {rate_noinv_fmt}]"
)
"""The progress bar: episodes done (in fractions, as the worlds fly), the rows written,
the policy of the last chunk and the episodes per second."""

MAX_WORKERS = 1024
"""The most local processes, or CPUs of a local Ray (``--workers``)."""

MAX_NAMED = 20
"""Chunks named one by one on stderr when they do not match their hashes; the rest are
counted on one line."""


def add_parser(sub) -> None:
    """Add the ``benchmark`` subcommand to an argparse subparsers object."""
    from ..rules import preset_names
    from ..seeds import SET_SIZE, arg_seed_set
    from .backends import BACKENDS, DEFAULT_CHUNK_SIZE

    b = sub.add_parser("benchmark", help="rank policies on the evaluation seeds")
    b.add_argument(
        "--policies",
        required=True,
        help="comma-separated policy names (or model files, with --trust-model)",
    )
    b.add_argument(
        "--trust-model",
        action="store_true",
        help="load model files that are not shipped policies; a Stable-Baselines3 "
        ".zip holds pickled objects that can run code: only files you "
        "trust",
    )
    b.add_argument(
        "--episodes",
        type=arg_count(SET_SIZE),
        default=None,
        help=f"episodes (seeds) per policy, the set's first ones (default "
        f"{DEFAULT_EPISODES}; with a range START:COUNT, COUNT)",
    )
    b.add_argument(
        "--seed-set",
        type=arg_seed_set,
        default="eval",
        help="eval (the held-out evaluation set), dev, or a range START:COUNT of "
        "seeds START to START + COUNT - 1",
    )
    b.add_argument("--out", required=True, type=arg_out, help="output folder")
    b.add_argument("--env", default="Mission7a-v0", choices=ENVS)
    b.add_argument("--rules", default="firmware", choices=preset_names())
    b.add_argument("--uav-model", default="kinematic")
    b.add_argument("--obs-mode", default="truth", choices=["truth", "perception"])
    b.add_argument(
        "--opponent", default="pfpn", help="mission7b_v0 only: the policy every one plays against"
    )
    b.add_argument(
        "--layout",
        default="random",
        help="Intercept-v0 only: its layout (random: the Monte Carlo field)",
    )
    b.add_argument("--baseline", default=None, help="policy the others are compared with")
    b.add_argument(
        "--batch",
        type=arg_count(MAX_BATCH),
        default=None,
        help="worlds stepped at once (default: a whole chunk)",
    )
    b.add_argument(
        "--backend",
        default="serial",
        choices=BACKENDS,
        help="where the chunks run: this process, local processes, or Ray",
    )
    b.add_argument(
        "--workers",
        type=arg_count(MAX_WORKERS),
        default=None,
        help="processes (default: the CPU count), or a local Ray's CPUs",
    )
    b.add_argument(
        "--ray-address", default=None, help="a Ray cluster (default $RAY_ADDRESS, else a local Ray)"
    )
    b.add_argument(
        "--chunk-size",
        type=arg_count(SET_SIZE),
        default=DEFAULT_CHUNK_SIZE,
        help="episodes per chunk: the unit of work and of resume",
    )
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=cmd_benchmark)


def _job(args):
    """The :class:`~iarc_gym.evaluation.run.EpisodeJob` of ``args``."""
    from .run import EpisodeJob

    return EpisodeJob(
        env=args.env,
        rules=args.rules,
        uav_model=args.uav_model,
        obs_mode=args.obs_mode,
        opponent=args.opponent,
        layout=args.layout,
        batch=batch_size(args.batch, args.chunk_size),
        trust=args.trust_model,
    )


def batch_size(batch: int | None, chunk_size: int) -> int:
    """Worlds stepped at once: ``batch``, or by default a whole chunk in one batched env
    (a chunk runs whole in one worker, so a bigger batch is never used, and a smaller
    one only repeats the per-step cost of the env and the policy's call)."""
    return min(batch, chunk_size) if batch is not None else chunk_size


def _reporting(args):
    """(summarize kwargs, markdown formatter, plotter) of ``args.env``."""
    from ..rules import get_rules
    from . import summary

    if args.env == "mission7b_v0":
        stats = dict(metrics=summary.MATCH_METRICS, paired=("win", "score", "herded"))
        return stats, summary.format_match_markdown, lambda rows, out: []
    if args.env == "X8Velocity-v0":
        stats = dict(metrics=summary.X8_METRICS, paired=("hover_drift", "step_error"))
        return stats, summary.format_x8_markdown, lambda rows, out: []
    if args.env == "Intercept-v0":
        stats = dict(metrics=summary.INTERCEPT_METRICS, paired=("success", "time_to_contact"))
        return stats, summary.format_intercept_markdown, summary.plot_intercept
    limit = (
        rung(args.env).rules(args.rules) if args.env in rung_names() else get_rules(args.rules)
    ).time_limit
    return {}, summary.format_markdown, lambda rows, out: summary.plot(rows, out, limit)


def _report(rejected: list[tuple[str, str]]) -> None:
    """Name on stderr each chunk that is rerun because it does not match its hash (the
    first :data:`MAX_NAMED`, then a count)."""
    for name, why in rejected[:MAX_NAMED]:
        print(f"iarc-gym benchmark: chunk {name} {why}: rerunning", file=sys.stderr)
    if len(rejected) > MAX_NAMED:
        print(
            f"iarc-gym benchmark: and {len(rejected) - MAX_NAMED} more chunks that do not "
            "match their hashes: rerunning",
            file=sys.stderr,
        )


def _legacy(out: Path, store) -> None:
    """Say that an ``episodes.csv`` written before chunk files existed (``OUT`` without
    ``chunks/``) is not resumed from: its rows carry no hash, so they are run again."""
    if not store.root.exists() and (out / "episodes.csv").exists():
        print(
            f"iarc-gym benchmark: {out / 'episodes.csv'} has no chunk hashes (an earlier "
            "version's): rerunning its episodes",
            file=sys.stderr,
        )


def _write_csv(path: Path, fields: list[str], rows: list[dict]) -> None:
    tmp = path.with_suffix(f".csv.tmp{os.getpid()}")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)


def _title(args) -> str:
    if args.env == "X8Velocity-v0":
        return "X8Velocity-v0, attitude actions: settle 3 s, hover hold 10 s, a 1 m/s step 5 s"
    if args.env == "mission7b_v0":
        return f"mission7b_v0 against {args.opponent}, rules {args.rules}, {args.uav_model}"
    what = f"layout {args.layout}" if args.env == "Intercept-v0" else f"rules {args.rules}"
    return f"{args.env}, {what}, {args.uav_model}, {args.obs_mode}"


def _fail(message: str, status: int) -> int:
    print(f"iarc-gym benchmark: error: {message}", file=sys.stderr)
    return status


def cmd_benchmark(args) -> int:
    """``iarc-gym benchmark``: the arguments checked, the chunks already stored kept
    (:func:`_open_store`), the rest run (:func:`_run_all`), then ``episodes.csv``, the
    summary and its figures written from every stored row of this run's policies and
    seeds (docs/benchmark.md)."""
    from .backends import plan_chunks
    from .summary import replace_text, summarize, write_summary

    policies, seeds, out = _check(args)  # UsageError: one line, status 2 (iarc_gym.cli)
    job = _job(args)
    store, stored, status = _open_store(args, out, job, policies)
    if status is not None:
        return status
    stats, fmt, plot = _reporting(args)
    replace_text(out / "config.json", json.dumps(_settings(args), indent=2) + "\n")
    done = {(r["policy"], int(r["seed"])) for r in stored}
    chunks = plan_chunks(policies, seeds, args.chunk_size, done)
    t0 = time.monotonic()
    written, status = _run_all(args, job, chunks, store)
    if status is not None:
        return status
    rows, status = _final_rows(store, policies, seeds)
    if status is not None:
        return status
    path = out / "episodes.csv"
    _write_csv(path, job.fields, rows)
    summary = summarize(rows, baseline=args.baseline or policies[0], **stats)
    summary["settings"] = _settings(args)
    summary["seeds"] = args.seed_set.describe(len(seeds))
    files = write_summary(summary, out, _title(args), fmt) + plot(rows, out)
    if not args.quiet:
        print((out / "summary.md").read_text())
    took = time.monotonic() - t0
    print(
        f"ran {written} episodes in {took:.1f} s ({written / max(took, 1e-9):.2f} "
        f"episodes/s); {len(stored)} rows were stored already"
    )
    print(
        f"wrote {path} and {', '.join(p.name for p in files)} in {out}; seed set "
        f"{summary['seeds']['text']}"
    )
    return 0


def _open_store(args, out: Path, job, policies: list[str]):
    """(the chunk store of ``out``, its rows that match their hashes, None), the chunks
    that do not discarded and named on stderr; or (None, None, exit status) for two
    matching chunks that hold the same episode."""
    from .backends import ChunkStore

    store = ChunkStore(
        out / "chunks",
        job.fields,
        settings=_settings(args),
        types=job.types,
        base=args.seed_set.first,
    )
    _legacy(out, store)
    try:
        stored, rejected = store.load(policies)
    except ValueError as e:  # a (policy, seed) in two chunks that match their hashes
        return None, None, _fail(f"{e}; use another --out", 2)
    _report(rejected)
    for name, _ in rejected:
        store.discard(name)
    for name in store.ignored:
        print(
            f"iarc-gym benchmark: {store.root / name} is not named as a chunk "
            "(FIRST-LAST.csv): ignored",
            file=sys.stderr,
        )
    return store, stored, None


def _run_all(args, job, chunks, store) -> tuple[int, int | None]:
    """Run ``chunks`` on ``args.backend`` into ``store``, under a progress bar: (the rows
    written, None), or (the rows written, exit status) after a failure named on
    stderr."""
    from tqdm import tqdm

    from .backends import run_chunks

    total = sum(len(c.seeds) for c in chunks)
    written = 0
    with tqdm(
        total=total,
        desc=f"benchmark ({args.backend})",
        unit=" episodes",
        bar_format=BAR_FORMAT,
        disable=args.quiet,
    ) as bar:
        bar.set_postfix_str(f"rows 0/{total}")
        try:
            for c, rows in run_chunks(
                job,
                chunks,
                backend=args.backend,
                workers=args.workers,
                address=args.ray_address,
                progress=bar.update,
            ):
                store.write(c, rows)
                written += len(rows)
                bar.set_postfix_str(f"rows {written}/{total}, {c.policy}")
            bar.update(max(total - bar.n, 0.0))  # the sum of the fractions, rounded
        except ConnectionError as e:
            bar.close()
            return written, _fail(str(e), 1)
        except OSError as e:  # the disk is full, OUT was removed
            bar.close()
            return written, _fail(
                f"cannot write the chunks under {store.root}: {e.strerror or e}", 1
            )
        except (TypeError, ValueError) as e:  # a policy for another env
            bar.close()
            return written, _fail(str(e), 2)
    return written, None


def _final_rows(store, policies: list[str], seeds: list[int]):
    """(the stored rows of ``policies`` on ``seeds``, in policy then seed order, None),
    or (None, exit status) when a chunk file changed during the run."""
    rank = {p: i for i, p in enumerate(policies)}
    wanted = set(seeds)
    rows, late = store.load(policies)
    if late:  # changed while this run ran: never summarised
        _report(late)
        return None, _fail("chunk files changed during the run; run the command again", 1)
    rows = sorted(
        (r for r in rows if r["policy"] in rank and int(r["seed"]) in wanted),
        key=lambda r: (rank[r["policy"]], int(r["seed"])),
    )
    return rows, None
