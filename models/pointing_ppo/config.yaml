env_id: CubeSat/Pointing-v0
algo: ppo
seed: 1
hyperparams:
  eval_freq_steps: 0
  eval_episodes: 100
  eval_seed: 1000
  checkpoint_freq_steps: 250000
  log_freq_steps: 100000
  torch_threads: 1
  n_envs: 128
  n_timesteps: 6000000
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
  learning_rate: lin_0.0004
  n_steps: 128
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  env_kwargs: &id001
    overrides:
      task:
        reward:
          terminal: 10.0
          log_error: 0.3
          action_change: 0.05
        obs_last_action: true
env_kwargs: *id001
hyperparams_sources:
  file: /work/main/configs/hyperparams/ppo.yaml
  entries:
  - CubeSat/Pointing-v0
  - 'train.py: default'
  - 'train.py: CubeSat/Pointing-v0'
  overrides:
    env_kwargs:
      overrides:
        task:
          reward:
            log_error: 0.3
            action_change: 0.05
          obs_last_action: true
env_spec:
  task: pointing
  observation_source: estimate
  control_period_s: 0.5
  max_episode_s: 600.0
  sources:
    spacecraft: /work/main/configs/spacecraft/3U.yaml
    orbit: /work/main/configs/orbits/leo_500.yaml
    task: /work/main/configs/tasks/pointing.yaml
