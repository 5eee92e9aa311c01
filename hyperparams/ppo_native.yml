# PPO of `iarc-gym train --backend native` (iarc_gym/training/native.py): one entry per env
# id, keys of NativePPOParams (an id without an entry takes its defaults) and the env's
# keyword arguments (`env_kwargs`, as in RL Zoo's files). Plain data.
#
# Every entry learns in the relative frame (targets, obstacles and edges as seen from the
# UAV, docs/training.md) with the potential-based progress and proximity terms
# (docs/rewards.md): in the goal frame the same PPO herded nothing on Herd1 in 10 million
# steps, in the relative frame it herded the target in most episodes after 5 million.
iarc_gym/Mission7a-Herd1-v0:
  env_kwargs: &learner
    obs_frame: relative
    shaping: {progress: 5.0, proximity: 1.0}
  n_envs: 1024
  n_steps: 64
  n_timesteps: !!float 1e7
  n_epochs: 4
  n_minibatches: 4
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  net_arch: [64, 64]
  activation: relu
  log_std_init: -0.5

iarc_gym/Mission7a-Herd3-v0:
  env_kwargs: *learner
  n_envs: 1024
  n_steps: 64
  n_timesteps: !!float 2e7
  gamma: 0.995
  net_arch: [64, 64]
  activation: relu

iarc_gym/Mission7a-Herd3Obstacles-v0:
  env_kwargs: *learner
  n_envs: 1024
  n_steps: 64
  n_timesteps: !!float 2e7
  gamma: 0.995
  net_arch: [64, 64]
  activation: relu

iarc_gym/Mission7a-Herd10-v0:
  env_kwargs: *learner
  n_envs: 1024
  n_steps: 64
  n_timesteps: !!float 5e7
  gamma: 0.995
  net_arch: [64, 64]
  activation: relu

iarc_gym/Mission7a-v0:
  env_kwargs: *learner
  n_envs: 1024
  n_steps: 64
  n_timesteps: !!float 5e7
  gamma: 0.995
  net_arch: [64, 64]
  activation: relu
