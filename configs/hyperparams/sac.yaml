# SAC hyperparameters (stable-baselines3) in rl-baselines3-zoo's format: rl-zoo3 reads this
# file as it is (python -m rl_zoo3.train --algo sac --env CubeSat/Pointing-v0
# --gym-packages cubesat_env --conf-file configs/hyperparams/sac.yaml), and so does train.py.
# The env id's entry is used if there is one, else "default" (no merging: the entries share
# settings through the YAML anchor, "<<: *default", and override what follows it).
# policy_kwargs / normalize: the Python strings rl-zoo3 evaluates (agents/rl.py parses them
# without evaluating). learning_rate: a constant or "lin_<x>"; ent_coef: a number, "auto" or
# "auto_<init>". Checked by agents/rl.py: unknown keys or bad values raise ConfigError naming
# file/entry/key.
default: &default
  n_envs: 16
  n_timesteps: 500000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[128, 128], activation_fn=nn.ReLU)"
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1           # env steps (of all n_envs lanes) between updates
  gradient_steps: 2
  ent_coef: auto

CubeSat/Detumble-v0:
  <<: *default
  n_envs: 32

# Pointing: 128 lanes (the PPO entry's), one gradient step of 256 samples per collection of
# 128 transitions (one step of every lane): on one CPU thread a gradient step costs ~20 ms (SAC,
# [128, 128]) / ~40 ms (TQC) at batch 256 and ~50 / ~120 ms at 1024, the env ~0.01 ms a
# transition, so at a fixed CPU budget the number of updates is what is scarce and the lanes
# give data at almost no cost (update-to-data 1/128). lr 1e-3 for the few updates a 10-min
# budget allows; initial entropy coefficient 0.1; replay buffer 500k transitions (~420
# episodes of 1,200 steps, ~90 MB). Measured against PPO in docs/training.md ("Comparisons").
CubeSat/Pointing-v0:
  <<: *default
  n_envs: 128
  n_timesteps: 2000000
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.1

CubeSat/Mission-v0:
  <<: *default

# Settings only train.py reads (rl-zoo3 looks up only the env id or "default" and ignores this
# entry): the env id's settings merged over "default", key by key.
train.py:
  default:
    eval_freq_steps: 100000       # 0: evaluate only at the end
    eval_episodes: 32
    eval_seed: 1000               # episode k of an evaluation uses seed eval_seed + k
    checkpoint_freq_steps: 100000
    log_freq_steps: 20000         # training statistics row (0: every rollout)
    torch_threads: 1
