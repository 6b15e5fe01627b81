# Ray Tune sweep of train.py's PPO on Pointing-v0 (agents.sweep; docs in agents/sweep.py).
env: CubeSat/Pointing-v0
algo: ppo
metric: agent_settle_s_median   # settling time, median over the eval episodes [s]
mode: min
nan_value: 600.0        # reported while no evaluation episode settles (the episode length)
num_samples: 8
seeds: [0, 1]
hyperparams:
  n_timesteps: 2000000
  eval_freq_steps: 200000
space:
  learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
  gamma: {choice: [0.99, 0.995]}
  ent_coef: {loguniform: [1.0e-5, 1.0e-2]}
scheduler: {name: asha, grace_period_steps: 400000, reduction_factor: 2}
cpus_per_trial: 1
