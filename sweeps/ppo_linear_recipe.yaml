# The search behind hyperparams/ppo_linear.yml's settings (docs/training.md): Optuna's TPE
# through Ray Tune, 16 trials of the linear-actor recipe's 2M steps on the blind observation
# of the realistic car (passenger_car_25ms, where the blind target is set), the other
# settings the recipe's. Score: the best validation return (the recipe's road-scaled reward,
# on the validation roads of training seed 1000; the evaluation roads are never used). Two
# trials at a time on two cores.
# python -m agents.sweep sweeps/ppo_linear_recipe.yaml --storage /abs/path/sweep-ppo-linear-recipe
name: ppo-linear-recipe
timesteps: 2000000
grid:
  hyperparams: [hyperparams/ppo_linear.yml]
search:
  algorithm: optuna
  metric: best_mean_reward
  mode: max
  num_samples: 16
  space:
    algo_kwargs.learning_rate: {loguniform: [3.0e-4, 3.0e-3]}
    algo_kwargs.gae_lambda: {choice: [0.95, 0.98, 0.99]}
    algo_kwargs.gamma: {choice: [0.99, 0.995, 0.998]}
    algo_kwargs.n_epochs: {choice: [5, 10]}
train:
  observation: blind
  vehicle: passenger_car_25ms
  seed: 1000
  eval_freq: 200000
  checkpoint_freq: 500000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 1
