# The learned agents of the benchmark (docs/training.md): PPO with the recipe of
# hyperparams/ppo.yml, 3 observation modes x 2 vehicles x 5 training seeds = 30 trials of
# 2M steps each, the same budget for all, two at a time on two cores (about 45 minutes).
# python -m agents.sweep sweeps/benchmark.yaml --storage /abs/path/sweep-benchmark
# then, per vehicle:
# python -m agents.evaluate --vehicle paper --controllers passive,added-damping,skyhook,\
#   groundhook,hybrid,lqr,lqr-preview,lqr-preview-estimated,/abs/path/sweep-benchmark
name: benchmark
timesteps: 2000000
grid:
  algo: [ppo]
  observation: [blind, estimated, oracle]
  vehicle: [paper, passenger_car_25ms]
  seed: [0, 1, 2, 3, 4]
train:
  eval_freq: 200000
  checkpoint_freq: 500000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 2
