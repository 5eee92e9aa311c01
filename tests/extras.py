"""Which extra of ``pyproject.toml`` a test needs: a test that cannot run without an
optional dependency skips with a reason that names the extra to install
(``pip install 'iarc-gym[train]'``); ``tests/conftest.py`` fails any other skip."""

from __future__ import annotations

import re

import pytest

EXTRA_OF = {
    "stable_baselines3": "train",
    "sb3_contrib": "train",
    "rl_zoo3": "train",
    "supersuit": "train",
    "torch": "train",
    "tensorboard": "train",
    "yaml": "train",
    "pandas": "ray",  # with Ray Tune's results
    "ray.rllib": "rllib",
    "ray": "ray",
    "grpc": "ray",
    "pymavlink": "mavlink",
    "motmetrics": "bench",
    "mavsdk": "clients",
    "mavsdk_grpc": "clients",
    "mkdocs": "docs",
    "material": "docs",
    "mkdocstrings": "docs",
    "mkdocstrings_handlers": "docs",
    "griffe": "docs",
}
"""The extra that installs each optional module (its longest dotted prefix decides)."""

NAMED = re.compile(r"iarc-gym\[\w+(,\w+)*\]")


def extra_of(module: str) -> str | None:
    """The extra that installs ``module`` (or a module below it), None if none does."""
    parts = module.split(".")
    for i in range(len(parts), 0, -1):
        extra = EXTRA_OF.get(".".join(parts[:i]))
        if extra is not None:
            return extra
    return None


def with_extra(reason: str) -> str | None:
    """``reason`` of a skip, naming the extra that would run the test: as it is where it
    names one, completed where it is importorskip's "could not import 'M'" of a module an
    extra installs, None where it names none."""
    if NAMED.search(reason):
        return reason
    m = re.search(r"could not import '([\w.]+)'", reason)
    extra = extra_of(m.group(1)) if m else None
    return f"{reason} (pip install 'iarc-gym[{extra}]')" if extra else None


def needs(module: str):
    """``pytest.importorskip(module)`` with a reason that names the extra to install."""
    return pytest.importorskip(
        module, reason=f"needs {module}: pip install 'iarc-gym[{extra_of(module)}]'"
    )


def make_policy(name: str, env, **kwargs):
    """``agents.make(name, env)``, skipping the test where the policy needs an extra that
    is not installed (the ``ImportError`` of a learned policy names it)."""
    from iarc_gym import agents

    try:
        return agents.make(name, env, **kwargs)
    except ImportError as e:
        if NAMED.search(str(e)):
            pytest.skip(str(e))
        raise
