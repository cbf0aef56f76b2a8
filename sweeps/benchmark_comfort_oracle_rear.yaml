# The comfort family (hyperparams/ppo_linear_comfort.yml, w_travel 0.1) on the "oracle_rear"
# observation: the estimated mode's entries from the true road, what a perfect estimator would
# give. Same budget, seeds and vehicles as sweeps/benchmark_comfort.yaml, whose blind, oracle
# and estimated agents it completes (docs/training.md).
# python -m agents.sweep sweeps/benchmark_comfort_oracle_rear.yaml --storage /abs/path/sweep-rear
name: benchmark_comfort_oracle_rear
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_comfort.yml]
  observation: [oracle_rear]
  vehicle: [passenger_car_25ms, paper]
  seed: [0, 1, 2, 3, 4]
train:
  eval_freq: 500000
  checkpoint_freq: 1000000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 2
