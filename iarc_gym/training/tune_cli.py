"""The ``iarc-gym tune`` command line: its parser, the checks of its arguments and of
every value its search space can give (before Ray starts), and the search
(:func:`~iarc_gym.training.tune.tune_hyperparams`; docs/training.md). Registered by
:func:`iarc_gym.training.cli.add_parsers`."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from .hyperparams import MAX_ENVS, MAX_STEPS, load_yaml

__all__ = ["add_tune_parser", "check_space_values", "cmd_tune"]


def add_tune_parser(sub) -> None:
    """Add the ``tune`` subcommand to an argparse subparsers object."""
    from ..checks import arg_count, arg_number, arg_out
    from .tune import DEFAULT_SPACES, MAX_EPISODES, MAX_EVALS, MAX_SAMPLES

    t = sub.add_parser("tune", help="Ray Tune over the training hyperparameters (ASHA)")
    t.add_argument("--env", required=True, help="env id, e.g. iarc_gym/Intercept-v0")
    t.add_argument("--algo", default="ppo", choices=sorted(DEFAULT_SPACES))
    t.add_argument("--samples", type=arg_count(MAX_SAMPLES), default=8, help="trials")
    t.add_argument(
        "--steps", type=arg_count(MAX_STEPS), default=100_000, help="env steps per trial"
    )
    t.add_argument("--space", default=None, help="search space, YAML (module docstring)")
    t.add_argument("--evals", type=arg_count(MAX_EVALS), default=10, help="evaluations per trial")
    t.add_argument(
        "--grace", type=arg_count(MAX_EVALS), default=3, help="evaluations before ASHA may stop one"
    )
    t.add_argument("--eval-episodes", type=arg_count(MAX_EPISODES), default=8)
    t.add_argument(
        "--seed", type=arg_count(99, 0), default=0, help="the training seed of every trial, 0-99"
    )
    t.add_argument(
        "--n-envs", type=arg_count(MAX_ENVS), default=None, help="worlds (default: the file's)"
    )
    t.add_argument("--hyperparams", default=None, help="RL Zoo yml (default hyperparams/ALGO.yml)")
    t.add_argument("--cpus-per-trial", type=arg_number(0.0, 1024.0, low_open=True), default=1.0)
    t.add_argument(
        "--workers", type=arg_count(1024), default=None, help="CPUs of a local Ray (default all)"
    )
    t.add_argument(
        "--ray-address", default=None, help="a Ray cluster (default $RAY_ADDRESS, else a local Ray)"
    )
    t.add_argument(
        "--trust-model",
        action="store_true",
        help="resume OUT even without a matching manifest.json (Ray unpickles "
        "its files: they can run code)",
    )
    t.add_argument("--out", type=arg_out, required=True, help="output folder")
    t.add_argument("--quiet", action="store_true", help="no trial table while it runs")
    t.set_defaults(func=cmd_tune)


def check_space_values(
    algo: str, env_id: str, hyperparams: str | None, space: dict[str, Any]
) -> None:
    """Every value the search space ``space`` can give (a fixed value, each choice, the
    bounds of a range) checked as an override of the hyperparameter file's entry
    (:func:`~iarc_gym.training.train.read_hyperparams`); its ``ValueError`` names the
    key."""
    from .train import read_hyperparams
    from .tune import SAMPLERS

    for name, spec in space.items():
        values = [spec]
        if isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in SAMPLERS:
            values = list(next(iter(spec.values())))
        for v in values:
            try:
                read_hyperparams(algo, env_id, hyperparams, {name: v})
            except ValueError as e:
                raise ValueError(f"--space {name}: {e}") from None


def cmd_tune(args) -> int:
    import importlib.util

    from ..checks import UsageError
    from ..evaluation.backends import RAY_HINT
    from .train import read_hyperparams
    from .tune import DEFAULT_SPACES, NoResults, parse_space, tune_hyperparams

    if importlib.util.find_spec("ray") is None:
        raise UsageError(RAY_HINT)
    try:
        read_hyperparams(args.algo, args.env, args.hyperparams)
        space = None
        if args.space is not None:
            try:
                text = Path(args.space).read_text()
            except (OSError, UnicodeDecodeError) as e:
                raise ValueError(f"cannot read --space {args.space}: {e}") from None
            space = load_yaml(text, f"--space {args.space}")
        parse_space(DEFAULT_SPACES.get(args.algo, {}) if space is None else space)
        check_space_values(
            args.algo,
            args.env,
            args.hyperparams,
            DEFAULT_SPACES[args.algo] if space is None else space,
        )
        if args.grace > args.evals:
            raise ValueError(f"--grace ({args.grace}) must not exceed --evals ({args.evals})")
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        best = tune_hyperparams(
            args.env,
            args.algo,
            out=args.out,
            samples=args.samples,
            steps=args.steps,
            space=space,
            evals=args.evals,
            grace=args.grace,
            seed=args.seed,
            n_envs=args.n_envs,
            hyperparams=args.hyperparams,
            eval_episodes=args.eval_episodes,
            cpus_per_trial=args.cpus_per_trial,
            address=args.ray_address,
            workers=args.workers,
            verbose=0 if args.quiet else 1,
            trust=args.trust_model,
        )
    except ValueError as e:
        raise UsageError(" ".join(str(e).split())) from None
    except (ConnectionError, NoResults) as e:
        print(f"iarc-gym tune: error: {e}", file=sys.stderr)
        return 1
    out = best.parent
    print((out / "results.md").read_text())
    print(f"wrote {out / 'results.csv'}, {out / 'results.md'} and the best policy in {best}")
    return 0
