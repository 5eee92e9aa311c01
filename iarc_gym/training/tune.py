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
import shutil
import tempfile
from pathlib import Path
from typing import Any

from .tune_cli import add_tune_parser as add_parser
from .tune_cli import check_space_values, cmd_tune  # noqa: F401  (importable from here as before)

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
    _check_counts(
        algo, samples=samples, steps=steps, evals=evals, grace=grace, episodes=eval_episodes
    )
    space = DEFAULT_SPACES[algo] if space is None else space
    param_space = parse_space(space)
    search = dict(
        env_id=env_id,
        algo=algo,
        samples=samples,
        steps=steps,
        evals=evals,
        grace=grace,
        seed=seed,
        space=space,
    )
    out = Path(out).resolve()
    path, resume, unverified = _prior(out, trust)
    from ray import tune

    from ..evaluation.backends import connect_ray, disconnect_ray
    from .manifest import write_manifest

    out.mkdir(parents=True, exist_ok=True)
    ray, started = connect_ray(workers, address)
    try:
        trainable = _trainable(
            search,
            n_envs=n_envs,
            hyperparams=hyperparams,
            episodes=eval_episodes,
            cpus=cpus_per_trial,
        )
        if resume:
            if unverified:  # checkpoints the manifest does not vouch for: never best/
                write_manifest(out, unverified)
            tuner = _restore(tune, path, trainable)
        else:
            tuner = _new_tuner(trainable, param_space, out, search, verbose)
        try:
            grid = tuner.fit()
        finally:
            write_manifest(out)  # the state Ray saved last, also after a failure
        return _write_results(grid, out, search)
    finally:
        if started:
            disconnect_ray(ray)


def _prior(out: Path, trust: bool) -> tuple[Path, bool, list[str]]:
    """(the experiment folder of ``out``, whether it holds a search to resume, the files
    its manifest does not vouch for); the manifest is checked (unless ``trust``) before
    Ray reads any file of it, and ``ValueError`` for an experiment's files without its
    ``tuner.pkl``."""
    from .manifest import EXPERIMENT, check_manifest, restore_files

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
    return path, resume, unverified


def _trainable(search: dict[str, Any], *, n_envs, hyperparams, episodes, cpus):
    """Tune's trainable of the search: :func:`_trial` with the search's env, algorithm,
    steps, seed and evaluations, on ``cpus`` CPUs a trial."""
    from ray import tune

    return tune.with_resources(
        tune.with_parameters(
            _trial,
            env_id=search["env_id"],
            algo=search["algo"],
            steps=search["steps"],
            seed=search["seed"],
            n_envs=n_envs,
            hyperparams=hyperparams,
            eval_episodes=episodes,
            evals=search["evals"],
        ),
        {"cpu": cpus},
    )


def _check_counts(algo: str, *, samples, steps, evals, grace, episodes) -> None:
    """``ValueError`` (or ``TypeError``) for a count of :func:`tune_hyperparams` out of its
    bounds, ``grace`` over ``evals``, or an algorithm without a search space."""
    from ..checks import check_int
    from .hyperparams import MAX_STEPS

    for name, v, hi in (
        ("samples", samples, MAX_SAMPLES),
        ("steps", steps, MAX_STEPS),
        ("evals", evals, MAX_EVALS),
        ("grace", grace, MAX_EVALS),
        ("eval_episodes", episodes, MAX_EPISODES),
    ):
        check_int(name, v, 1, hi)
    if grace > evals:
        raise ValueError(f"grace ({grace}) must not exceed evals ({evals})")
    if algo not in DEFAULT_SPACES:
        raise ValueError(f"algo must be one of {', '.join(DEFAULT_SPACES)}, got {algo!r}")


def _new_tuner(trainable, param_space, out: Path, search: dict[str, Any], verbose: int):
    """A fresh Tune experiment in ``out``: the search's ``samples`` trials of
    ``param_space`` under ASHA (its ``evals`` evaluations and the final report, ``grace``
    before it may stop one, reduction factor 3), keeping each trial's two latest
    checkpoints, its manifest written as the constructor left it."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler

    from .manifest import EXPERIMENT, ManifestCallback, write_manifest

    samples, evals, grace = search["samples"], search["evals"], search["grace"]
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
    tuner = tune.Tuner(
        trainable,
        param_space=param_space,
        run_config=run_config,
        tune_config=tune.TuneConfig(
            metric=METRIC, mode="max", scheduler=scheduler, num_samples=samples
        ),
    )
    write_manifest(out)  # the tuner.pkl the constructor wrote
    return tuner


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
    rows = _trial_rows(grid)
    if not rows:
        raise NoResults(
            f"no trial reported a result (see {out / 'trials'}); the same "
            "command resumes the search"
        )
    rows.sort(key=lambda x: (not x["_finished"], -x["last_return"]))
    _write_tables(rows, out, search)
    best = _best(rows, out)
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


def _trial_rows(grid) -> list[dict[str, Any]]:
    """One row per trial of the grid that reported a result: its values, evaluations,
    steps, last and best return, whether ASHA stopped it, its error; ``_result`` and
    ``_finished`` (not written) keep Tune's result and whether the trial finished."""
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
    return rows


def _write_tables(rows: list[dict[str, Any]], out: Path, search: dict[str, Any]) -> None:
    """``out/results.csv`` and ``out/results.md``: the trial rows, best first."""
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


def _best(rows: list[dict[str, Any]], out: Path) -> dict[str, Any] | None:
    """The first finished row whose checkpoint the manifest of ``out`` vouches for (a
    checkpoint outside ``out``, a cluster's storage, is Tune's own), or None."""
    from .manifest import unverified_files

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

    return next((r for r in rows if r["_finished"] and vouched(r)), None)
