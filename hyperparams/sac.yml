# SAC hyperparameters in RL Zoo's format.
iarc_gym/Intercept-v0:
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  gamma: 0.995
  train_freq: 4
  gradient_steps: 4
  learning_starts: 2000
  policy_kwargs: "dict(net_arch=[128, 128])"

iarc_gym/X8Velocity-v0:
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  gamma: 0.99
  train_freq: 4
  gradient_steps: 4
  learning_starts: 2000
  policy_kwargs: "dict(net_arch=[128, 128])"

iarc_gym/Mission7a-Herd1-v0:
  # from scratch (baselines/learned/from_scratch): the relative frame and the progress and
  # proximity terms, as the PPO entries
  env_kwargs:
    obs_frame: relative
    shaping: {progress: 5.0, proximity: 1.0}
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  train_freq: 1
  gradient_steps: 1
  learning_starts: 5000
  policy_kwargs: "dict(net_arch=[64, 64])"
