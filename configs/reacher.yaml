# reacher-train defaults, written out: `reacher-train` with no --config uses exactly these.
# Copy this file, edit it and pass it with --config; or change single values with
# --set section.key=value. Unknown keys and out-of-range values are errors.

env:
  kind: standin          # the MuJoCo stand-in for the Unity Reacher build
  num_envs: 1            # environments (builds) stepped together for one learner (--num-envs)
  num_arms: 20
  max_angular_speed: 7.0 # Rigidbody.maxAngularVelocity: 7 in Unity 2018 (Udacity build), 50 today
  goal_height: -1.0      # the goal circle's height: -1 in the Udacity build, 0 in current ML-Agents
  unity:                 # env.kind unity: a build (--unity-binary) or the Editor (--unity-editor)
    binary: null         # the build's executable; null waits for the Unity Editor
    worker_id: 0
    base_port: null      # the build connects to base_port + worker_id; null: 5005, the Editor 5004
    protocol: auto       # auto (the player's first message decides), api1 (ML-Agents Release 1+)
                         # or api4 (ML-Agents 0.4: the 2018 Udacity Reacher)
    bind: localhost      # where the trainer listens: loopback; see the README before changing
    time_scale: 20.0
    no_graphics: true    # -nographics -batchmode
    timeout_wait: null   # seconds for the build to connect or answer; null: 60 (the Editor: 600
                         # to connect)
    max_restarts: 3      # a build that dies is restarted, this many times per run
    quality_level: null  # engine settings, for builds with graphics
    width: null
    height: null
  params:                # the build's EnvironmentParametersChannel keys: a number each, or a
                         # sampler or curriculum in mlagents-learn's form (README)
    goal_size: 5.0
    goal_speed: 1.0
    gravity: 9.81
    deviation: 0.0
    deviation_freq: 0.0

ddpg:
  algorithm: ddpg        # ddpg | td3
  actor_hidden: [128, 128]   # the paper's [400, 300], made smaller by the size and n-step
  critic_hidden: [128, 128]  # study (docs/benchmarks); its table from here to ou_sigma, but for the batch
  actor_lr: 0.001
  critic_lr: 0.001
  gamma: 0.99
  tau: 0.02             # the paper's 0.005 made faster by the first-30 study (docs/benchmarks)
  reward_scale: 1.0      # the learner trains on reward * reward_scale
  batch_size: 256        # the paper's 128, doubled with the update budget below (docs/benchmarks)
  buffer_size: 1000000
  learning_starts: 20000 # transitions before the first update; until then random actions
  update_every: 8        # decisions between update rounds ...
  gradient_steps: 1      # ... and gradient steps per round: 1 per 8 decisions (160 transitions)
  early_update_every: 2  # update rounds this often while the last episode scored below
  early_score: 30.0      # early_score (null: update_every throughout; the first-30 study)
  n_step: 3              # decisions each target looks ahead, per arm, within an episode (the paper's 1)
  ou_theta: 0.15
  ou_sigma: 0.2          # in the first episode, then times ou_sigma_decay per episode,
  ou_sigma_decay: 0.98   # down to ou_sigma_min (training scores carry the noise)
  ou_sigma_min: 0.05
  obs_normalization: fixed  # fixed (the env's typical magnitudes) | running | none
  policy_delay: 2        # TD3 only: the TD3 paper's values here and below (docs/benchmarks)
  target_noise: 0.2      # TD3 only
  target_noise_clip: 0.5 # TD3 only
  device: auto           # auto: CUDA when present, else the CPU

train:
  episodes: 300
  seed: 0
  stop_when_solved: true # solved: the mean of the last 100 episode scores reaches solved_score
  solved_score: 30.0
  solved_window: 100
  torch_threads: 0       # 0: one per free core, adapting to the load; N: fixed
  reproducibility: machine  # machine: each CPU's fastest paths, the same curve on this machine;
                            # every_cpu: the same curve on every x86-64 CPU with AVX2 (slower)
  pipeline: auto         # step the env while the learner learns; auto: one stand-in off, a
                         # build or --num-envs > 1 measured (one learning episode each way)
  initialize_from: null  # a run id or folder: the networks start from its last checkpoint
  resume: false          # false | true | auto (as --resume, --resume auto; the flag wins)

checkpoint:
  every_episodes: 10
  keep_last: 3
  save_replay: true      # needed for a resumed run to give the same curve
  keep_models: false     # keep every checkpoint's Reacher.onnx too, for reacher-select

profiling:               # reward profiling with consensus voting (see the README)
  variant: three_points  # vanilla | lookback | mixup | three_points
  every_episodes: 50
  eval_episodes: 5       # E: rollouts per voter and candidate
  voters: 5
  mix_lambda:            # a number in [0, 1], or a Beta spec as here (the authors' script)
    beta: [2.0, 2.0]
    clip: [0.75, 0.9]
  scope: actor           # actor | actor_critic
  restore: null          # parameters | full: with them the targets and Adam moments; null:
                         # parameters with scope actor, full with actor_critic
  old_margin: 0.0        # old is kept only if it scores this much better (0: on a tie too)
  final_episodes: 2      # the last round, before Reacher.onnx is written: episodes per
                         # candidate (the last policy, the last accepted one); 0: none

rerun:                   # the Rerun dashboard (every mode but off keeps results/<run-id>/<run-id>.rrd)
  mode: save             # save | spawn | connect | serve | off
  url: rerun+http://127.0.0.1:9876/proxy   # connect: the viewer to stream to
  bind: 127.0.0.1        # serve: listen address (0.0.0.0 in a container with published ports)
  web_port: 9090         # serve: the web viewer
  grpc_port: 9876        # serve and spawn: the data the viewer reads
  frames_every: 4        # decisions between 3D frames, in one episode per profiling round
  keep_viewer: false     # serve: leave the web viewer running after the run
  recording_id: null     # null: a new id per run (a resumed run keeps its own)

tensorboard:             # summaries in results/<run-id>/Reacher/ (tensorboard --logdir results)
  enabled: true
