# The comfort recipe (hyperparams/ppo_linear_comfort.yml: the linear-actor PPO with the
# training reward's w_travel 0.1, 5M steps) at half its learning rate, 5e-4, rl-zoo3's
# hyperparameter format.
#   python train.py --hyperparams hyperparams/ppo_linear_comfort_halflr.yml --vehicle paper
#   python -m rl_zoo3.train --algo ppo --env road_env/HalfCar-v0 --gym-packages road_env \
#       --conf-file hyperparams/ppo_linear_comfort_halflr.yml
# Why: on the paper's car (1-3 % modal damping) the comfort recipe's 1e-3 lets some training
# seeds drift away from their first policy; the learning-rate search on that car
# (sweeps/learning_rate_paper.yaml, seeds 1000 and 1001, scored by
# python -m experiments.reward_weights) picked 5e-4: docs/training.md, "The comfort recipe on
# the paper's car".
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
  learning_rate: !!float 5e-4
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: -1
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[], vf=[64, 64]))"
