# SAC hyperparameters (stable-baselines3), rl-baselines3-zoo style: one entry per env id,
# merged on top of "default" (policy_kwargs, normalize and env_kwargs merge key by key).
# Checked by agents/rl.py: unknown keys or bad values raise ConfigError naming file/entry/key.
# learning_rate: a constant or "lin_<x>"; ent_coef: a number, "auto" or "auto_<init>".
default:
  n_envs: 16
  n_timesteps: 500000
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [128, 128]
    activation: relu
  normalize: {obs: true, reward: false}
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1           # env steps (of all n_envs lanes) between updates
  gradient_steps: 2
  ent_coef: auto
  eval_freq_steps: 100000
  eval_episodes: 32
  eval_seed: 1000
  checkpoint_freq_steps: 100000
  torch_threads: 1

CubeSat/Detumble-v0:
  n_envs: 32
  gamma: 0.99

CubeSat/Pointing-v0:
  n_envs: 16
  n_timesteps: 400000
  gamma: 0.98
