"""Helpers of the world tests: small hand-built worlds for the rule tests."""

from __future__ import annotations

import numpy as np

from iarc_gym.rules import get_rules
from iarc_gym.sim import World

UAV_RADIUS = 0.3


def make_world(preset="firmware", n_uavs=0, n_worlds=1, seed=0, **changes):
    """A reset world; ``changes`` replace fields of the preset's rules."""
    rules = get_rules(preset)
    if "n_targets" in changes:  # success_herded may not exceed n_targets
        changes.setdefault("success_herded", min(rules.success_herded, changes["n_targets"]))
    if changes:
        rules = rules.replace(**changes)
    w = World(n_worlds, n_uavs, rules, uav_radius=UAV_RADIUS)
    w.reset(rngs=[np.random.default_rng(seed + i) for i in range(n_worlds)])
    return w


def quiet_rules(**changes):
    """Firmware rules with one target, no obstacles and zero-turn noise (timers only)."""
    base = dict(n_targets=1, n_obstacles=0, noise_turn_min=0.0, noise_turn_max=0.0)
    base.update(changes)
    return base


def place_target(w, j, x, y, heading, b=0):
    w.place_target(b, j, x, y, heading=heading)


def run(w, seconds, dt=0.01, record=None):
    """Step ``w`` for ``seconds``; ``record(w)`` is called after every step."""
    for _ in range(int(round(seconds / dt))):
        w.step(dt)
        if record is not None:
            record(w)


def angle_diff(a, b):
    """a - b wrapped to [-pi, pi)."""
    return (a - b + np.pi) % (2 * np.pi) - np.pi
