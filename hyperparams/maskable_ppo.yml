# MaskablePPO (sb3-contrib) hyperparameters in RL Zoo's format.
iarc_gym/Mission7aMacro-v0:
  n_envs: 16
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_steps: 64
  batch_size: 256
  n_epochs: 5
  gamma: 0.98
  learning_rate: !!float 3e-4
  ent_coef: 0.01
  policy_kwargs: "dict(net_arch=[256, 256])"
