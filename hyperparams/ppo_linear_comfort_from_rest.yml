# The comfort recipe (hyperparams/ppo_linear_comfort.yml) with every training drive started
# from rest (env_kwargs warmup_seconds 0; the registered id drives 10 s passively first).
#   python train.py --hyperparams hyperparams/ppo_linear_comfort_from_rest.yml --observation estimated
#   python -m rl_zoo3.train --algo ppo --env road_env/HalfCar-v0 --gym-packages road_env \
#       --conf-file hyperparams/ppo_linear_comfort_from_rest.yml --env-kwargs observation:"'estimated'"
# Why: after the registered warm-up the online estimator is ready when an episode starts, so
# an agent trained on it never sees the estimated preview before the estimator is ready
# (every entry and every validity flag 0). From rest, the evaluation's start, the comfort
# recipe's estimated agents meet that input for the first 10 s and answer it with
# 1.3-1.4 kN RMS of force (docs/training.md, "The estimated agents' cold start"). Here the
# first episode of every drive (one in six) starts from rest.
road_env/HalfCar-v0:
  n_envs: 64
  n_timesteps: !!float 5e6
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.995}"
  env_kwargs:
    w_travel: 0.1
    warmup_seconds: 0.0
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
