# The learning rate of the comfort recipe on the paper's car (docs/training.md, "The
# learning rate on the paper's car"): hyperparams/ppo_linear_comfort.yml (w_travel 0.1, 5M
# steps, learning rate 1e-3) at the learning rates 1e-3, 5e-4, 3e-4 and 1e-4 and at 1e-3
# decaying linearly to 0 (rl-zoo3's lin_1e-3), on the blind observation,
# training seeds 1000 and 1001 (the searches' seeds; the benchmark trains seeds 0-4). The
# runs are scored by the classical controllers' tuning criterion on training-range roads:
# python -m experiments.reward_weights --vehicle paper --agents DIR/runs/*
# python -m agents.sweep sweeps/learning_rate_paper.yaml --storage /abs/path/sweep-lr-paper
name: learning-rate-paper
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_comfort.yml]
  algo_kwargs.learning_rate: [0.001, 0.0005, 0.0003, 0.0001, "lin_1e-3"]
  seed: [1000, 1001]
train:
  observation: blind
  vehicle: paper
  eval_freq: 500000
  checkpoint_freq: 1000000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 1
