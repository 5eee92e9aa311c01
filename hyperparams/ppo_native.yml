# PPO of `iarc-gym train --backend native` (iarc_gym/training/native.py): one entry per env
# id, keys of NativePPOParams (an id without an entry takes its defaults). Plain data.
iarc_gym/Mission7a-v0:
  n_envs: 1024
  n_steps: 64
  n_timesteps: !!float 5e7
  n_epochs: 4
  n_minibatches: 4
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  net_arch: [64, 64]
  activation: relu
  log_std_init: -0.5
