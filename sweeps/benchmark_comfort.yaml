# Linear-actor PPO agents trained on the comfort-weighted reward (hyperparams/ppo_linear_comfort.yml,
# w_travel 0.1), every observation mode x both benchmark vehicles x 5 training seeds, two at a
# time on two cores (docs/training.md).
# python -m agents.sweep sweeps/benchmark_comfort.yaml --storage /abs/path/sweep-comfort
name: benchmark_comfort
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_comfort.yml]
  observation: [blind, oracle, estimated]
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
