"""``planner_macro``: the greedy planner's choice named as a Mission7aMacro-v0 action
(docs/training.md): the slot of the target it works on, a block when it would block, the
wait when it has none; and it herds where a random choice of skills does not."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from macro_helpers import mean_herded

from iarc_gym import agents
from iarc_gym.envs.obs import relative_order

MACRO = "iarc_gym/Mission7aMacro-v0"


def _venv(n=6, **kw):
    venv = gym.make_vec(MACRO, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    obs, _ = venv.reset(seed=11)
    return venv, obs


def test_each_action_names_the_planners_target_and_skill():
    venv, obs = _venv(airborne=True)
    pol = agents.make("planner_macro", venv)
    task = venv.unwrapped.task
    n = task.rules.n_targets
    seen = set()
    for _ in range(60):
        act = pol(obs)
        j, blk = pol.planner.target, pol.planner.blocking
        order = relative_order(task.inner.state, 0)
        masks = venv.unwrapped.action_masks()
        assert masks[np.arange(len(act)), act].all()  # only skills that can start
        for w, a in enumerate(act):
            if j[w] < 0:
                assert a == 2 * n
                continue
            assert order[w, a % n] == j[w] and (a >= n) == bool(blk[w])
            seen.add("block" if blk[w] else "touch")
        obs, *_ = venv.step(act)
    assert seen == {"touch", "block"}


def test_the_planners_choices_herd_more_than_random_ones():
    herded = {}
    for name in ("planner_macro", "random"):
        venv, obs = _venv(n=4, n_obstacles=0, time_limit=120.0, airborne=True)
        herded[name] = mean_herded(name, venv, obs)
    assert herded["planner_macro"] > herded["random"] + 0.5, herded


def test_it_flies_only_the_macro_env():
    with pytest.raises(TypeError, match="Mission7aMacro-v0"):
        agents.make("planner_macro", gym.make("iarc_gym/Mission7a-v0"))
    venv, obs = _venv(n=2)
    with pytest.raises(ValueError, match="2 worlds"):
        agents.make("planner_macro", venv)(np.zeros((3, obs.shape[1])))
    assert "planner_macro" in agents.names(MACRO) and "planner_macro" not in agents.names(
        "iarc_gym/Mission7a-v0"
    )
