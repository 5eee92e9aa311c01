# MaskablePPO (sb3-contrib) hyperparameters in RL Zoo's format.
iarc_gym/Mission7aMacro-v0:
  # one decision per skill, at most 0.5 s (MacroParams.replan); the skill loop waits for
  # every world's skill to end, so many worlds at once keep the CPU busy
  n_envs: 64
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.01
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  policy_kwargs: "dict(net_arch=[256, 256])"
