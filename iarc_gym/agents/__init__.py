"""Policies by name: ``iarc_gym.agents.make(name, env)`` returns ``policy(obs) -> action``.

The guidance laws (``khatib``, ``pf``, ``pf_scaled``, ``pfpn_unscaled``, ``pfpn``,
``true_pn``, ``augmented_pn`` and ``pfpn_safe``, PF-PN with a safety filter;
:mod:`iarc_gym.agents.laws`) drive Mission7a-v0 and Intercept-v0; ``greedy_touch``,
``hover`` and ``random`` are Mission7a-v0 baselines; ``x8_pd`` is X8Velocity-v0's
velocity loop; ``planner_macro`` is the herding planner's choice of skill on
Mission7aMacro-v0.

The shipped learned policies (``policies/<name>/``, :mod:`iarc_gym.agents.learned`)
load by name too, after a hash check: ``make("ppo_intercept", env)``; a model file
(``make("runs/x/model.zip", env, trust=True)``) only with ``trust=True``.

``names()`` lists them all, so every command-line tool can take ``--policy NAME``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

from .laws import POLICY_LAWS, GuidancePolicy
from .scripted import GreedyTouchPolicy, HoverPolicy, RandomPolicy, X8VelocityPD

__all__ = ["make", "names", "register", "registered_names"]

_REGISTRY: dict[str, Callable[..., Any]] = {
    "greedy_touch": GreedyTouchPolicy,
    "hover": HoverPolicy,
    "random": RandomPolicy,
    "x8_pd": X8VelocityPD,
}
for _law in POLICY_LAWS:
    _REGISTRY[_law] = partial(GuidancePolicy, law=_law)


def _planner(env, **kwargs):
    """The herding planner on Mission 7; on Intercept-v0, whose one task is the planner's
    approach and touch, the PF-PN law that its approach follows."""
    from ..planning import GreedyPlanner
    from ..planning.observation import INTERCEPT, EnvView

    if EnvView(env).kind == INTERCEPT:
        return GuidancePolicy(env, law="pfpn", **kwargs)
    return GreedyPlanner(env, **kwargs)


def _lookahead(env, **kwargs):
    """The look-ahead planner (:mod:`iarc_gym.planning.lookahead`), its copies built as
    the env's own Mission 7 worlds; on Intercept-v0 the PF-PN law, as ``planner``."""
    from ..envs.mission7a import Mission7Batch
    from ..planning import LookaheadPlanner
    from ..planning.observation import INTERCEPT, EnvView

    if EnvView(env).kind == INTERCEPT:
        return GuidancePolicy(env, law="pfpn")
    u = getattr(env, "unwrapped", env)
    rules, dt = u.rules, float(getattr(u, "dt", 0.1))
    return LookaheadPlanner(env, lambda n: Mission7Batch(n, rules=rules, dt=dt), **kwargs)


_REGISTRY["planner_greedy"] = _planner
_REGISTRY["planner_lookahead"] = _lookahead
_REGISTRY["planner"] = _planner  # the best planner of the suite: the greedy one so far


def _planner_macro(env, **kwargs):
    """The greedy planner's choices as Mission7aMacro-v0 actions
    (:mod:`iarc_gym.agents.macro`)."""
    from .macro import MacroPlanner

    return MacroPlanner(env, **kwargs)


_REGISTRY["planner_macro"] = _planner_macro


MISSION_ENVS = ("iarc_gym/Mission7a-v0", "iarc_gym/Intercept-v0", "mission7b_v0")
"""The envs the scripted UAV policies drive (Mission7a-v0's observation, either side of
Mission 7b, Intercept-v0's)."""

_ENVS: dict[str, tuple[str, ...]] = {
    "x8_pd": ("iarc_gym/X8Velocity-v0",),
    "hover": (*MISSION_ENVS, "iarc_gym/X8Velocity-v0"),
    "random": (*MISSION_ENVS, "iarc_gym/X8Velocity-v0", "iarc_gym/Mission7aMacro-v0"),
    "planner_macro": ("iarc_gym/Mission7aMacro-v0",),
}


def register(name: str, factory: Callable[..., Any], envs: tuple[str, ...] = MISSION_ENVS) -> None:
    """Make ``make(name, env, **kwargs)`` call ``factory(env, **kwargs)``; ``envs`` are
    the env ids it drives (for :func:`names`)."""
    _REGISTRY[name] = factory
    _ENVS[name] = tuple(envs)


def registered_names() -> list[str]:
    """The names of the registered policies (scripted, or added by :func:`register`), not
    the shipped learned ones."""
    return sorted(_REGISTRY)


def names(env_id: str | None = None) -> list[str]:
    """The registered policy names and the shipped learned policies; with ``env_id``,
    those that drive that env (a shipped policy: the env of its card; on a rung of the ladder,
    :mod:`iarc_gym.envs.ladder`, the scripted ones of the env it is a level of)."""
    from .learned import shipped_card, shipped_names

    every = sorted(set(_REGISTRY) | set(shipped_names()))
    if env_id is None:
        return every
    from ..envs.ladder import base_id

    base = base_id(env_id)  # a rung of the ladder: the scripted policies of its family's env
    out = []
    for n in every:
        if n in _REGISTRY:
            if env_id in _ENVS.get(n, MISSION_ENVS) or base in _ENVS.get(n, MISSION_ENVS):
                out.append(n)
        elif shipped_card(n)["env_id"] == env_id:
            out.append(n)
    return out


def make(name: str, env, **kwargs) -> Callable:
    """The policy ``name`` for ``env`` (a single env, vector env or its unwrapped form)."""
    if name not in _REGISTRY:
        from .learned import LearnedPolicy, shipped_names

        if name in shipped_names() or str(name).endswith(".zip"):
            return LearnedPolicy(env, name, **kwargs)  # a file needs trust=True
        raise ValueError(f"unknown policy {name!r}; valid policies: {', '.join(names())}")
    return _REGISTRY[name](env, **kwargs)
