# The comfort recipe (hyperparams/ppo_linear_comfort.yml) on the estimated preview of
# "wheel_eom_delay_hp": the default estimator with its entries high-passed at 0.1 Hz
# (estimators.online.high_passed_preview), in training and in evaluation.
#   python train.py --hyperparams hyperparams/ppo_linear_comfort_hp.yml --observation estimated
#   python -m rl_zoo3.train --algo ppo --env road_env/HalfCar-v0 --gym-packages road_env \
#       --conf-file hyperparams/ppo_linear_comfort_hp.yml --env-kwargs observation:"'estimated'"
# Why: the estimated agents of the comfort recipe drive class-A roads worse than the tuned
# added damper, with more suspension travel than on the true preview; the estimate's error
# has a slow part (sensor noise through the double integrations), whose slowest part the
# high-pass attenuates (docs/training.md, "The estimated preview's slow error").
road_env/HalfCar-v0:
  n_envs: 64
  n_timesteps: !!float 5e6
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
  env_kwargs:
    w_travel: 0.1
    estimator: wheel_eom_delay_hp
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
  learning_rate: !!float 1e-3
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: -1
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[], vf=[64, 64]))"
