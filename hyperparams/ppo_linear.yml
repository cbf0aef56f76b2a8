# PPO with a linear actor for road_env/HalfCar-v0 (rl-zoo3's hyperparameter format):
# hyperparams/ppo.yml with the policy a linear map of the (normalised) inputs, the critic an
# MLP, and a learning rate of 1e-3.
#   python train.py --hyperparams hyperparams/ppo_linear.yml
#   python -m rl_zoo3.train --algo ppo --env road_env/HalfCar-v0 --gym-packages road_env \
#       --conf-file hyperparams/ppo_linear.yml
# Why (a linear map of the agent's inputs holds LQG; the variants measured on training
# roads, one seed each; an Optuna search, sweeps/ppo_linear_recipe.yaml, found no better
# learning rate, gae_lambda, gamma or n_epochs): docs/training.md, "Why PPO stays short of LQG".
road_env/HalfCar-v0:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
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
