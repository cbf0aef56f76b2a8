# The training reward's tyre-load weight of the comfort-weighted linear-actor PPO recipe
# (docs/training.md, "The training reward's tyre-load weight"): hyperparams/ppo_linear_10m.yml
# at 5M steps with the reward's w_travel at 0.1 (hyperparams/ppo_linear_comfort.yml) and
# w_tyre_load (the environment's is 1) at four values, on the blind observation of the
# realistic car, training seed 1000 (the searches' seed; the benchmark trains seeds 0-4).
# w_tyre_load 1 is run 00003 of sweeps/travel_weight.yaml. The runs are scored by the
# classical controllers' tuning criterion on training-range roads:
# python -m experiments.reward_weights --vehicle passenger_car_25ms --agents DIR/runs/*
# python -m agents.sweep sweeps/tyre_load_weight.yaml --storage /abs/path/sweep-tyre-load-weight
name: tyre-load-weight
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_10m.yml]
  algo_kwargs.env_kwargs: ["dict(w_travel=0.1, w_tyre_load=0.5)",
                           "dict(w_travel=0.1, w_tyre_load=0.2)",
                           "dict(w_travel=0.1, w_tyre_load=0.1)",
                           "dict(w_travel=0.1, w_tyre_load=0.05)"]
train:
  observation: blind
  vehicle: passenger_car_25ms
  seed: 1000
  eval_freq: 500000
  checkpoint_freq: 1000000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 1
