"""The checks of ``iarc-gym benchmark``'s arguments (:mod:`iarc_gym.evaluation.cli`),
all before anything runs: the policies, the options of the env, the backend, the seeds
and the output folder, whose settings (:func:`_settings`) must be this run's
(docs/benchmark.md). A bad argument is a :class:`~iarc_gym.checks.UsageError`."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..checks import UsageError
from ..envs.ladder import rung_names

DEFAULT_EPISODES = 100
"""Episodes per policy of a named seed set without ``--episodes``."""


def _settings(args) -> dict:
    """The settings a benchmark folder holds (``config.json``, and every chunk's hash)."""
    sset = args.seed_set.settings()
    out = {"env": args.env, **sset, "uav_model": args.uav_model, "obs_mode": args.obs_mode}
    if args.env == "Intercept-v0":
        out["layout"] = args.layout
    else:
        out["rules"] = args.rules
    if args.env == "mission7b_v0":
        out["opponent"] = args.opponent
        del out["obs_mode"]
    if args.env == "X8Velocity-v0":
        out = {"env": args.env, **sset}
    return out


def _check(args) -> tuple[list[str], list[int], Path]:
    """(the policies, the seeds, the output folder) of ``benchmark``'s arguments, each
    checked before anything runs; a bad one is a :class:`~iarc_gym.checks.UsageError`."""
    policies = _check_policies(args)
    _check_env_options(args)
    _check_backend(args)
    sset = args.seed_set
    n = args.episodes if args.episodes is not None else None if not sset.named else DEFAULT_EPISODES
    if n is not None and n > sset.size:
        raise UsageError(
            f"--episodes {n} is more than the {sset.size} seeds of --seed-set {sset.name}"
        )
    seeds = sset.seeds(n)
    out = _check_out(args)
    return policies, seeds, out


def _check_policies(args) -> list[str]:
    """The ``--policies``: each named once, each a policy of the env (or a model file,
    with ``--trust-model``), ``--baseline`` among them."""
    from .. import agents
    from .run import NO_UAV

    policies = [p for p in args.policies.split(",") if p]
    twice = sorted({p for p in policies if policies.count(p) > 1})
    if twice:
        raise UsageError(f"--policies names {', '.join(twice)} more than once")
    no_uav = args.env in ("Mission7a-v0", *rung_names("Mission7a"))
    valid = agents.names() + ([NO_UAV] if no_uav else [])
    files = [p for p in policies if p not in valid and p.endswith(".zip") and Path(p).is_file()]
    if files and not args.trust_model:
        from ..agents.learned import TRUST_HINT

        raise UsageError(f"refusing to load {files[0]}: {TRUST_HINT}")
    unknown = [p for p in policies if p not in valid and p not in files]
    if not policies or unknown:
        raise UsageError(
            f"unknown policy {', '.join(unknown) or '(none)'}; valid policies: {', '.join(valid)}"
        )
    if args.baseline is not None and args.baseline not in policies:
        raise UsageError(f"--baseline {args.baseline} is not among --policies")
    return policies


def _check_env_options(args) -> None:
    """The options that depend on ``--env``: the UAV model, the opponent, the rules and
    observation mode, the layout."""
    from .. import agents
    from ..vehicle import uav_model_names

    if args.uav_model not in uav_model_names():
        raise UsageError(
            f"unknown --uav-model {args.uav_model}; valid: {', '.join(uav_model_names())}"
        )
    if args.env == "mission7b_v0" and args.opponent not in agents.names():
        raise UsageError(
            f"unknown --opponent {args.opponent}; valid policies: {', '.join(agents.names())}"
        )
    if args.env == "X8Velocity-v0" and (
        args.obs_mode != "truth" or args.uav_model != "kinematic" or args.rules != "firmware"
    ):
        raise UsageError("X8Velocity-v0 flies the X8 itself: no --rules, --uav-model or --obs-mode")
    if (
        args.env in ("mission7b_v0", "Mission7aMacro-v0", *rung_names("Mission7aMacro"))
        and args.obs_mode != "truth"
    ):
        raise UsageError(f"{args.env} is benchmarked with obs_mode truth")
    if args.env == "Intercept-v0":
        from ..sim.intercept import LAYOUTS

        if args.layout not in LAYOUTS:
            raise UsageError(f"unknown --layout {args.layout}; valid: {', '.join(LAYOUTS)}")


def _check_backend(args) -> None:
    """``--backend``, ``--workers`` and ``--ray-address`` go together, and Ray is
    installed when it is the backend."""
    if args.backend == "serial" and args.workers not in (None, 1):
        raise UsageError("--workers needs --backend processes or ray")
    if args.ray_address is not None and args.backend != "ray":
        raise UsageError("--ray-address needs --backend ray")
    if args.backend == "ray":
        import importlib.util

        from .backends import RAY_HINT, _parse_address

        if importlib.util.find_spec("ray") is None:
            raise UsageError(RAY_HINT)
        address = args.ray_address or os.environ.get("RAY_ADDRESS")
        if address and address != "auto":
            try:
                _parse_address(address)
            except ValueError as e:
                raise UsageError(str(e)) from None
        if address and args.workers is not None:
            raise UsageError("--workers sizes a local Ray; a cluster's size is its own")


def _check_out(args) -> Path:
    """``--out``, writable, and holding no benchmark of other settings."""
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
            raise UsageError(
                f"{out} holds a benchmark with other settings ({old}); use another --out"
            )
    return out
