"""Training with Stable-Baselines3 and RL Zoo: `iarc-gym train` (the SB3 and the native
backends), SB3's PPO on the suite's batched VecEnv, RL Zoo's own trainer on the same
hyperparameter file, and loading the model files back safely (docs/tutorials/training.md).
Needs the `train` extra: pip install 'iarc-gym[train]'."""

import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import rl_zoo3  # noqa: F401  (RL Zoo, run below as `python -m rl_zoo3.train`: the `train` extra)

import iarc_gym  # noqa: F401  (registers the iarc_gym/... ids)
from iarc_gym.cli import main as iarc_gym_cli

SMALL = os.environ.get("IARC_GYM_TUTORIAL_SMALL") == "1"  # the tests' small budget

# --8<-- [start:train]
# iarc-gym train --algo ppo --env iarc_gym/Intercept-v0 --seed 0 --out runs/ppo_intercept
small = ["--steps", "256", "--n-envs", "2", "--eval-episodes", "1", "--quiet"] if SMALL else []
if SMALL:  # short episodes, so the evaluations during training are short too
    small += ["--env-kwargs", "max_episode_steps=20"]
rc = iarc_gym_cli(
    [
        "train",
        "--algo",
        "ppo",
        "--env",
        "iarc_gym/Intercept-v0",
        "--seed",
        "0",
        "--out",
        "runs/ppo_intercept",
        *small,
    ]
)
assert rc == 0
print(sorted(os.listdir("runs/ppo_intercept")))  # model.zip, card.json, curve.png, ...
# --8<-- [end:train]

# --8<-- [start:native]
# iarc-gym train --backend native --env iarc_gym/Mission7a-Herd1-v0 --out runs/herd1
small = ["--steps", "2048", "--n-envs", "64", "--eval-episodes", "1", "--quiet"] if SMALL else []
rc = iarc_gym_cli(
    [
        "train",
        "--backend",
        "native",
        "--env",
        "iarc_gym/Mission7a-Herd1-v0",
        "--out",
        "runs/herd1",
        *small,
    ]
)
assert rc == 0
# --8<-- [end:native]

# --8<-- [start:sb3]
from stable_baselines3 import PPO  # noqa: E402

from iarc_gym.envs.sb3 import make_sb3_vec_env  # noqa: E402

venv = make_sb3_vec_env("iarc_gym/Intercept-v0", num_envs=4 if SMALL else 64, seed=0)
model = PPO("MlpPolicy", venv, n_steps=32 if SMALL else 256, batch_size=64, seed=0, verbose=0)
model.learn(total_timesteps=256 if SMALL else 200_000)
model.save("runs/sb3_intercept/model.zip")
venv.close()
# --8<-- [end:sb3]

# --8<-- [start:load]
from iarc_gym.agents.learned import LearnedPolicy  # noqa: E402

env = gym.make("iarc_gym/Intercept-v0")
# a file you made yourself: loading a .zip unpickles it, so trust=True says you trust it
# (the card beside it, card.json, names the algorithm and the observation statistics)
policy = LearnedPolicy(env, "runs/ppo_intercept/model.zip", trust=True)
obs, info = env.reset(seed=0)
episode_return = 0.0
for _ in range(50 if SMALL else 10_000):
    obs, reward, terminated, truncated, info = env.step(policy(obs))
    episode_return += float(reward)
    if terminated or truncated:
        break
print("return of the trained policy:", episode_return)
# a file without a card names its algorithm
policy = LearnedPolicy(env, "runs/sb3_intercept/model.zip", trust=True, algo="ppo")
print("its first action:", np.round(policy(env.reset(seed=1)[0]), 3))
env.close()
# --8<-- [end:load]

# --8<-- [start:zoo]
# python -m rl_zoo3.train --algo ppo --env iarc_gym/Intercept-v0 --gym-packages iarc_gym \
#     --conf-file hyperparams/ppo.yml
from iarc_gym.training.train import HYPERPARAMS_DIR  # noqa: E402  (the repository's hyperparams/)

hyperparams = HYPERPARAMS_DIR / "ppo.yml"
zoo = [
    sys.executable,
    "-m",
    "rl_zoo3.train",
    "--algo",
    "ppo",
    "--env",
    "iarc_gym/Intercept-v0",
    "--gym-packages",
    "iarc_gym",
    "--conf-file",
    str(hyperparams),
    "-f",
    "logs",
    "--seed",
    "0",
]
if SMALL:
    zoo += ["-n", "256", "--eval-freq", "-1", "--hyperparams", "n_envs:2"]
subprocess.run(zoo, check=True)
# --8<-- [end:zoo]
