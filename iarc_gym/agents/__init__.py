"""Policies by name: ``iarc_gym.agents.make(name, env)`` returns ``policy(obs) -> action``.

``names()`` lists them, so every command-line tool can take ``--policy NAME``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .scripted import GreedyTouchPolicy, HoverPolicy, RandomPolicy

__all__ = ["make", "names", "register"]

_REGISTRY: dict[str, Callable[..., Any]] = {
    "greedy_touch": GreedyTouchPolicy,
    "hover": HoverPolicy,
    "random": RandomPolicy,
}


def register(name: str, factory: Callable[..., Any]) -> None:
    """Make ``make(name, env, **kwargs)`` call ``factory(env, **kwargs)``."""
    _REGISTRY[name] = factory


def names() -> list[str]:
    """The registered policy names."""
    return sorted(_REGISTRY)


def make(name: str, env, **kwargs) -> Callable:
    """The policy ``name`` for ``env`` (a single env, vector env or its unwrapped form)."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown policy {name!r}; valid policies: {', '.join(names())}")
    return _REGISTRY[name](env, **kwargs)
