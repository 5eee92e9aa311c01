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
from pathlib import Path
from typing import Any

import numpy as np

from ..agents.learned import file_sha256
from ..seeds import EVAL_SEED_BASE, SET_SIZE
from .hyperparams import MAX_ENVS, MAX_STEPS, Hyperparams, load_yaml, parse_hyperparams
from .machine import machine_fields, parameters_sha256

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


def _obs_normalization(venv) -> dict[str, Any] | None:
    """The frozen observation statistics of a VecNormalize, for the card (JSON, so a
    policy loads them without unpickling anything), or None."""
    rms = getattr(venv, "obs_rms", None)
    if rms is None:
        return None
    return {
        "mean": [float(v) for v in rms.mean],
        "var": [float(v) for v in rms.var],
        "clip": float(venv.clip_obs),
        "epsilon": float(venv.epsilon),
    }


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
    from ..checks import check_int

    if algo not in ("ppo", "sac", "maskable_ppo"):
        raise ValueError(f"algo must be ppo, sac or maskable_ppo, got {algo!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 100:
        raise ValueError(f"seed must be an int in [0, 100), got {seed!r}")
    spec = read_hyperparams(algo, env_id, hyperparams, overrides)
    hp = spec.raw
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
    policy = spec.policy
    kwargs = {**spec.algo_kwargs, "policy_kwargs": spec.policy_kwargs}
    env_kwargs = {**spec.env_kwargs, **dict(env_kwargs or {})}
    residual = spec.residual
    if bc and residual is not None:
        raise ValueError(
            f"bc clones {bc}'s whole action, but the hyperparameters wrap {env_id} in a "
            f"residual on {residual['base']}: use a hyperparameter file without env_wrapper"
        )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    import torch
    from stable_baselines3.common.callbacks import CallbackList

    from ..agents.learned import _algo_class

    torch.set_num_threads(torch_threads)
    first = TRAIN_SEED_BASE + 100_000 * seed
    assert not (EVAL_SEED_BASE <= first < EVAL_SEED_BASE + SET_SIZE)
    venv, eval_env = _make_envs(env_id, n_envs, first, min(eval_episodes, 16), env_kwargs)
    if residual is not None:
        from ..agents.residual import ResidualVecEnv

        venv, eval_env = ResidualVecEnv(venv, **residual), ResidualVecEnv(eval_env, **residual)
    normalize = None if bc or init else spec.normalize  # a clone brings its own statistics
    if normalize is not None:
        from stable_baselines3.common.vec_env import VecNormalize

        venv = VecNormalize(venv, **normalize)
        eval_env = VecNormalize(eval_env, training=False, **normalize)
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tb")
    except ImportError:
        tb = None
    model = _algo_class(algo)(
        policy, venv, seed=seed, device="cpu", tensorboard_log=tb, verbose=0, **kwargs
    )
    t0 = time.perf_counter()
    imitation = None
    if bc:
        from stable_baselines3.common.vec_env import VecNormalize

        from .imitation import behaviour_clone

        venv, imitation = behaviour_clone(model, venv, bc, bc_params, seed=seed)
        eval_env = VecNormalize(
            eval_env, training=False, norm_obs=True, norm_reward=False, clip_obs=venv.clip_obs
        )
        eval_env.obs_rms = venv.obs_rms.copy()
        model.set_env(venv)
    started_from = None
    if init:
        venv, eval_env, started_from = _start_from(model, venv, eval_env, init, trust, algo, env_id)
    n_slots = venv.num_envs
    if critic_warmup:
        actor = _actor_parameters(model.policy)
        for prm in actor:
            prm.requires_grad_(False)
        model.learn(critic_warmup, progress_bar=progress)
        for prm in actor:
            prm.requires_grad_(True)
    every = max(1, steps // n_evals // n_slots)
    if algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback as Eval
    else:
        from stable_baselines3.common.callbacks import EvalCallback as Eval
    ckpt_card = {
        "algorithm": algo,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "policy": policy,
        "residual": residual,
        "seed": seed,
    }
    callbacks = CallbackList(
        [
            _checkpoints(max(1, steps // 5 // n_slots), out / "checkpoints", ckpt_card),
            Eval(
                eval_env,
                n_eval_episodes=eval_episodes,
                eval_freq=every,
                log_path=str(out / "eval"),
                deterministic=True,
                verbose=0,
                callback_after_eval=None if on_eval is None else _after_eval(on_eval),
            ),
        ]
    )
    if steps > 0:
        model.learn(
            steps, callback=callbacks, progress_bar=progress, reset_num_timesteps=not critic_warmup
        )
    wall = time.perf_counter() - t0
    path = out / "model.zip"
    model.tensorboard_log = None  # the file keeps no path of the machine it was made on
    model.save(path)
    card = {
        "algorithm": algo,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "policy": policy,
        "hyperparams": {k: v for k, v in hp.items()},
        "residual": residual,
        "obs_normalization": _obs_normalization(venv),
        "imitation": imitation,
        "init": started_from,
        "critic_warmup_steps": critic_warmup,
        "n_envs": n_envs,
        "steps": steps,
        "seed": seed,
        "train_seeds": [first, first + n_envs - 1],
        "train_seeds_note": "each world's generator goes on from its seed at every reset",
        "eval_during_training_seeds": [
            EVAL_DURING_TRAINING,
            EVAL_DURING_TRAINING + min(eval_episodes, 16) - 1,
        ],
        "wall_time_s": round(wall, 1),
        "sha256": file_sha256(path),
        "parameters_sha256": parameters_sha256(path),
        # the machine and libraries: what a retrain reproduces (docs/training.md, "Cards
        # and what a retrain reproduces")
        **machine_fields(torch_threads, sb3_contrib=algo == "maskable_ppo"),
    }
    (out / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    _curve(out, imitation)
    return path


def _start_from(model, venv, eval_env, init, trust, algo, env_id):
    """Give ``model`` the networks of the policy ``init`` and the envs its frozen
    observation statistics; returns (venv, eval_env, the card's ``init`` entry)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from ..agents.learned import shipped_names

    start, card = _load_init(init, trust, algo, env_id)
    _check_fits(model, start, env_id, str(init))
    stats = card.get("obs_normalization")
    if stats:
        envs = []
        for env in (venv, eval_env):
            norm = VecNormalize(
                env,
                training=False,
                norm_obs=True,
                norm_reward=False,
                clip_obs=stats["clip"],
                epsilon=stats["epsilon"],
            )
            norm.obs_rms.mean = np.asarray(stats["mean"], np.float64)
            norm.obs_rms.var = np.asarray(stats["var"], np.float64)
            envs.append(norm)
        venv, eval_env = envs
    model.set_env(venv)
    name = str(init) if str(init) in shipped_names() else Path(init).name
    return venv, eval_env, {"policy": name, "sha256": card.get("sha256")}


def _load_init(init, trust, algo, env_id):
    """(model, card) of the policy ``init``; ``ValueError`` unless it is ``algo`` on
    ``env_id`` and no residual."""
    from ..agents.learned import load_model

    start, card = load_model(init, trust=trust)
    if card.get("algorithm") != algo or card.get("env_id", env_id) != env_id:
        raise ValueError(
            f"init {init!r} is {card.get('algorithm')} on {card.get('env_id')}; "
            f"this run trains {algo} on {env_id}"
        )
    if card.get("residual"):
        raise ValueError(f"init {init!r} is a residual policy; fine-tune it with its own wrapper")
    return start, card


def _actor_parameters(policy) -> list:
    """The parameters of an SB3 actor-critic policy's actor: its latent network, its
    action head and (a Gaussian policy) its log standard deviation."""
    import torch

    out = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    log_std = getattr(policy, "log_std", None)
    return out + ([log_std] if isinstance(log_std, torch.nn.Parameter) else [])


def _checkpoints(every: int, folder: Path, card: dict[str, Any]):
    """A callback that saves the model every ``every`` calls as
    ``folder/model_<steps>_steps.zip`` with its card beside it (``<stem>.json``: the
    run's algorithm, env and residual, the steps so far, the observation statistics of
    that moment and the wall time since the callback was made), so that any checkpoint
    of a stopped run loads and evaluates as :class:`~iarc_gym.agents.learned.
    LearnedPolicy` (with ``trust=True``)."""
    from stable_baselines3.common.callbacks import BaseCallback

    t0 = time.perf_counter()

    class _Checkpoints(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % every == 0:
                folder.mkdir(parents=True, exist_ok=True)
                path = folder / f"model_{self.num_timesteps}_steps.zip"
                self.model.save(path)
                c = dict(
                    card,
                    steps=int(self.num_timesteps),
                    wall_time_s=round(time.perf_counter() - t0, 1),
                    obs_normalization=_obs_normalization(self.model.get_env()),
                    sha256=file_sha256(path),
                )
                path.with_suffix(".json").write_text(json.dumps(c, indent=2) + "\n")
            return True

    return _Checkpoints()


def _after_eval(on_eval):
    """An SB3 callback that hands each evaluation's mean return to ``on_eval``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class AfterEval(BaseCallback):
        def _on_step(self) -> bool:
            on_eval(self.model, int(self.num_timesteps), float(self.parent.last_mean_reward))
            return True

    return AfterEval()


def _curve(out: Path, imitation: dict | None = None) -> Path | None:
    """``curve.png``: the evaluation return (mean and range over episodes) against steps;
    for a clone without reinforcement learning, the loss of each fit against samples."""
    f = out / "eval" / "evaluations.npz"
    if not f.is_file() and not imitation:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not f.is_file():
        p = imitation["params"]
        key = "mse" if "mse" in imitation else "cross_entropy"
        n = [p["steps"] + k * p["round_steps"] for k in range(len(imitation[key]))]
        fig, ax = plt.subplots(figsize=(5, 3.2), dpi=110)
        ax.semilogy(n, imitation[key], marker="o")
        ax.set_xlabel("steps of data: the expert, then DAgger rounds")
        ax.set_ylabel(
            "action MSE on the data" if key == "mse" else "cross-entropy on the data, nats"
        )
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / "curve.png")
        plt.close(fig)
        return out / "curve.png"
    d = np.load(f)
    r = d["results"]
    fig, ax = plt.subplots(figsize=(5, 3.2), dpi=110)
    ax.plot(d["timesteps"], r.mean(axis=1), marker="o", ms=3)
    ax.fill_between(d["timesteps"], r.min(axis=1), r.max(axis=1), alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("evaluation return")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "curve.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def add_parser(sub) -> None:
    """Add the ``train`` subcommand to an argparse subparsers object."""
    from ..checks import arg_count, arg_out

    t = sub.add_parser("train", help="train a policy (Stable-Baselines3, or the native PPO)")
    t.add_argument("--env", required=True, help="env id, e.g. iarc_gym/Intercept-v0")
    t.add_argument("--algo", default="ppo", choices=["ppo", "sac", "maskable_ppo"])
    t.add_argument(
        "--backend",
        default="sb3",
        choices=BACKENDS,
        help="sb3: Stable-Baselines3 (every algorithm, --bc, --init); native: PPO "
        "on thousands of worlds of the native vector env, at the world's speed "
        "(hyperparams/ppo_native.yml)",
    )
    t.add_argument("--seed", type=arg_count(99, 0), default=0, help="training seed, 0-99")
    t.add_argument(
        "--steps",
        type=arg_count(MAX_STEPS, 0),
        default=None,
        help="env steps (default: the file's; 0 only with --bc or --init)",
    )
    t.add_argument(
        "--n-envs",
        type=arg_count(NATIVE_MAX_ENVS),
        default=None,
        help="worlds (default: the file's)",
    )
    t.add_argument("--hyperparams", default=None, help="RL Zoo yml (default hyperparams/ALGO.yml)")
    t.add_argument(
        "--env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="env keyword arguments, values as YAML (e.g. obs_frame=relative)",
    )
    t.add_argument("--eval-episodes", type=arg_count(MAX_EPISODES), default=16)
    t.add_argument(
        "--bc",
        default=None,
        metavar="EXPERT",
        help="clone the actor from this policy first (behaviour cloning with "
        "DAgger); --steps 0 keeps the clone",
    )
    for flag, field_, what, low in (
        ("--bc-steps", "steps", "steps of the expert's flights", 1),
        ("--bc-rounds", "rounds", "DAgger rounds", 0),
        ("--bc-round-steps", "round_steps", "steps per DAgger round", 1),
        ("--bc-epochs", "epochs", "passes over the data per fit", 1),
    ):
        high = 100 if field_ == "rounds" else 10**7  # ImitationParams' bounds
        t.add_argument(
            flag,
            type=arg_count(high, low),
            default=None,
            dest=f"bc_{field_}",
            help=f"with --bc: {what} (default: ImitationParams')",
        )
    t.add_argument(
        "--init",
        default=None,
        metavar="POLICY",
        help="start from this shipped policy's networks (or a model file, with "
        "--trust-model) and its observation statistics",
    )
    t.add_argument(
        "--trust-model",
        action="store_true",
        help="with --init FILE: load a model file that is not shipped (it is "
        "pickled Python and can run code)",
    )
    t.add_argument(
        "--critic-warmup",
        type=arg_count(MAX_STEPS, 0),
        default=0,
        metavar="STEPS",
        help="with --init: train the value network alone this many env steps first",
    )
    t.add_argument("--out", type=arg_out, required=True, help="output folder")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_train)


_BC_FIELDS = ("steps", "rounds", "round_steps", "epochs")


def parse_env_kwargs(items: list[str]) -> dict[str, Any]:
    """``--env-kwargs KEY=VALUE ...`` as a mapping, each value read as plain YAML data
    (:func:`~iarc_gym.training.hyperparams.load_yaml`: a ``!!python/`` tag is refused);
    ``ValueError`` naming the item."""
    kw: dict[str, Any] = {}
    for item in items:
        k, sep, v = item.partition("=")
        if not sep or not k.strip():
            raise ValueError(f"--env-kwargs takes KEY=VALUE, got {item!r}")
        kw[k.strip()] = load_yaml(v, f"--env-kwargs {k.strip()}")
    return kw


def _dry_run(
    spec: Hyperparams,
    algo: str,
    env_id: str,
    env_kwargs: dict[str, Any],
    n_envs: int,
    init=None,
    init_name: str = "",
) -> None:
    """Build the run's model (its worlds, its policy and algorithm keywords) without
    training, so that a bad env keyword, policy keyword or algorithm keyword, or an
    ``init`` model whose networks do not fit, fails before the run with a ``ValueError``;
    ``init`` is a loaded ``(model, card)``."""
    import warnings

    from ..agents.learned import _algo_class

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SB3's notes on batch sizes come with the run
        if env_id == SELF_PLAY_ID:
            from ..multiagent.sb3 import SelfPlayVecEnv

            venv = SelfPlayVecEnv(n_envs, seed=0, **env_kwargs)
        else:
            from ..envs.sb3 import make_sb3_vec_env

            venv = make_sb3_vec_env(env_id, num_envs=n_envs, seed=0, **env_kwargs)
        try:
            if spec.residual is not None:
                from ..agents.residual import ResidualVecEnv

                venv = ResidualVecEnv(venv, **spec.residual)
            try:
                model = _algo_class(algo)(
                    spec.policy,
                    venv,
                    device="cpu",
                    verbose=0,
                    policy_kwargs=spec.policy_kwargs,
                    **spec.algo_kwargs,
                )
            except (TypeError, AssertionError) as e:
                msg = " ".join(str(e).split()) or type(e).__name__
                raise ValueError(
                    f"the hyperparameters do not build a {algo} model: {msg}"
                ) from None
            if init is not None:
                _check_fits(model, init[0], env_id, init_name)
        finally:
            venv.close()


def _check_fits(model, start, env_id: str, name: str) -> None:
    """``ValueError`` unless the ``init`` model ``start`` (the policy ``name``) reads the
    observation and gives the action of ``model``, with the same networks."""
    have, want = start.observation_space.shape, model.observation_space.shape
    if have != want:
        raise ValueError(
            f"--init {name} reads observations of shape {have}; {env_id} with "
            f"these env keyword arguments gives {want}"
        )
    if start.action_space != model.action_space:
        raise ValueError(
            f"--init {name} acts in {start.action_space}; this run's action "
            f"space is {model.action_space}"
        )
    try:
        model.policy.load_state_dict(start.policy.state_dict())
    except RuntimeError as e:
        detail = " ".join(str(e).split())[:300]
        raise ValueError(
            f"--init {name} has another network than the hyperparameters' policy_kwargs ({detail})"
        ) from None


NATIVE_MAX_ENVS = 1 << 16
"""The most worlds of a ``--backend native`` run (``sb3``: :data:`MAX_ENVS`)."""

BACKENDS = ("sb3", "native")
"""``iarc-gym train --backend``: Stable-Baselines3, or :mod:`iarc_gym.training.native`."""


def _cmd_native(args) -> int:
    """``iarc-gym train --backend native``: checks the options the native PPO takes, then
    trains (:func:`~iarc_gym.training.native.train_native`)."""
    import gymnasium as gym

    import iarc_gym  # noqa: F401  (registers the ids)

    from ..checks import UsageError
    from .native import read_native_entry, train_native

    try:
        if args.algo != "ppo":
            raise ValueError(f"--backend native trains ppo, not {args.algo}")
        for flag, v in (
            ("--bc", args.bc),
            ("--init", args.init),
            ("--critic-warmup", args.critic_warmup or None),
        ):
            if v is not None:
                raise ValueError(f"{flag} is for --backend sb3")
        if args.env == SELF_PLAY_ID:
            raise ValueError(f"--backend native trains Gymnasium ids, not {SELF_PLAY_ID}")
        gym.spec(args.env)
        kw = parse_env_kwargs(args.env_kwargs)
        over = {}
        if args.steps is not None:
            over["n_timesteps"] = args.steps
        if args.n_envs is not None:
            over["n_envs"] = args.n_envs
        params, file_kw = read_native_entry(args.env, args.hyperparams, over)
        kw = {**file_kw, **kw}
        from .native import _check_spaces, _make_vec

        env = _make_vec(args.env, 1, kw)  # a bad env keyword or space fails here
        try:
            _check_spaces(env, args.env)
        finally:
            env.close()
    except (ValueError, TypeError, gym.error.Error) as e:
        raise UsageError(" ".join(str(e).split())) from None
    path = train_native(
        args.env,
        seed=args.seed,
        out=args.out,
        params=params,
        env_kwargs=kw,
        eval_episodes=args.eval_episodes,
        progress=not args.quiet,
    )
    card = json.loads((path.parent / "card.json").read_text())
    print(
        f"wrote {path} ({card['steps']} steps in {card['wall_time_s']} s, "
        f"{card['env_steps_per_s']} env-steps/s) and its card"
    )
    return 0


def cmd_train(args) -> int:
    import gymnasium as gym

    import iarc_gym  # noqa: F401  (registers the ids)

    from ..checks import UsageError

    if getattr(args, "backend", "sb3") == "native":
        return _cmd_native(args)
    try:
        kw = parse_env_kwargs(args.env_kwargs)
        spec = read_hyperparams(args.algo, args.env, args.hyperparams)
        if args.bc is not None and spec.residual is not None:
            raise ValueError(
                f"--bc clones {args.bc}'s whole action, but the hyperparameters wrap {args.env} "
                f"in a residual on {spec.residual['base']}: use a --hyperparams file without "
                "env_wrapper"
            )
        if args.bc is not None and args.init is not None:
            raise ValueError("--bc and --init both give the starting network: pass one")
        if args.n_envs is not None and args.n_envs > MAX_ENVS:
            raise ValueError(
                f"--n-envs must be <= {MAX_ENVS} with --backend sb3 (the native backend "
                f"takes up to {NATIVE_MAX_ENVS})"
            )
        if args.critic_warmup and args.init is None:
            raise ValueError("--critic-warmup needs --init (a policy whose critic to warm up)")
        if args.critic_warmup and args.algo == "sac":
            raise ValueError("--critic-warmup is for the actor-critic PPO algorithms, not sac")
        start = args.bc or args.init
        if args.steps is not None and args.steps < (0 if start else 1):
            raise ValueError("--steps must be >= 1 (0 only with --bc or --init)")
        init = None
        if args.init is not None:  # a bad name, file, card or algorithm fails here
            init = _load_init(args.init, args.trust_model, args.algo, args.env)
        if args.bc is not None:
            from .. import agents

            if args.bc not in agents.names():
                raise ValueError(
                    f"unknown --bc expert {args.bc!r}; valid: {', '.join(agents.names())}"
                )
            if args.bc not in agents.names(args.env):
                raise ValueError(
                    f"--bc expert {args.bc!r} does not drive {args.env}; experts for it: "
                    f"{', '.join(agents.names(args.env))}"
                )
        bc_set = {
            k: getattr(args, f"bc_{k}")
            for k in _BC_FIELDS
            if getattr(args, f"bc_{k}", None) is not None
        }
        if bc_set and args.bc is None:
            raise ValueError("--bc-steps, --bc-rounds, --bc-round-steps and --bc-epochs need --bc")
        bc_params = None
        if bc_set:
            from .imitation import ImitationParams

            bc_params = ImitationParams(**bc_set)
        if args.env != SELF_PLAY_ID:
            gym.spec(args.env)  # an unknown id fails here, by name
        env_kwargs = {**spec.env_kwargs, **kw}
        n_envs = args.n_envs or spec.n_envs
        _dry_run(spec, args.algo, args.env, env_kwargs, n_envs, init, args.init)
    except (ValueError, TypeError, gym.error.Error) as e:
        raise UsageError(" ".join(str(e).split())) from None
    path = train(
        args.env,
        args.algo,
        seed=args.seed,
        out=args.out,
        steps=args.steps,
        n_envs=args.n_envs,
        env_kwargs=kw,
        hyperparams=args.hyperparams,
        eval_episodes=args.eval_episodes,
        progress=not args.quiet,
        bc=args.bc,
        bc_params=bc_params,
        init=args.init,
        trust=args.trust_model,
        critic_warmup=args.critic_warmup,
    )
    card = json.loads((path.parent / "card.json").read_text())
    print(f"wrote {path} ({card['steps']} steps in {card['wall_time_s']} s) and its card")
    return 0
