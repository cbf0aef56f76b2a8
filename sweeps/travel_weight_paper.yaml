# The training reward's travel weight of the linear-actor PPO recipe on the paper's car
# (docs/training.md, "The training reward's travel weight"): sweeps/travel_weight.yaml's grid
# with the vehicle `paper`: hyperparams/ppo_linear_10m.yml at 5M steps with the reward's
# w_travel (the recipe's env_kwargs; the environment's is 1) at five values, on the blind
# observation, training seed 1000 (the searches' seed; the benchmark trains seeds 0-4). The
# runs are scored by the classical controllers' tuning criterion on training-range roads:
# python -m experiments.reward_weights --vehicle paper --agents DIR/runs/*
# python -m agents.sweep sweeps/travel_weight_paper.yaml --storage /abs/path/sweep-travel-weight-paper
name: travel-weight-paper
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_10m.yml]
  algo_kwargs.env_kwargs: ["dict(w_travel=1.0)", "dict(w_travel=0.5)", "dict(w_travel=0.2)",
                           "dict(w_travel=0.1)", "dict(w_travel=0.05)"]
train:
  observation: blind
  vehicle: paper
  seed: 1000
  eval_freq: 500000
  checkpoint_freq: 1000000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 1
