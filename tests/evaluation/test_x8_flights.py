"""evaluation/x8.py: the X8Velocity-v0 protocol checks the policy's output as a face does."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.envs.x8_velocity import X8VelocityVectorEnv
from iarc_gym.evaluation.x8 import X8Protocol, _fly


@pytest.mark.parametrize(
    ("answer", "error", "match"),
    [
        (np.full((2, 4), np.nan), ValueError, "the policy's actions.*NaN"),
        (np.zeros((2, 3)), ValueError, "the policy's actions.*shape"),
        (np.zeros(8), ValueError, "the policy's actions.*shape"),
        (np.full((2, 4), "0"), TypeError, "the policy's actions"),
    ],
)
def test_a_bad_answer_of_the_policy_is_refused_before_the_world_moves(answer, error, match):
    venv = X8VelocityVectorEnv(num_envs=2, episode_seconds=20.0)
    venv.reset(seed=[0, 1])
    pos, t = venv.task.pos.copy(), venv.task.time.copy()
    with pytest.raises(error, match=match):
        _fly(venv.task, lambda obs: answer, X8Protocol())
    np.testing.assert_array_equal(venv.task.pos, pos)
    np.testing.assert_array_equal(venv.task.time, t)
    assert np.isfinite(venv.task.vel).all()
    venv.close()
