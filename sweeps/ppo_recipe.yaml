# The search behind hyperparams/ppo.yml (docs/training.md): Optuna's TPE through Ray Tune,
# 10 trials of 1M steps of PPO on the blind observation of the paper's car, the other
# settings the recipe's. Score: the best validation return (the recipe's road-scaled
# reward, on the validation roads of training seed 1000; the evaluation roads are never
# used). Two trials at a time on two cores: about 12 minutes.
# python -m agents.sweep sweeps/ppo_recipe.yaml --storage /abs/path/sweep-ppo-recipe
name: ppo-recipe
timesteps: 1000000
grid:
  algo: [ppo]
search:
  algorithm: optuna
  metric: best_mean_reward
  mode: max
  num_samples: 10
  space:
    algo_kwargs.learning_rate: {loguniform: [2.0e-5, 3.0e-4]}
    algo_kwargs.gae_lambda: {choice: [0.95, 0.98, 0.99]}
    algo_kwargs.gamma: {choice: [0.99, 0.995, 0.998]}
    algo_kwargs.n_epochs: {choice: [5, 10]}
train:
  observation: blind
  seed: 1000
  eval_freq: 100000
  checkpoint_freq: 500000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 1
