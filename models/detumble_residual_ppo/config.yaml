env_id: CubeSat/Detumble-v0
algo: ppo
seed: 0
hyperparams:
  eval_freq_steps: 0
  eval_episodes: 32
  eval_seed: 1000
  checkpoint_freq_steps: 262144
  log_freq_steps: 131072
  torch_threads: 1
  n_envs: 128
  n_timesteps: 1000000
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
    - 64
    - 64
    activation_fn: relu
    log_std_init: -1.0
  normalize:
    norm_obs: true
    norm_reward: true
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 4096
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.98
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  env_kwargs: &id001
    overrides:
      task:
        reward:
          effort: 1.0
env_kwargs: *id001
hyperparams_sources:
  file: /work/wt/rldet/configs/hyperparams/ppo.yaml
  entries:
  - CubeSat/Detumble-v0
  - 'train.py: default'
  - 'train.py: CubeSat/Detumble-v0'
  overrides:
    policy_kwargs:
      log_std_init: -1.0
    log_freq_steps: 131072
    n_timesteps: 1000000
    eval_freq_steps: 0
    checkpoint_freq_steps: 262144
    env_kwargs:
      overrides:
        task:
          reward:
            effort: 1.0
env_spec:
  task: detumble
  observation_source: estimate
  control_period_s: 1.0
  max_episode_s: 17000.0
  sources:
    spacecraft: /work/wt/rldet/configs/spacecraft/3U.yaml
    orbit: /work/wt/rldet/configs/orbits/leo_500.yaml
    task: /work/wt/rldet/configs/tasks/detumble.yaml
residual:
  base: bdot_tuned
  class: BDotAgent
  params:
    gain_scale: 4.0
    saturation: scale
  scale: 0.5
