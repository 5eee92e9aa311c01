# MaskablePPO from random weights on the full macro env (baselines/learned/from_scratch):
# the recipe that solves Mission7aMacro-Herd1-v0 in about a minute (maskable_ppo.yml),
# with more worlds and decisions
iarc_gym/Mission7aMacro-v0:
  n_envs: 32
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  n_steps: 128
  batch_size: 1024
  n_epochs: 4
  gamma: 0.99
  learning_rate: !!float 3e-4
  normalize: "{'norm_obs': True, 'norm_reward': False}"
