# PPO with a linear actor trained on a reward that weighs suspension travel at 0.1 (the
# environment's weight is 1), rl-zoo3's hyperparameter format: hyperparams/ppo_linear_10m.yml
# at 5M steps with env_kwargs w_travel 0.1 (training and validation envs only; evaluation
# scores the environment's own reward).
#   python train.py --hyperparams hyperparams/ppo_linear_comfort.yml
#   python -m rl_zoo3.train --algo ppo --env road_env/HalfCar-v0 --gym-packages road_env \
#       --conf-file hyperparams/ppo_linear_comfort.yml
# Why: the classical controllers' gains are chosen by seat a_w with limits on tyre load and
# rattle-space time, not by the environment's reward; the travel weight was chosen by that same
# criterion on training-range roads (sweeps/travel_weight.yaml, scored by
# python -m experiments.reward_weights): docs/training.md, "The training reward's travel weight".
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
