"""``iarc-gym train``: Stable-Baselines3 PPO, SAC and sb3-contrib's MaskablePPO on the
suite's envs, with RL Zoo's hyperparameter files.

    iarc-gym train --algo ppo --env iarc_gym/Intercept-v0 --seed 0 --out runs/ppo_intercept

- hyperparameters: ``hyperparams/<algo>.yml`` (or ``--hyperparams FILE``) in RL Zoo's
  format, one entry per env id (``n_envs``, ``n_timesteps``, ``policy``, ``policy_kwargs``
  and the algorithm's keywords), so ``python -m rl_zoo3.train --algo ppo --env ID
  --gym-packages iarc_gym --conf-file hyperparams/ppo.yml`` trains the same; a file is
  data, read through the closed grammar of :mod:`iarc_gym.training.hyperparams`, never
  evaluated (docs/training.md, "Hyperparameter files");
- training worlds draw their seeds from ``TRAIN_SEED_BASE + 100,000 x seed`` on (never
  the benchmark's evaluation set); evaluation during training uses development seeds
  50,000 and up;
- ``OUT/``: ``model.zip`` and its ``card.json`` (algorithm, env, keyword arguments,
  hyperparameters, steps, wall time, seeds, SHA-256), ``checkpoints/``, ``eval/``
  (``evaluations.npz``), ``tb/`` (tensorboard), ``curve.png`` (the evaluation return
  against steps). A progress bar unless ``--quiet``;
- an ``env_wrapper`` entry naming :class:`~iarc_gym.agents.residual.ResidualAction`
  trains a residual on a scripted policy (its card's ``residual`` entry); ``normalize``
  normalises observations with SB3's ``VecNormalize`` and writes the final statistics
  into the card (``obs_normalization``), which the policy applies when it loads.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..agents.learned import file_sha256
from ..seeds import EVAL_SEED_BASE, SET_SIZE
from .cli import (  # noqa: F401  (the command line's names, importable from here as before)
    _BC_FIELDS,
    BACKENDS,
    NATIVE_MAX_ENVS,
    _cmd_native,
    _dry_run,
    cmd_train,
    parse_env_kwargs,
)
from .cli import add_train_parser as add_parser
from .hyperparams import MAX_ENVS, MAX_STEPS, Hyperparams, load_yaml, parse_hyperparams
from .machine import machine_fields, parameters_sha256
from .outputs import _after_eval, _checkpoints, _curve, _obs_normalization
from .start import (  # noqa: F401  (importable from here as before)
    _actor_parameters,
    _check_fits,
    _clone,
    _load_init,
    _start_from,
    _warm_critic,
)

__all__ = [
    "TRAIN_SEED_BASE",
    "EVAL_DURING_TRAINING",
    "MAX_EPISODES",
    "load_hyperparams",
    "read_hyperparams",
    "train",
    "add_parser",
]

TRAIN_SEED_BASE = 2_000_000
"""The first training seed (the evaluation set is 1,000,000 to 1,099,999)."""

EVAL_DURING_TRAINING = 50_000
"""The first development seed of the evaluations during training."""

MAX_EPISODES = 10_000
"""The most evaluation episodes of one evaluation during training (``--eval-episodes``)."""

HYPERPARAMS_DIR = Path(__file__).resolve().parents[2] / "hyperparams"


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """``env_id``'s entry of an RL Zoo hyperparameter file (``hyperparams/<algo>.yml``
    unless ``path``), as the file writes it (plain YAML data, ``yaml.safe_load``);
    ``ValueError`` if the file, its data or the entry is missing or not a mapping.
    :func:`read_hyperparams` checks and builds it."""
    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"no hyperparameter file {path}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"cannot read the hyperparameter file {path}: {e}") from None
    table = load_yaml(text, str(path)) or {}
    if not isinstance(table, dict):
        raise ValueError(f"{path} must map env ids to hyperparameters, got {type(table).__name__}")
    if env_id not in table:
        raise ValueError(f"{path} has no entry for {env_id}; it has {', '.join(map(str, table))}")
    entry = table[env_id]
    if not isinstance(entry, dict):
        raise ValueError(
            f"{path}: {env_id} must be a mapping of hyperparameters, got {type(entry).__name__}"
        )
    return dict(entry)


def read_hyperparams(
    algo: str, env_id: str, path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> Hyperparams:
    """``env_id``'s entry of the file (:func:`load_hyperparams`) with ``overrides``
    merged, checked through the closed grammar of :mod:`iarc_gym.training.hyperparams`;
    its ``ValueError`` names the file, the entry and the key."""
    where = f"{Path(path) if path is not None else HYPERPARAMS_DIR / f'{algo}.yml'}: {env_id}"
    hp = {**load_hyperparams(algo, env_id, path), **dict(overrides or {})}
    return parse_hyperparams(hp, algo, where)


SELF_PLAY_ID = "mission7b_v0"
"""The PettingZoo env that trains by self-play (:class:`~iarc_gym.multiagent.sb3.
SelfPlayVecEnv`: ``n_envs`` matches, one shared policy in both seats; evaluated against
``EVAL_OPPONENT`` with sides alternating)."""

EVAL_OPPONENT = "pfpn"


def _make_envs(env_id, n_envs, first, n_eval, env_kwargs):
    """The training and evaluation SB3 VecEnvs of ``env_id``."""
    if env_id == SELF_PLAY_ID:
        from .. import agents
        from ..multiagent.sb3 import SelfPlayVecEnv

        def opponent(env):
            return agents.make(EVAL_OPPONENT, env)

        return (
            SelfPlayVecEnv(n_envs, seed=first, **env_kwargs),
            SelfPlayVecEnv(n_eval, seed=EVAL_DURING_TRAINING, opponent=opponent, **env_kwargs),
        )
    from ..envs.sb3 import make_sb3_vec_env

    return (
        make_sb3_vec_env(env_id, num_envs=n_envs, seed=first, **env_kwargs),
        make_sb3_vec_env(env_id, num_envs=n_eval, seed=EVAL_DURING_TRAINING, **env_kwargs),
    )


def train(
    env_id: str,
    algo: str = "ppo",
    *,
    seed: int = 0,
    out: str | Path = "runs/run",
    steps: int | None = None,
    n_envs: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: str | Path | None = None,
    eval_episodes: int = 16,
    n_evals: int = 10,
    progress: bool = True,
    torch_threads: int = 1,
    bc: str | None = None,
    bc_params=None,
    overrides: dict[str, Any] | None = None,
    on_eval=None,
    init: str | None = None,
    trust: bool = False,
    critic_warmup: int = 0,
) -> Path:
    """Train ``algo`` on ``env_id`` (module docstring); returns the model's path. With
    ``bc`` (an expert policy's name) the actor is first cloned from it
    (:mod:`iarc_gym.training.imitation`, ``bc_params``), and ``steps=0`` keeps the clone.
    With ``init`` (a shipped policy's name, or a model file with ``trust=True``) the
    networks start as that policy's, with its frozen observation statistics: it must be
    of ``algo`` on ``env_id``, with the hyperparameters' network. ``critic_warmup`` steps
    then train the value network alone (the actor frozen) before the ``steps`` of
    reinforcement learning, so that PPO's first advantages come from a critic that has
    seen the policy it starts from (docs/training.md, "Fine-tuning a policy").
    ``overrides`` replace entries of the hyperparameter file's (a tuner's trial);
    ``on_eval(model, steps, mean_return)`` is called after each evaluation during
    training (``n_evals`` of them)."""
    run = _checked(
        env_id,
        algo,
        seed=seed,
        hyperparams=hyperparams,
        overrides=overrides,
        counts=(n_envs, steps, eval_episodes, n_evals, torch_threads),
        starts=(bc, init, critic_warmup),
        env_kwargs=env_kwargs,
        out=out,
    )
    run.out.mkdir(parents=True, exist_ok=True)
    assert not (EVAL_SEED_BASE <= run.first < EVAL_SEED_BASE + SET_SIZE)
    normalize = None if bc or init else run.spec.normalize  # a clone brings its own statistics
    model, venv, eval_env = _model(run, normalize)
    t0 = time.perf_counter()
    imitation = started_from = None
    if bc:
        venv, eval_env, imitation = _clone(model, venv, eval_env, bc, bc_params, seed)
    if init:
        venv, eval_env, started_from = _start_from(model, venv, eval_env, init, trust, algo, env_id)
    if critic_warmup:
        _warm_critic(model, critic_warmup, progress)
    callbacks = _callbacks(run, eval_env, venv.num_envs, on_eval)
    if run.steps > 0:
        model.learn(
            run.steps,
            callback=callbacks,
            progress_bar=progress,
            reset_num_timesteps=not critic_warmup,
        )
    wall = time.perf_counter() - t0
    path = run.out / "model.zip"
    model.tensorboard_log = None  # the file keeps no path of the machine it was made on
    model.save(path)
    _write_card(run, venv, path, wall, (imitation, started_from, critic_warmup))
    _curve(run.out, imitation)
    return path


@dataclass(frozen=True)
class _Setup:
    """A run's checked settings (:func:`train`): its env and algorithm, hyperparameters,
    seed, worlds, steps, evaluations (episodes each, and how many), torch threads, env
    keywords (the file's with the caller's over them), output folder and first training
    seed."""

    env_id: str
    algo: str
    spec: Hyperparams
    seed: int
    n_envs: int
    steps: int
    eval_episodes: int
    n_evals: int
    torch_threads: int
    env_kwargs: dict[str, Any]
    out: Path
    first: int

    def ckpt_card(self) -> dict[str, Any]:
        """What every checkpoint's card says of the run."""
        return {
            "algorithm": self.algo,
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "policy": self.spec.policy,
            "residual": self.spec.residual,
            "seed": self.seed,
        }


def _checked(env_id, algo, *, seed, hyperparams, overrides, counts, starts, env_kwargs, out):
    """The checked arguments of :func:`train` as its :class:`_Setup`, the worlds and steps
    the file's unless given; ``ValueError`` (or ``TypeError``) naming a bad one.
    ``counts`` are the worlds, the steps, the evaluation episodes, the evaluations and the
    torch threads; ``starts`` are ``bc``, ``init`` and ``critic_warmup``."""
    from ..checks import check_int

    n_envs, steps, eval_episodes, n_evals, torch_threads = counts
    bc, init, critic_warmup = starts
    if algo not in ("ppo", "sac", "maskable_ppo"):
        raise ValueError(f"algo must be ppo, sac or maskable_ppo, got {algo!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 100:
        raise ValueError(f"seed must be an int in [0, 100), got {seed!r}")
    spec = read_hyperparams(algo, env_id, hyperparams, overrides)
    n_envs = spec.n_envs if n_envs is None else check_int("n_envs", n_envs, 1, MAX_ENVS)
    steps = spec.n_timesteps if steps is None else check_int("steps", steps, 0, MAX_STEPS)
    eval_episodes = check_int("eval_episodes", eval_episodes, 1, MAX_EPISODES)
    n_evals = check_int("n_evals", n_evals, 1, 10_000)
    torch_threads = check_int("torch_threads", torch_threads, 1, 1024)
    if bc and init:
        raise ValueError("bc and init both give the starting network: pass one")
    if isinstance(critic_warmup, bool) or not isinstance(critic_warmup, int) or critic_warmup < 0:
        raise ValueError(f"critic_warmup must be an int >= 0, got {critic_warmup!r}")
    if critic_warmup and algo == "sac":
        raise ValueError("critic_warmup is for the actor-critic PPO algorithms, not sac")
    if steps < (0 if bc or init else 1):
        raise ValueError(f"steps must be >= {0 if bc or init else 1}, got {steps}")
    if bc and spec.residual is not None:
        raise ValueError(
            f"bc clones {bc}'s whole action, but the hyperparameters wrap {env_id} in a "
            f"residual on {spec.residual['base']}: use a hyperparameter file without env_wrapper"
        )
    return _Setup(
        env_id,
        algo,
        spec,
        seed,
        n_envs,
        steps,
        eval_episodes,
        n_evals,
        torch_threads,
        {**spec.env_kwargs, **dict(env_kwargs or {})},
        Path(out),
        TRAIN_SEED_BASE + 100_000 * seed,
    )


def _model(run: _Setup, normalize):
    """(the untrained SB3 model, its training VecEnv, the evaluation VecEnv) of a run:
    torch on its threads, the worlds of :func:`_worlds` (``normalize``: VecNormalize's
    keywords, or None), the model seeded with the hyperparameters' policy and keywords."""
    import torch

    from ..agents.learned import _algo_class

    spec = run.spec
    torch.set_num_threads(run.torch_threads)
    venv, eval_env = _worlds(
        run.env_id,
        spec,
        run.n_envs,
        run.first,
        min(run.eval_episodes, 16),
        run.env_kwargs,
        normalize,
    )
    kwargs = {**spec.algo_kwargs, "policy_kwargs": spec.policy_kwargs}
    model = _algo_class(run.algo)(
        spec.policy,
        venv,
        seed=run.seed,
        device="cpu",
        tensorboard_log=_tensorboard(run.out),
        verbose=0,
        **kwargs,
    )
    return model, venv, eval_env


def _write_card(run: _Setup, venv, path: Path, wall: float, starts) -> None:
    """``card.json`` beside the model ``path``: the run's settings, hyperparameters,
    observation statistics, how it started (``starts``: the cloning's report, the
    ``init`` entry, the critic's warm-up steps), seeds, wall time (s), hashes, machine."""
    imitation, started_from, critic_warmup = starts
    card = {
        **{k: v for k, v in run.ckpt_card().items() if k not in ("residual", "seed")},
        "hyperparams": {k: v for k, v in run.spec.raw.items()},
        "residual": run.spec.residual,
        "obs_normalization": _obs_normalization(venv),
        "imitation": imitation,
        "init": started_from,
        "critic_warmup_steps": critic_warmup,
        "n_envs": run.n_envs,
        "steps": run.steps,
        "seed": run.seed,
        **_seeds_and_checks(run.first, run.n_envs, run.eval_episodes, wall, path),
        # the machine and libraries: what a retrain reproduces (docs/training.md, "Cards
        # and what a retrain reproduces")
        **machine_fields(run.torch_threads, sb3_contrib=run.algo == "maskable_ppo"),
    }
    (run.out / "card.json").write_text(json.dumps(card, indent=2) + "\n")


def _worlds(env_id, spec, n_envs, first, n_eval, env_kwargs, normalize):
    """The training and evaluation VecEnvs of a run (:func:`_make_envs`), wrapped in the
    hyperparameters' residual and, with ``normalize``, SB3's ``VecNormalize``."""
    venv, eval_env = _make_envs(env_id, n_envs, first, n_eval, env_kwargs)
    if spec.residual is not None:
        from ..agents.residual import ResidualVecEnv

        venv, eval_env = (
            ResidualVecEnv(venv, **spec.residual),
            ResidualVecEnv(eval_env, **spec.residual),
        )
    if normalize is not None:
        from stable_baselines3.common.vec_env import VecNormalize

        venv = VecNormalize(venv, **normalize)
        eval_env = VecNormalize(eval_env, training=False, **normalize)
    return venv, eval_env


def _tensorboard(out: Path) -> str | None:
    """``out/tb`` when tensorboard is installed (SB3's ``tensorboard_log``), else None."""
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return None
    return str(out / "tb")


def _callbacks(run: _Setup, eval_env, n_slots: int, on_eval):
    """The run's SB3 callbacks: a checkpoint every fifth of the steps, and its
    evaluations on ``eval_env`` into ``out/eval`` (each handed to ``on_eval`` when
    given); ``n_slots`` is the worlds of the training VecEnv."""
    from stable_baselines3.common.callbacks import CallbackList

    steps, out = run.steps, run.out
    if run.algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback as Eval
    else:
        from stable_baselines3.common.callbacks import EvalCallback as Eval
    return CallbackList(
        [
            _checkpoints(max(1, steps // 5 // n_slots), out / "checkpoints", run.ckpt_card()),
            Eval(
                eval_env,
                n_eval_episodes=run.eval_episodes,
                eval_freq=max(1, steps // run.n_evals // n_slots),
                log_path=str(out / "eval"),
                deterministic=True,
                verbose=0,
                callback_after_eval=None if on_eval is None else _after_eval(on_eval),
            ),
        ]
    )


def _seeds_and_checks(first: int, n_envs: int, eval_episodes: int, wall: float, path: Path):
    """The card's seeds (training, evaluation during training), wall time and SHA-256s
    of the model file ``path``."""
    return {
        "train_seeds": [first, first + n_envs - 1],
        "train_seeds_note": "each world's generator goes on from its seed at every reset",
        "eval_during_training_seeds": [
            EVAL_DURING_TRAINING,
            EVAL_DURING_TRAINING + min(eval_episodes, 16) - 1,
        ],
        "wall_time_s": round(wall, 1),
        "sha256": file_sha256(path),
        "parameters_sha256": parameters_sha256(path),
    }
