"""The ``iarc-gym train`` command line: its parser, the checks of its arguments (a bad
one is a :class:`~iarc_gym.checks.UsageError`, before any world is built), and the calls
of :func:`~iarc_gym.training.train.train` and
:func:`~iarc_gym.training.native.train_native` (docs/training.md).

:func:`add_parsers` registers ``train`` and ``tune`` (:mod:`iarc_gym.training.tune_cli`)
on the ``iarc-gym`` command line (:mod:`iarc_gym.cli`).
"""

from __future__ import annotations

import json
from typing import Any

from .hyperparams import MAX_ENVS, MAX_STEPS, Hyperparams, load_yaml

__all__ = [
    "BACKENDS",
    "NATIVE_MAX_ENVS",
    "add_parsers",
    "add_train_parser",
    "cmd_train",
    "parse_env_kwargs",
]


def add_parsers(sub) -> None:
    """Add the ``train`` and ``tune`` subcommands to an argparse subparsers object."""
    from .tune_cli import add_tune_parser

    add_train_parser(sub)
    add_tune_parser(sub)


def add_train_parser(sub) -> None:
    """Add the ``train`` subcommand to an argparse subparsers object."""
    from ..checks import arg_out

    t = sub.add_parser("train", help="train a policy (Stable-Baselines3, or the native PPO)")
    _add_run_arguments(t)
    _add_start_arguments(t)
    t.add_argument("--out", type=arg_out, required=True, help="output folder")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_train)


def _add_run_arguments(t) -> None:
    """``train``'s arguments of the run itself: the env, the algorithm and backend, the
    seed, the steps and worlds, the hyperparameter file and the evaluation episodes."""
    from ..checks import arg_count
    from .train import MAX_EPISODES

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


def _add_start_arguments(t) -> None:
    """``train``'s arguments of the network it starts from: a clone of an expert
    (``--bc`` and its settings) or a policy's networks (``--init``, ``--critic-warmup``)."""
    from ..checks import arg_count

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
    from .start import _check_fits
    from .train import SELF_PLAY_ID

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
    from .train import SELF_PLAY_ID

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
    """``iarc-gym train``: checks the arguments (:func:`_check_sb3_args`), then trains
    (:func:`~iarc_gym.training.train.train`, or the native PPO with ``--backend native``)
    and prints where the model went."""
    from .train import train

    if getattr(args, "backend", "sb3") == "native":
        return _cmd_native(args)
    kw, bc_params = _check_sb3_args(args)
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


def _check_sb3_args(args):
    """(the ``--env-kwargs``, the cloning settings or None) of a ``--backend sb3`` run,
    after every argument was checked and the run's model built once without training
    (:func:`_dry_run`); a bad one is a :class:`~iarc_gym.checks.UsageError`."""
    import gymnasium as gym

    import iarc_gym  # noqa: F401  (registers the ids)

    from ..checks import UsageError
    from .start import _load_init
    from .train import SELF_PLAY_ID, read_hyperparams

    try:
        kw = parse_env_kwargs(args.env_kwargs)
        spec = read_hyperparams(args.algo, args.env, args.hyperparams)
        _check_starts(args, spec)
        init = None
        if args.init is not None:  # a bad name, file, card or algorithm fails here
            init = _load_init(args.init, args.trust_model, args.algo, args.env)
        if args.bc is not None:
            _check_expert(args.bc, args.env)
        bc_params = _bc_params(args)
        if args.env != SELF_PLAY_ID:
            gym.spec(args.env)  # an unknown id fails here, by name
        env_kwargs = {**spec.env_kwargs, **kw}
        n_envs = args.n_envs or spec.n_envs
        _dry_run(spec, args.algo, args.env, env_kwargs, n_envs, init, args.init)
    except (ValueError, TypeError, gym.error.Error) as e:
        raise UsageError(" ".join(str(e).split())) from None
    return kw, bc_params


def _check_starts(args, spec: Hyperparams) -> None:
    """``ValueError`` for arguments that do not go together: ``--bc`` with a residual's
    hyperparameters or with ``--init``, too many worlds for SB3, ``--critic-warmup``
    without ``--init`` or with sac, ``--steps 0`` without a network to keep."""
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


def _check_expert(bc: str, env_id: str) -> None:
    """``ValueError`` unless ``bc`` is a scripted policy that drives ``env_id``."""
    from .. import agents

    if bc not in agents.names():
        raise ValueError(f"unknown --bc expert {bc!r}; valid: {', '.join(agents.names())}")
    if bc not in agents.names(env_id):
        raise ValueError(
            f"--bc expert {bc!r} does not drive {env_id}; experts for it: "
            f"{', '.join(agents.names(env_id))}"
        )


def _bc_params(args):
    """The :class:`~iarc_gym.training.imitation.ImitationParams` of ``--bc-steps``,
    ``--bc-rounds``, ``--bc-round-steps`` and ``--bc-epochs``, or None when none is
    given; ``ValueError`` for one without ``--bc``."""
    bc_set = {
        k: getattr(args, f"bc_{k}")
        for k in _BC_FIELDS
        if getattr(args, f"bc_{k}", None) is not None
    }
    if bc_set and args.bc is None:
        raise ValueError("--bc-steps, --bc-rounds, --bc-round-steps and --bc-epochs need --bc")
    if not bc_set:
        return None
    from .imitation import ImitationParams

    return ImitationParams(**bc_set)
