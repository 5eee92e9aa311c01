"""``random`` on the discrete macro env picks only the actions its masks allow."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from iarc_gym import agents


def test_random_picks_only_allowed_skills():
    venv = gym.make_vec(
        "iarc_gym/Mission7aMacro-v0",
        num_envs=4,
        n_targets=3,
        vectorization_mode="vector_entry_point",
    )
    venv.reset(seed=0)
    masks = venv.unwrapped.action_masks()
    masks[:, :3] = False  # as if no target were in play: only blocks and the wait
    venv.unwrapped.action_masks = lambda: masks
    pol = agents.make("random", venv)
    picks = np.concatenate([pol(np.zeros((4, 1))) for _ in range(50)])
    assert picks.min() >= 3 and set(picks.tolist()) == {3, 4, 5, 6}
