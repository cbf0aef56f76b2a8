# The comfort recipe on the paper's car at the learning rate its search picked
# (sweeps/learning_rate_paper.yaml; docs/training.md, "The learning rate on the paper's car"):
# hyperparams/ppo_linear_comfort.yml with learning rate 5e-4, blind observation, the
# benchmark's training seeds 0-4 (the shipped family's budget: 5M steps). Evaluated beside the
# shipped family and the classical controllers on the evaluation protocol:
# python -m agents.evaluate --vehicle paper --controllers passive,added-damping,lqr,DIR,
#     agents/shipped/paper/ppo_linear_comfort-blind-s0,... --episodes 5 --seed 0 --out OUT
# python -m agents.sweep sweeps/comfort_lr_paper.yaml --storage /abs/path/sweep-comfort-lr-paper
name: comfort-lr-paper
timesteps: 5000000
grid:
  hyperparams: [hyperparams/ppo_linear_comfort.yml]
  algo_kwargs.learning_rate: [0.0005]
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
