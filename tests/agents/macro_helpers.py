"""Shared by the macro-policy tests: fly a policy over whole runs of a vector env."""

from __future__ import annotations

import numpy as np

from iarc_gym import agents


def mean_herded(name, venv, obs) -> float:
    """The mean number of targets herded per world by policy ``name`` on ``venv`` (a
    Mission7aMacro-v0 vector env just reset to ``obs``), each world's first run flown to
    its end."""
    pol = agents.make(name, venv)
    n = venv.num_envs
    total, done = np.zeros(n), np.zeros(n, bool)
    while not done.all():
        obs, _, te, tr, info = venv.step(pol(obs))
        end = (te | tr) & ~done
        total[end] = info["herded"][end]
        done |= te | tr
    return float(total.mean())
