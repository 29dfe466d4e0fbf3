# The paper's table ("Stabilizing Policy Gradient Methods via Reward Profiling", AAAI 2026, its
# DDPG hyperparameters for the Reacher), exactly: what reacher-train learns with these values
# in place of the defaults of configs/reacher.yaml (which differ where a study chose otherwise:
# docs/benchmarks). Everything not named here is the default.
#
#   reacher-train --config configs/paper.yaml --run-id paper
ddpg:
  actor_hidden: [400, 300]
  critic_hidden: [400, 300]
  actor_lr: 0.001          # Adam
  critic_lr: 0.001
  batch_size: 128
  update_every: 1          # one update per decision
  gradient_steps: 1
  early_update_every: null # the same throughout
  n_step: 1                # one-step targets
  buffer_size: 1000000
  tau: 0.005
  gamma: 0.99
  ou_sigma: 0.2            # OU noise sigma 0.2, kept for the whole run
  ou_sigma_decay: 1.0
  ou_sigma_min: 0.2
profiling:                 # the paper's multi-arm deployment
  variant: three_points
  every_episodes: 50
  eval_episodes: 5
  voters: 5
