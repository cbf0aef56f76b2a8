# A first search of hyperparams/td3.yml's settings (docs/training.md): Optuna's TPE through
# Ray Tune, 6 trials of 100k steps on the blind observation of the realistic car
# (passenger_car_25ms, where the blind target is set), the other settings the recipe's.
# Score: the best validation return (the recipe's road-scaled reward, on the validation roads
# of training seed 1000; the evaluation roads are never used). Two trials at a time on two
# cores. 100k steps is a short budget for the recipe's 1M: the search ranks settings by how
# fast they learn, not by where they end.
# python -m agents.sweep sweeps/td3_recipe.yaml --storage /abs/path/sweep-td3-recipe
name: td3-recipe
timesteps: 100000
grid:
  algo: [td3]
search:
  algorithm: optuna
  metric: best_mean_reward
  mode: max
  num_samples: 6
  space:
    algo_kwargs.learning_rate: {loguniform: [1.0e-4, 3.0e-3]}
    algo_kwargs.gamma: {choice: [0.98, 0.99, 0.995]}
    algo_kwargs.tau: {choice: [0.005, 0.02]}
    algo_kwargs.batch_size: {choice: [256, 512]}
train:
  observation: blind
  vehicle: passenger_car_25ms
  seed: 1000
  eval_freq: 25000
  checkpoint_freq: 50000
  final_eval_episodes: 0
  no_compare: true
resources_per_trial: {cpu: 1}
max_concurrent_trials: 2
max_failures: 1
