"""Policies by name: ``iarc_gym.agents.make(name, env)`` returns ``policy(obs) -> action``.

The guidance laws (``khatib``, ``pf``, ``pf_scaled``, ``pfpn_unscaled``, ``pfpn``,
``true_pn``, ``augmented_pn`` and ``pfpn_safe``, PF-PN with a safety filter;
:mod:`iarc_gym.agents.laws`) drive Mission7a-v0 and Intercept-v0; ``greedy_touch``,
``hover`` and ``random`` are Mission7a-v0 baselines.

The shipped learned policies (``iarc_gym/policies/<name>/``, :mod:`iarc_gym.agents.learned`)
load by name too, after a hash check: ``make("ppo_intercept", env)``.

``names()`` lists them all, so every command-line tool can take ``--policy NAME``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

from .laws import POLICY_LAWS, GuidancePolicy
from .scripted import GreedyTouchPolicy, HoverPolicy, RandomPolicy

__all__ = ["make", "names", "register"]

_REGISTRY: dict[str, Callable[..., Any]] = {
    "greedy_touch": GreedyTouchPolicy,
    "hover": HoverPolicy,
    "random": RandomPolicy,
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


def register(name: str, factory: Callable[..., Any]) -> None:
    """Make ``make(name, env, **kwargs)`` call ``factory(env, **kwargs)``."""
    _REGISTRY[name] = factory


def names() -> list[str]:
    """The registered policy names and the shipped learned policies."""
    from .learned import shipped_names

    return sorted(set(_REGISTRY) | set(shipped_names()))


def make(name: str, env, **kwargs) -> Callable:
    """The policy ``name`` for ``env`` (a single env, vector env or its unwrapped form)."""
    if name not in _REGISTRY:
        from .learned import LearnedPolicy, shipped_names

        if name in shipped_names():
            return LearnedPolicy(env, name, **kwargs)
        raise ValueError(f"unknown policy {name!r}; valid policies: {', '.join(names())}")
    return _REGISTRY[name](env, **kwargs)
