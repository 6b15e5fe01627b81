# `make sweep-demo`: a 4-trial sweep small enough for 2 cores (minutes): two learning rates x
# two seeds of a short PPO run on Detumble-v0 with 300-s episodes, FIFO (no early stopping).
env: CubeSat/Detumble-v0
algo: ppo
metric: agent_detumble_orbits_median
mode: min
nan_value: 3.0
num_samples: 1
seeds: [0, 1]
hyperparams:
  n_envs: 16
  n_steps: 128
  batch_size: 1024
  n_epochs: 2
  n_timesteps: 16384
  eval_freq_steps: 8192
  eval_episodes: 4
  env_kwargs: {overrides: {task: {max_episode_s: 300.0}}}
space:
  learning_rate: {grid: [3.0e-4, 1.0e-3]}
scheduler: {name: fifo}
cpus_per_trial: 1
