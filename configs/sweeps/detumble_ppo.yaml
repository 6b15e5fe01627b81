# Ray Tune sweep of train.py's PPO on Detumble-v0 (agents.sweep; docs in agents/sweep.py).
# Counts are env steps. ASHA stops trials early on the periodic evaluation's metric.
env: CubeSat/Detumble-v0
algo: ppo
metric: agent_detumble_orbits_median   # orbits to detumble, median over the eval episodes
mode: min
nan_value: 3.0          # reported while no evaluation episode detumbles
num_samples: 8
seeds: [0, 1]
hyperparams:
  n_timesteps: 1000000
  eval_freq_steps: 100000
space:
  learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
  gamma: {choice: [0.99, 0.995]}
  n_epochs: {randint: [3, 11]}
scheduler: {name: asha, grace_period_steps: 200000, reduction_factor: 2}
cpus_per_trial: 1
