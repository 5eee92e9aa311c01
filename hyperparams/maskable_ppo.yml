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

iarc_gym/Mission7aMacro-Herd1-v0:
  # from scratch (baselines/learned/from_scratch), as ppo.yml's entry for the same rung
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_steps: 128
  batch_size: 512
  n_epochs: 4
  gamma: 0.99
  learning_rate: !!float 3e-4
