# hyperparams/ppo_linear_comfort_halflr.yml (the comfort recipe at learning rate 5e-4) with a
# 10M-step budget, rl-zoo3's hyperparameter format.
#   python train.py --hyperparams hyperparams/ppo_linear_comfort_halflr_10m.yml --vehicle paper
# Why: on the paper's car the 5M-step runs' validation returns are still rising at 5M for some
# training seeds: docs/training.md, "The comfort recipe on the paper's car".
road_env/HalfCar-v0:
  n_envs: 64
  n_timesteps: !!float 1e7
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
  env_kwargs:
    w_travel: 0.1
  env_wrapper:
    - agents.training.RandomRoadWrapper:
        classes: A,B,C,D,E
        speeds: "10:30"
        events: none,bump,pothole
        episodes_per_drive: 6
    - agents.training.RoadScaledReward
    - agents.features.MountVelocityWrapper
  n_steps: 256
  batch_size: 4096
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.98
  learning_rate: !!float 5e-4
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: -1
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[], vf=[64, 64]))"
