# The comfort recipe at half its learning rate (hyperparams/ppo_linear_comfort_halflr.yml,
# 5e-4) on the paper's car, every observation mode x 5 training seeds, two at a time on two
# cores (docs/training.md, "The comfort recipe on the paper's car").
# python -m agents.sweep sweeps/benchmark_comfort_halflr_paper.yaml --storage /abs/path/sweep-halflr
name: benchmark_comfort_halflr_paper
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_comfort_halflr.yml]
  observation: [blind, oracle, oracle_rear, estimated]
  seed: [0, 1, 2, 3, 4]
train:
  vehicle: paper
  eval_freq: 500000
  checkpoint_freq: 1000000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 2
