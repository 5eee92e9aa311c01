"""The ``iarc-gym`` command line.

iarc-gym demo [--policy planner] [--seed 0] [--rules firmware] [--out demo.mp4]
iarc-gym reproduce-thesis [--out baselines/thesis] [--target-speed 1.5] [--seed 0] [--quiet]
iarc-gym versus --blue POLICY --red POLICY --episodes N [--out versus]
iarc-gym league [--policies A,B,...] [--seed-set eval] [--seeds 20] [--out league]
iarc-gym benchmark --policies A,B --episodes N --seed-set eval --out DIR [--backend ray]
iarc-gym train --algo ppo --env iarc_gym/Intercept-v0 --out DIR
iarc-gym tune --algo ppo --env iarc_gym/Intercept-v0 --samples 8 --steps 200000 --out DIR
iarc-gym sim-vehicle --personality arducopter --port 14550
iarc-gym fly --connect URL --policy NAME --allow-actuation [--hil]
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line: ``iarc-gym CMD: error: ...``, exit status 2
    (argparse prints the usage first, which buries the message of a long command)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (--help lists the arguments)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``iarc-gym`` parser: each subcommand's parser is built by its own package's
    ``add_parser`` (or ``add_parsers``) and registered here, in the order of ``--help``."""
    from iarc_gym.demo import add_parser as add_demo
    from iarc_gym.evaluation.cli import add_parser as add_benchmark
    from iarc_gym.evaluation.league import add_parser as add_league
    from iarc_gym.evaluation.thesis.cli import add_parser as add_reproduce_thesis
    from iarc_gym.mavlink.cli import add_parsers as add_mavlink
    from iarc_gym.training.cli import add_parsers as add_training
    from iarc_gym.versus.cli import add_parser as add_versus

    ap = _Parser(prog="iarc-gym", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for register in (
        add_demo,
        add_reproduce_thesis,
        add_versus,
        add_league,
        add_benchmark,
        add_mavlink,
        add_training,
    ):
        register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the command of ``argv``: its exit status; a bad argument (argparse's own check,
    or a :class:`~iarc_gym.checks.UsageError` of the command) is one line and status 2."""
    from iarc_gym.checks import UsageError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help (0), or a bad argument argparse printed (2)
        return e.code if isinstance(e.code, int) else 2
    try:
        return args.func(args)
    except UsageError as e:
        print(f"iarc-gym {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
