# TD3 recipe for road_env/HalfCar-v0 (rl-zoo3's hyperparameter format).
# train.py reads it (python train.py --algo td3), and so does rl-zoo3:
#   python -m rl_zoo3.train --algo td3 --env road_env/HalfCar-v0 --gym-packages road_env \
#       --conf-file hyperparams/td3.yml
# How it was found, and what each setting is for: docs/training.md. learning_rate, gamma,
# tau and batch_size: the best trial of sweeps/td3_recipe.yaml (100k steps, one seed).
road_env/HalfCar-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - agents.training.RandomRoadWrapper:
        classes: A,B,C,D,E
        speeds: "10:30"
        events: none,bump,pothole
        episodes_per_drive: 6
    - agents.training.RoadScaledReward
    - agents.features.MountVelocityWrapper
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 512
  gamma: 0.99
  tau: 0.02
  learning_rate: !!float 2.65e-3
  train_freq: 1
  gradient_steps: 4
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256])"
