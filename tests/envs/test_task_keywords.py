"""A task that subclasses Mission7Batch and hands ``**kw`` on keeps every parent keyword
(iarc_gym.envs.task.keyword_parameters), through gym.make and gym.make_vec."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest

from iarc_gym.envs.faces import TaskEnv, TaskVectorEnv
from iarc_gym.envs.mission7a import Mission7Batch
from iarc_gym.envs.task import keyword_names


class OptionBatch(Mission7Batch):
    """Mission 7a with one option of its own (a test task)."""

    def __init__(self, n_worlds: int, my_option: float = 1.0, **kw) -> None:
        super().__init__(n_worlds, **kw)
        self.my_option = my_option


class OptionEnv(TaskEnv):
    task_class = OptionBatch


class OptionVectorEnv(TaskVectorEnv):
    task_class = OptionBatch


ID = "iarc_gym_tests/Option-v0"
if ID not in gym.registry:
    gym.register(id=ID, entry_point=OptionEnv, vector_entry_point=OptionVectorEnv)

PARENT = keyword_names(Mission7Batch)
GIVEN = dict(
    rules="thesis", dt=0.05, uav_model="x8", shaping=True, shaping_gamma=0.99, obs_frame="relative"
)


def test_the_subclass_takes_its_own_and_every_parent_keyword():
    names = keyword_names(OptionBatch)
    assert names[0] == "my_option" and names[1:] == PARENT
    assert set(GIVEN) == set(PARENT)  # the test gives every parent keyword
    sig = inspect.signature(OptionEnv)
    assert {"my_option", *PARENT} <= set(sig.parameters)
    assert sig.parameters["dt"].default == 0.1


@pytest.mark.parametrize("vector", [False, True])
def test_gym_make_passes_every_parent_keyword_to_the_task(vector):
    kw = dict(GIVEN, my_option=2.5)
    if vector:
        env = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    else:
        env = gym.make(ID, **kw)
    task = env.unwrapped.task
    assert task.my_option == 2.5 and task.dt == 0.05 and task.rules.name == "thesis"
    assert task.uav.name == "x8" and task.obs_frame == "relative"
    assert task.shaping_gamma == 0.99 and task.shaping["progress"] > 0
    obs, _ = env.reset(seed=1)
    assert np.all(np.isfinite(obs))
    env.close()


def test_an_unknown_keyword_is_named_with_the_valid_ones():
    with pytest.raises(TypeError, match=r"bogus.*dt"):
        gym.make(ID, bogus=1)
