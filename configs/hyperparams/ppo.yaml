# PPO hyperparameters (stable-baselines3) in rl-baselines3-zoo's format: rl-zoo3 reads this
# file as it is (python -m rl_zoo3.train --algo ppo --env CubeSat/Detumble-v0
# --gym-packages cubesat_env --conf-file configs/hyperparams/ppo.yaml), and so does train.py.
# The env id's entry is used if there is one, else "default" (no merging: the entries share
# settings through the YAML anchor, "<<: *default", and override what follows it).
# policy_kwargs / normalize: the Python strings rl-zoo3 evaluates (agents/rl.py parses them
# without evaluating). learning_rate / clip_range: a constant or "lin_<x>" (linear from x to
# 0 over the run). Counts (n_envs, n_timesteps, n_steps, ...) are env steps (one control
# period each). Checked by agents/rl.py: unknown keys or bad values raise ConfigError naming
# file/entry/key.
default: &default
  n_envs: 64
  n_timesteps: 1000000
  policy: MlpPolicy
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=0.0)"
  normalize: "dict(norm_obs=True, norm_reward=True)"  # VecNormalize (saved as vecnormalize.pkl)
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

# Default budget: 3M steps, a few minutes on a quiet 2-core machine; beats the energy-optimal
# B-dot's median detumble time, reaches the tuned B-dot's (0.321 orbits on seeds 0-31) only at
# about 3M steps and stays above its energy (docs/training.md, bench/bench_training.py).
# gamma 0.98 with lr 1e-3 gets ~40 % of the tuning episodes inside that time by ~0.9M steps
# (3 seeds) but stalls below the median there (seed 0 solves at 2.62M against 3.01M), so it is
# not the default. Nor are [64] with lr 1e-3, 10 epochs of 1,024, or 32 lanes: each plateaus
# at 41-44 % of the tuning episodes by 1M steps (docs/training.md, third round).
# Against the re-tuned target (clip x7: 0.279 orbits on seeds 0-31) nothing tried solves: this
# entry (3 seeds) and [64] / lr 1e-3 / gamma 0.98 with terminal weight 10 (3 seeds), 1 or effort
# 0 end their 3M steps at 31-41 % of the tuning episodes; terminal 10 / 50, gamma 0.99 / 0.998,
# effort 0 (1M steps each) learn no faster (docs/training.md, fourth round).
CubeSat/Detumble-v0:
  <<: *default
  n_envs: 128             # lanes of the batched core
  n_timesteps: 3000000    # ~1000 episodes of ~0.3-0.6 orbit (1-s steps)
  # relu: a near-bang-bang law; relu is also ~20x cheaper than tanh in torch
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.ReLU, log_std_init=0.0)"
  n_steps: 256            # rollout 128 x 256 = 32768 steps
  gamma: 0.995            # 200-s horizon (near-time-optimal detumbling is almost greedy)
  gae_lambda: 0.98

# With the task's error terms (configs/tasks/pointing.yaml): measured figures in
# docs/training.md ("Pointing, PPO")
CubeSat/Pointing-v0:
  <<: *default
  n_envs: 128
  n_timesteps: 6000000    # ~5,000 episodes of 600 s; ~500 s of CPU
  learning_rate: lin_4.0e-4  # linear to 0: the same lr x steps as 3e-4 constant over 4M
  # a failure (spin-up past 10 deg/s, saturated wheels) costs 10, not the task's 1: at 1 it
  # cost little more than the error of the slew it cut short, and the policy spun up in 2-5 %
  # of episodes (45-72 deg slews); at 10: 0-1 % (docs/training.md, "Pointing, PPO with the
  # failure weight")
  # log-error weight 0.3 (the task's 0.02) and an action-change penalty 0.05 with the previous
  # action observed: the chattering policy's torque had degraded its own MEKF knowledge; with
  # both, 3 seeds settle 98 % each, 22-24 s, steady state 0.0214-0.0261 deg, all below the
  # tuned PD's 0.0272 (it was 0.0263-0.0344 with the failure weight alone; docs/training.md,
  # "Pointing, PPO with a sharper log-error term and the action-change term")
  env_kwargs: {overrides: {task: {reward: {terminal: 10.0, log_error: 0.3, action_change: 0.05},
                                  obs_last_action: true}}}
  # initial action noise 0.37 of full torque (log_std_init 0 keeps rollouts above 0.1 deg)
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.0)"
  n_steps: 128

CubeSat/Mission-v0:
  <<: *default
  # a failure costs 10, not the task's 1: with 1, the state cost over the discounted horizon
  # (~0.035 x 100 at gamma 0.99) outweighs it and PPO learns to fail within ~25 s (residual
  # pilot on mode_tuned, docs/training.md, "Mission-v0"); 10 removes that incentive (it has not
  # yet produced an agent that settles)
  env_kwargs: {overrides: {task: {reward: {terminal: 10.0}}}}

# Settings only train.py reads (rl-zoo3 looks up only the env id or "default" and ignores this
# entry): the env id's settings merged over "default", key by key.
train.py:
  default:
    eval_freq_steps: 500000       # 0: evaluate only at the end
    eval_episodes: 32
    eval_seed: 1000               # episode k of an evaluation uses seed eval_seed + k
    checkpoint_freq_steps: 250000
    log_freq_steps: 100000        # training statistics row (whole rollouts; 0: every rollout)
    torch_threads: 1
  CubeSat/Detumble-v0:
    eval_freq_steps: 1000000
  CubeSat/Pointing-v0:
    eval_freq_steps: 0            # at the end only
    eval_episodes: 100
