# PPO hyperparameters (stable-baselines3), rl-baselines3-zoo style: one entry per env id,
# merged on top of "default" (policy_kwargs, normalize and env_kwargs merge key by key).
# Checked by agents/rl.py: unknown keys or bad values raise ConfigError naming file/entry/key.
# learning_rate / clip_range: a constant or "lin_<x>" (linear from x to 0 over the run).
# Counts (n_envs, n_timesteps, n_steps, ...) are env steps (one control period each).
default:
  n_envs: 64
  n_timesteps: 1000000
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
    activation: tanh
    log_std_init: 0.0
  normalize: {obs: true, reward: true}   # VecNormalize (saved as vecnormalize.pkl)
  learning_rate: 3.0e-4
  n_steps: 128            # steps per env per rollout
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  eval_freq_steps: 500000       # 0: evaluate only at the end
  eval_episodes: 32
  eval_seed: 1000               # episode k of an evaluation uses seed eval_seed + k
  checkpoint_freq_steps: 250000
  torch_threads: 1

# Default budget: 3M steps, a few minutes on 2 cores; beats B-dot's median detumble time
# (measured figures in docs/training.md).
CubeSat/Detumble-v0:
  n_envs: 128             # lanes of the batched core
  n_timesteps: 3000000    # ~1000 episodes of ~0.3-0.6 orbit (1-s steps)
  policy_kwargs:
    activation: relu      # a near-bang-bang law; relu is also ~20x cheaper than tanh in torch
  n_steps: 256            # rollout 128 x 256 = 32768 steps
  batch_size: 4096
  n_epochs: 5
  gamma: 0.995            # 200-s horizon (near-time-optimal detumbling is almost greedy)
  gae_lambda: 0.98
  eval_freq_steps: 1000000
  eval_episodes: 32

CubeSat/Pointing-v0:
  n_envs: 128
  n_timesteps: 6000000    # 10,000 episodes of 600 s
  n_steps: 128
  gamma: 0.99
  eval_freq_steps: 2000000
  eval_episodes: 100
