# The comfort recipe at half its learning rate (hyperparams/ppo_linear_comfort_halflr.yml,
# 5e-4, the paper car's rate) with the preview's validity flags taken out of the policy's
# observation (agents.preview_flags.DropValidityFlagsWrapper, before the mount-velocity
# features), as hyperparams/ppo_linear_comfort_no_flags.yml does at 1e-3.
#   python train.py --hyperparams hyperparams/ppo_linear_comfort_halflr_no_flags.yml \
#       --observation estimated --vehicle paper
#   python -m rl_zoo3.train --algo ppo --env road_env/HalfCar-v0 --gym-packages road_env \
#       --conf-file hyperparams/ppo_linear_comfort_halflr_no_flags.yml \
#       --env-kwargs observation:"'estimated'"
# Why: the observation normalisation maps the flags' 0 of an estimator that is not ready to
# its clip (docs/training.md, "The estimated agents' cold start").
road_env/HalfCar-v0:
  n_envs: 64
  n_timesteps: !!float 5e6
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
    - agents.preview_flags.DropValidityFlagsWrapper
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
