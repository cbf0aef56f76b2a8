# The shipped blind agents of hyperparams/ppo_linear_comfort_halflr_10m.yml (the comfort
# recipe at 5e-4 with 10M steps) on the paper's car, 5 training seeds, two at a time on two
# cores (docs/training.md, "The comfort recipe on the paper's car").
# python -m agents.sweep sweeps/benchmark_comfort_halflr_10m_paper.yaml --storage /abs/path/sweep-10m
name: benchmark_comfort_halflr_10m_paper
timesteps: 10000000
grid:
  hyperparams: [hyperparams/ppo_linear_comfort_halflr_10m.yml]
  seed: [0, 1, 2, 3, 4]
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
