# PPO hyperparameters in RL Zoo's format (rl_zoo3 --conf-file hyperparams/ppo.yml).
# `iarc-gym train --algo ppo --env ID` reads the same entries.
iarc_gym/Intercept-v0:
  # `iarc-gym train --bc pfpn_safe --steps 0` clones the pfpn_safe guidance law (behaviour
  # cloning with DAgger; the shipped ppo_intercept); PPO from this entry alone learns from
  # scratch. The benchmark's field: random obstacles, a randomly turning target
  env_kwargs:
    layout: random
    target_motion: random
    task_params:
      time_penalty: -0.1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_envs: 16
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-1.0)"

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

iarc_gym/Mission7aMacro-Herd1-v0:
  # the ladder's first macro rung (docs/ladder.md): a small MLP learns it from scratch in
  # a couple of minutes on 2 cores
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_steps: 128
  batch_size: 512
  n_epochs: 4
  gamma: 0.99
  learning_rate: !!float 3e-4

iarc_gym/X8Velocity-v0:
  # `iarc-gym train --bc x8_pd` first clones the actor from the x8_pd velocity loop
  # (behaviour cloning with DAgger); PPO then fine-tunes it with a small step size.
  # Half the setpoints are hover holds: the clone's bias at zero speed is what makes
  # the X8 drift in a hover
  env_kwargs:
    hold_fraction: 0.5
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  learning_rate: !!float 3e-5
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-3.0)"

mission7b_v0:
  # self-play (iarc_gym.multiagent.sb3.SelfPlayVecEnv: one shared policy in both seats,
  # zero-sum rewards), a residual on the planner; `iarc-gym train` only (RL Zoo trains
  # Gymnasium ids); evaluated during training against pfpn
  env_wrapper:
    - iarc_gym.agents.residual.ResidualAction:
        base: planner
        scale: 0.3
  n_envs: 32
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-1.5)"

iarc_gym/Mission7a-Herd1-v0:
  # from scratch (baselines/learned/from_scratch): the native backend's frame and terms
  # (hyperparams/ppo_native.yml) on SB3's PPO, 64 worlds
  env_kwargs:
    obs_frame: relative
    shaping: {progress: 5.0, proximity: 1.0}
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_steps: 64
  batch_size: 1024
  n_epochs: 4
  gamma: 0.995
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.ReLU, log_std_init=-0.5)"
