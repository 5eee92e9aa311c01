# PPO hyperparameters in RL Zoo's format (rl_zoo3 --conf-file hyperparams/ppo.yml).
# `iarc-gym train --algo ppo --env ID` reads the same entries.
iarc_gym/Intercept-v0:
  n_envs: 16
  n_timesteps: !!float 6e5
  policy: MlpPolicy
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[128, 128])"

iarc_gym/Mission7a-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  learning_rate: !!float 3e-4
  ent_coef: 0.001
  policy_kwargs: "dict(net_arch=[256, 256])"

iarc_gym/X8Velocity-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128])"
