# The paper-scale study (docs/sweeps.md has its cost): 3 algorithms x 3 observation modes
# (blind, estimated, oracle) x 2 vehicles x 5 seeds = 90 trials of 120k steps
# (the budget of the shipped agents, docs/evaluation.md).
# On a cluster: python -m agents.sweep sweeps/study.yaml --storage /shared/sweep-study --address auto
name: study
timesteps: 120000
grid:
  algo: [sac, td3, ppo]
  observation: [blind, estimated, oracle]
  vehicle: [paper, typical_passenger_car]
  seed: [0, 1, 2, 3, 4]
train:
  eval_freq: 10000
  checkpoint_freq: 10000
resources_per_trial: {cpu: 1}
max_concurrent_trials: 90
max_failures: 3
