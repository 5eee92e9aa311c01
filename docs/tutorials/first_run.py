"""First run: make Mission7a-v0, step it, read the observation by field name, compare it
with the world's state, then step thousands of worlds at once (docs/tutorials/first_run.md)."""

import os

import gymnasium as gym
import numpy as np

import iarc_gym  # noqa: F401  (registers the iarc_gym/... ids)

SMALL = os.environ.get("IARC_GYM_TUTORIAL_SMALL") == "1"  # the tests' small budget

# --8<-- [start:single]
env = gym.make("iarc_gym/Mission7a-v0")
obs, info = env.reset(seed=0)
print("observation:", obs.shape, obs.dtype, "action space:", env.action_space)
for _ in range(200):
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    if terminated or truncated:
        obs, info = env.reset()
# --8<-- [end:single]

# --8<-- [start:fields]
layout = env.unwrapped.layout  # the observation's fields, by name (iarc_gym.layout)
print(layout.table())  # field | shape | bounds | scale | meaning
targets = layout.value(obs, "target_pos")  # in metres, unscaled
uav = layout.value(obs, "uav_pos")
print("UAV at", uav, "first target at", targets[0])
# --8<-- [end:fields]

# --8<-- [start:truth]
state = env.unwrapped.world_state()  # the simulator's truth, not what a policy sees
print("world state keys:", sorted(state))
print("targets (truth):", np.asarray(state["target_pos"])[:2])
print("score so far:", info["score"])
env.close()
# --8<-- [end:truth]

# --8<-- [start:vector]
num_envs = 64 if SMALL else 4096
venv = gym.make_vec(
    "iarc_gym/Mission7a-v0", num_envs=num_envs, vectorization_mode="vector_entry_point"
)
obs, info = venv.reset(seed=0)  # world i gets seed 0 + i
for _ in range(100):
    obs, reward, terminated, truncated, info = venv.step(venv.action_space.sample())
print("batched observation:", obs.shape, "mean reward:", float(np.mean(reward)))
venv.close()
# --8<-- [end:vector]
