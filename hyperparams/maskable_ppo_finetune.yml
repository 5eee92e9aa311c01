# Fine-tuning a MaskablePPO policy from its clone (iarc-gym train --init POLICY
# --critic-warmup STEPS --hyperparams hyperparams/maskable_ppo_finetune.yml): small steps
# (learning rate 3e-5, clip 0.1, no entropy bonus) so that the clone's choices move
# slowly, large batches, a longer horizon than training from scratch (gamma 0.99 per
# decision of at most 0.5 s); docs/training.md, "Fine-tuning a policy".
iarc_gym/Mission7aMacro-v0:
  n_envs: 64
  n_timesteps: !!float 1.5e6
  policy: MlpPolicy
  n_steps: 64
  batch_size: 2048
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-5
  clip_range: 0.1
  ent_coef: 0.0
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  policy_kwargs: "dict(net_arch=[256, 256])"
