"""``iarc-gym tune``: Ray Tune over ``iarc-gym train``'s hyperparameters, with ASHA.

    iarc-gym tune --algo ppo --env iarc_gym/Intercept-v0 --samples 8 --steps 200000 \\
        --out runs/tune_ppo [--space space.yml] [--evals 10] [--grace 3] [--seed 0] \\
        [--n-envs N] [--hyperparams FILE] [--cpus-per-trial 1] [--ray-address ADDR]

Each trial is one :func:`~iarc_gym.training.train.train` run (the same training seed for
every trial, so trials differ by their hyperparameters only) with the hyperparameter
file's entry, the trial's sample of the search space over it. After each of its
``--evals`` evaluations on development seeds (never the evaluation set) it reports the
mean evaluation return (``eval_return``) with a checkpoint of its model; ASHA
(asynchronous successive halving, reduction factor 3) stops the trials that trail after
``--grace`` evaluations. A finished trial reports once more with its ``model.zip`` and
``card.json``.

``OUT/``: ``trials/`` (Tune's experiment: every trial's results and checkpoints; a rerun
with the same ``OUT`` resumes it), ``manifest.json`` (the SHA-256 of every file of
``trials/`` that Ray unpickles when it resumes, signed with this user's key:
:mod:`iarc_gym.training.manifest`; kept current while the search runs, so that a rerun
resumes only a folder this user's ``tune`` wrote, unless ``--trust-model``),
``results.csv`` and ``results.md`` (one row per trial, best first: its sampled values,
evaluations, steps, last and best return, whether ASHA stopped it) and ``best/``: the
model and card of the finished trial with the best last return, the card with a ``tune``
entry (the search, the trial's values and return), ready for ``scripts/ship_policy.py
--runs OUT/best`` like any ``iarc-gym train`` run.

The search space (``--space``, YAML; default :data:`DEFAULT_SPACES`) maps a
hyperparameter to ``{loguniform: [lo, hi]}``, ``{uniform: [lo, hi]}``, ``{randint: [lo,
hi]}`` (hi excluded), ``{choice: [a, b, ...]}`` or a fixed value; every value it can
give is checked by the hyperparameter files' grammar
(:mod:`iarc_gym.training.hyperparams`) before the search starts.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["DEFAULT_SPACES", "SAMPLERS", "parse_space", "tune_hyperparams", "add_parser"]

DEFAULT_SPACES: dict[str, dict[str, Any]] = {
    "ppo": {
        "learning_rate": {"loguniform": [1e-5, 1e-3]},
        "gamma": {"choice": [0.99, 0.995, 0.999]},
        "ent_coef": {"choice": [0.0, 0.001, 0.01]},
        "n_epochs": {"choice": [3, 5, 10]},
    },
    "maskable_ppo": {
        "learning_rate": {"loguniform": [1e-5, 1e-3]},
        "gamma": {"choice": [0.99, 0.995, 0.999]},
        "ent_coef": {"choice": [0.0, 0.001, 0.01]},
    },
    "sac": {
        "learning_rate": {"loguniform": [1e-5, 1e-3]},
        "gamma": {"choice": [0.99, 0.995, 0.999]},
        "tau": {"choice": [0.005, 0.01, 0.02]},
    },
}
"""The search space of each algorithm when no ``--space`` is given."""

SAMPLERS = ("loguniform", "uniform", "randint", "choice")
"""The distributions a search space may name."""

METRIC = "eval_return"

MAX_SAMPLES = 10_000
"""The most trials of one search (``--samples``)."""

MAX_EVALS = 1_000
"""The most evaluations per trial (``--evals``, ``--grace``)."""

MAX_EPISODES = 10_000
"""The most evaluation episodes of one evaluation (``--eval-episodes``)."""


def parse_space(space: dict[str, Any]) -> dict[str, Any]:
    """Check a search space (module docstring) and return it as Ray Tune's ``param_space``;
    ``ValueError`` names a bad entry."""
    from ray import tune

    if not isinstance(space, dict) or not space:
        raise ValueError("a search space is a non-empty mapping of hyperparameters")
    out: dict[str, Any] = {}
    for name, spec in space.items():
        if not isinstance(spec, dict):
            out[name] = spec  # a fixed value
            continue
        if len(spec) != 1 or next(iter(spec)) not in SAMPLERS:
            raise ValueError(
                f"{name}: a distribution is one of {', '.join(SAMPLERS)}, got {spec!r}"
            )
        kind, args = next(iter(spec.items()))
        if kind == "choice":
            if not isinstance(args, list) or not args:
                raise ValueError(f"{name}: choice takes a non-empty list, got {args!r}")
            out[name] = tune.choice(args)
            continue
        if (
            not isinstance(args, list)
            or len(args) != 2
            or not all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
            or not args[0] < args[1]
        ):
            raise ValueError(f"{name}: {kind} takes [lo, hi] with lo < hi, got {args!r}")
        if kind == "loguniform":
            if args[0] <= 0:
                raise ValueError(f"{name}: loguniform needs lo > 0, got {args!r}")
            out[name] = tune.loguniform(*args)
        elif kind == "uniform":
            out[name] = tune.uniform(*args)
        else:
            if not all(isinstance(a, int) for a in args):
                raise ValueError(f"{name}: randint takes integers, got {args!r}")
            out[name] = tune.randint(*args)
    return out


def _trial(
    config: dict[str, Any],
    *,
    env_id: str,
    algo: str,
    steps: int,
    seed: int,
    n_envs: int | None,
    hyperparams: str | None,
    eval_episodes: int,
    evals: int,
) -> None:
    """One trial: train with ``config`` over the file's hyperparameters, reporting each
    evaluation's mean return with a checkpoint of the model, then the finished run."""
    from ray import tune

    from .train import train

    def on_eval(model, t, mean_return):
        with tempfile.TemporaryDirectory() as d:
            model.save(Path(d) / "model.zip")
            tune.report(
                {METRIC: mean_return, "timesteps": t, "finished": 0},
                checkpoint=tune.Checkpoint.from_directory(d),
            )

    with tempfile.TemporaryDirectory() as d:
        run = Path(d) / "run"
        train(
            env_id,
            algo,
            seed=seed,
            out=run,
            steps=steps,
            n_envs=n_envs,
            hyperparams=hyperparams,
            eval_episodes=eval_episodes,
            n_evals=evals,
            progress=False,
            overrides=config,
            on_eval=on_eval,
        )
        for sub in ("checkpoints", "tb"):  # the checkpoints went to Tune already
            shutil.rmtree(run / sub, ignore_errors=True)
        import numpy as np

        ev = np.load(run / "eval" / "evaluations.npz")
        tune.report(
            {METRIC: float(ev["results"][-1].mean()), "timesteps": steps, "finished": 1},
            checkpoint=tune.Checkpoint.from_directory(run),
        )


def tune_hyperparams(
    env_id: str,
    algo: str = "ppo",
    *,
    out: str | Path,
    samples: int = 8,
    steps: int = 100_000,
    space: dict[str, Any] | None = None,
    evals: int = 10,
    grace: int = 3,
    seed: int = 0,
    n_envs: int | None = None,
    hyperparams: str | None = None,
    eval_episodes: int = 8,
    cpus_per_trial: float = 1.0,
    address: str | None = None,
    workers: int | None = None,
    verbose: int = 1,
    trust: bool = False,
) -> Path:
    """Run the search (module docstring); returns ``OUT/best``. ``address`` (default
    ``$RAY_ADDRESS``) is a Ray cluster's, else a local Ray of ``workers`` CPUs runs. An
    ``OUT`` that holds a search resumes it, after its manifest matched
    (:func:`~iarc_gym.training.manifest.check_manifest`; ``ValueError`` otherwise, before
    Ray reads anything) unless ``trust``."""
    from ..checks import check_int
    from .hyperparams import MAX_STEPS
    from .manifest import EXPERIMENT, check_manifest, restore_files

    for name, v, hi in (
        ("samples", samples, MAX_SAMPLES),
        ("steps", steps, MAX_STEPS),
        ("evals", evals, MAX_EVALS),
        ("grace", grace, MAX_EVALS),
        ("eval_episodes", eval_episodes, MAX_EPISODES),
    ):
        check_int(name, v, 1, hi)
    if grace > evals:
        raise ValueError(f"grace ({grace}) must not exceed evals ({evals})")
    if algo not in DEFAULT_SPACES:
        raise ValueError(f"algo must be one of {', '.join(DEFAULT_SPACES)}, got {algo!r}")
    space = DEFAULT_SPACES[algo] if space is None else space
    param_space = parse_space(space)
    out = Path(out).resolve()
    path = out / EXPERIMENT
    resume = (path / "tuner.pkl").is_file()
    unverified: list[str] = []
    if resume and not trust:
        unverified = check_manifest(out)  # before Ray reads any file of it
    if not resume and restore_files(path):
        raise ValueError(
            f"{path} holds files of a Tune experiment but no tuner.pkl; remove "
            "it or choose another --out"
        )
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler

    from ..evaluation.backends import connect_ray, disconnect_ray
    from .manifest import ManifestCallback, write_manifest

    out.mkdir(parents=True, exist_ok=True)
    ray, started = connect_ray(workers, address)
    try:
        trainable = tune.with_resources(
            tune.with_parameters(
                _trial,
                env_id=env_id,
                algo=algo,
                steps=steps,
                seed=seed,
                n_envs=n_envs,
                hyperparams=hyperparams,
                eval_episodes=eval_episodes,
                evals=evals,
            ),
            {"cpu": cpus_per_trial},
        )
        scheduler = ASHAScheduler(
            time_attr="training_iteration", max_t=evals + 1, grace_period=grace, reduction_factor=3
        )
        run_config = tune.RunConfig(
            name=EXPERIMENT,
            storage_path=str(out),
            verbose=verbose,
            checkpoint_config=tune.CheckpointConfig(
                num_to_keep=2, checkpoint_score_attribute="training_iteration"
            ),
            callbacks=[ManifestCallback()],
        )
        if resume:
            if unverified:  # checkpoints the manifest does not vouch for: never best/
                write_manifest(out, unverified)
            tuner = _restore(tune, path, trainable)
        else:
            tuner = tune.Tuner(
                trainable,
                param_space=param_space,
                run_config=run_config,
                tune_config=tune.TuneConfig(
                    metric=METRIC, mode="max", scheduler=scheduler, num_samples=samples
                ),
            )
            write_manifest(out)  # the tuner.pkl the constructor wrote
        try:
            grid = tuner.fit()
        finally:
            write_manifest(out)  # the state Ray saved last, also after a failure
        return _write_results(
            grid,
            out,
            dict(
                env_id=env_id,
                algo=algo,
                samples=samples,
                steps=steps,
                evals=evals,
                grace=grace,
                seed=seed,
                space=space,
            ),
        )
    finally:
        if started:
            disconnect_ray(ray)


def _restore(tune, path: Path, trainable):
    """Tune's experiment at ``path``, to go on with: its finished trials kept, the
    unfinished and errored ones started again from their first step (a trial trains from
    scratch: resumed from a checkpoint it would count its evaluations on from there and
    never finish)."""
    try:
        from ray.tune.tune_config import ResumeConfig
    except ImportError:
        return tune.Tuner.restore(
            str(path), trainable, resume_unfinished=False, restart_errored=True
        )
    again = ResumeConfig.ResumeType.RESTART
    how = ResumeConfig(unfinished=again, errored=again)
    return tune.Tuner.restore(str(path), trainable, _resume_config=how)


class NoResults(RuntimeError):
    """A search that ended with no trial's result (interrupted, or every trial failed)."""


def _write_results(grid, out: Path, search: dict[str, Any]) -> Path:
    """``results.csv``, ``results.md`` and ``best/`` from Tune's result grid; ``best/`` is
    the best finished trial whose checkpoint the manifest vouches for
    (:func:`~iarc_gym.training.manifest.unverified_files`)."""
    from .manifest import unverified_files

    rows = []
    for r in grid:
        df = r.metrics_dataframe
        if df is None or df.empty or METRIC not in df:
            continue
        finished = bool(df["finished"].iloc[-1])
        rows.append(
            {
                "trial": r.metrics.get("trial_id", ""),
                **{k: r.config[k] for k in sorted(r.config)},
                "evaluations": int((df["finished"] == 0).sum()),
                "steps": int(df["timesteps"].iloc[-1]),
                "last_return": float(df[METRIC].iloc[-1]),
                "best_return": float(df[METRIC].max()),
                "stopped_by_asha": int(not finished and r.error is None),
                "error": "" if r.error is None else type(r.error).__name__,
                "_result": r,
                "_finished": finished,
            }
        )
    if not rows:
        raise NoResults(
            f"no trial reported a result (see {out / 'trials'}); the same "
            "command resumes the search"
        )
    rows.sort(key=lambda x: (not x["_finished"], -x["last_return"]))
    fields = [k for k in rows[0] if not k.startswith("_")]
    with (out / "results.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)

    def cell(v):
        return f"{v:.4g}" if isinstance(v, float) and math.isfinite(v) else str(v)

    lines = [
        f"# Tune: {search['algo']} on {search['env_id']}, {search['samples']} trials of "
        f"{search['steps']} steps, ASHA (grace {search['grace']} of {search['evals']} "
        "evaluations)",
        "",
        "| " + " | ".join(fields) + " |",
        "|" + " --- |" * len(fields),
    ]
    lines += ["| " + " | ".join(cell(r[k]) for k in fields) + " |" for r in rows]
    (out / "results.md").write_text("\n".join(lines) + "\n")
    doubtful = unverified_files(out)

    def vouched(row) -> bool:
        ckpt = row["_result"].checkpoint
        if ckpt is None:
            return False
        try:
            rel = Path(ckpt.path).resolve().relative_to(out).as_posix()
        except ValueError:  # a checkpoint elsewhere (a cluster's storage): Tune's own
            return True
        return not any(u.startswith(rel + "/") for u in doubtful)

    best = next((r for r in rows if r["_finished"] and vouched(r)), None)
    if best is None:
        raise NoResults("no trial finished; raise --samples, --grace or --steps")
    ckpt = best["_result"].checkpoint
    dest = out / "best"
    shutil.rmtree(dest, ignore_errors=True)
    ckpt.to_directory(str(dest))
    card = json.loads((dest / "card.json").read_text())
    card["tune"] = {
        **search,
        "trial": best["trial"],
        "config": best["_result"].config,
        "last_return": best["last_return"],
        "trials": len(rows),
        "scheduler": "ASHA (reduction factor 3)",
    }
    (dest / "card.json").write_text(json.dumps(card, indent=2, default=str) + "\n")
    return dest


def add_parser(sub) -> None:
    """Add the ``tune`` subcommand to an argparse subparsers object."""
    from ..checks import arg_count, arg_number, arg_out
    from .hyperparams import MAX_ENVS, MAX_STEPS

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
    from .hyperparams import load_yaml
    from .train import read_hyperparams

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
