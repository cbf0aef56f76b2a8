# The comfort recipe at 5e-4 without the preview's validity flags in the policy's
# observation (hyperparams/ppo_linear_comfort_halflr_no_flags.yml) on the true previews: the
# perfect estimate (oracle_rear, the true road in the estimated entries) and the oracle
# preview, the paper's car x 5 training seeds, two at a time on two cores (docs/training.md,
# "The estimated agents' cold start"). Its blind agents are the comfort recipe's at 5e-4:
# the blind observation has no flags.
# python -m agents.sweep sweeps/benchmark_comfort_halflr_no_flags_oracles_paper.yaml --storage /abs/path/sweep-halflr-no-flags-oracles
name: benchmark_comfort_halflr_no_flags_oracles_paper
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_comfort_halflr_no_flags.yml]
  observation: [oracle_rear, oracle]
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
