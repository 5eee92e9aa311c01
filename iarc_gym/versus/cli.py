"""The ``iarc-gym versus`` command line: its parser, the checks of its arguments (before
any match is played) and the series it plays (:func:`~iarc_gym.versus.run_versus`)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..checks import SEED_MAX, UsageError, arg_count
from ..multiagent.mission7b_v0 import ON_FAULT_MODES
from .matches import (
    DEFAULT_MATCHES,
    MAX_MATCHES,
    MAX_PARALLEL,
    format_summary,
    load_policy,
    run_versus,
    summarize,
    write_results,
)

__all__ = ["add_parser", "arg_prefix", "check_out_prefix", "cmd_versus"]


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
    from ..rules import preset_names

    v = sub.add_parser("versus", help="play two policies head to head in Mission 7b")
    v.add_argument("--blue", required=True, help="policy name or SB3 model path")
    v.add_argument("--red", required=True, help="policy name or SB3 model path")
    from ..seeds import arg_seed_set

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
