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
