env_id: CubeSat/Pointing-v0
algo: ppo
seed: 1
hyperparams:
  eval_freq_steps: 0
  eval_episodes: 8
  eval_seed: 1000
  checkpoint_freq_steps: 250000
  log_freq_steps: 100000
  torch_threads: 1
  n_envs: 128
  n_timesteps: 2000000
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
    - 64
    - 64
    activation_fn: tanh
    log_std_init: -1.0
  normalize:
    norm_obs: true
    norm_reward: true
  learning_rate: 0.0003
  n_steps: 128
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
env_kwargs: {}
hyperparams_sources:
  file: /work/wt/rlres/configs/hyperparams/ppo.yaml
  entries:
  - CubeSat/Pointing-v0
  - 'train.py: default'
  - 'train.py: CubeSat/Pointing-v0'
  overrides:
    n_timesteps: 2000000
    eval_episodes: 8
env_spec:
  task: pointing
  observation_source: estimate
  control_period_s: 0.5
  max_episode_s: 600.0
  sources:
    spacecraft: /work/wt/rlres/configs/spacecraft/3U.yaml
    orbit: /work/wt/rlres/configs/orbits/leo_500.yaml
    task: /work/wt/rlres/configs/tasks/pointing.yaml
residual:
  base: pd_tuned
  class: QuaternionPDAgent
  params:
    wn_rad_s: 0.3
    zeta: 0.9
    max_rate_deg_s: 1.3
  scale: 0.25
