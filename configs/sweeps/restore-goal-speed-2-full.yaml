# Issue 38's third setting: three_points whose rounds decide actor and critic together and
# restore, with the parameters they keep, their target networks and Adam moments (restore:
# full). Paired by seed with restore-goal-speed-2.yaml (its header has the commands).
name: restore-goal-speed-2-full
set:
  train.stop_when_solved: false
  env.params.goal_speed: 2.0
  ddpg.update_every: 4
  ddpg.gradient_steps: 1
  ddpg.batch_size: 256
  profiling.variant: three_points
  profiling.scope: actor_critic
grid:
  profiling.restore: [full]
  train.seed: [0, 1, 2, 3, 4]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
