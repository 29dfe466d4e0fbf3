env:
  kind: standin
  num_envs: 1
  num_arms: 20
  max_angular_speed: 7.0
  goal_height: -1.0
  params:
    goal_size: 5.0
    goal_speed: 1.0
    gravity: 9.81
    deviation: 0.0
    deviation_freq: 0.0
  unity:
    binary: null
    worker_id: 0
    base_port: null
    protocol: auto
    bind: localhost
    time_scale: 20.0
    no_graphics: true
    timeout_wait: null
    max_restarts: 3
    quality_level: null
    width: null
    height: null
ddpg:
  algorithm: ddpg
  actor_hidden:
  - 128
  - 128
  critic_hidden:
  - 128
  - 128
  actor_lr: 0.001
  critic_lr: 0.001
  gamma: 0.99
  tau: 0.02
  reward_scale: 1.0
  batch_size: 256
  buffer_size: 1000000
  learning_starts: 20000
  update_every: 8
  gradient_steps: 1
  early_update_every: 2
  early_score: 30.0
  n_step: 3
  ou_theta: 0.15
  ou_sigma: 0.2
  ou_sigma_decay: 0.98
  ou_sigma_min: 0.05
  obs_normalization: fixed
  policy_delay: 2
  target_noise: 0.2
  target_noise_clip: 0.5
  device: auto
  batch_norm: false
  adam_beta1: 0.9
  crossq: false
  crossq_warmup: 100000
  ensemble: 5
  ensemble_min: 2
  critic_atoms: null
  v_min: 0.0
  v_max: 5.0
  param_noise: false
  param_noise_every: 50
train:
  episodes: 40
  seed: 2
  stop_when_solved: false
  solved_score: 30.0
  solved_window: 100
  torch_threads: 1
  reproducibility: machine
  pipeline: auto
  initialize_from: null
  resume: false
checkpoint:
  every_episodes: 1000
  keep_last: 3
  save_replay: true
  keep_models: false
profiling:
  variant: three_points
  every_episodes: 50
  eval_episodes: 5
  voters: 5
  mix_lambda:
    beta:
    - 2.0
    - 2.0
    clip:
    - 0.75
    - 0.9
  scope: actor
  restore: parameters
  old_margin: 0.0
  final_episodes: 0
rerun:
  mode: 'off'
  url: rerun+http://127.0.0.1:9876/proxy
  bind: 127.0.0.1
  web_port: 9090
  grpc_port: 9876
  frames_every: 4
  keep_viewer: false
  recording_id: null
tensorboard:
  enabled: false
