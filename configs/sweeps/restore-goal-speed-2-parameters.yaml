# Issue 38's control: three_points with scope actor_critic as issue 26 ran it (restore:
# parameters: the targets and Adam moments go on), under issue 36's schedule. Issue 26 saw a
# 16-point dip after every round that kept `old` under the old schedule (1 update of 128 per
# decision); this says whether that dip is still there under today's, so that the full
# restore's lack of one (restore-goal-speed-2-full.yaml) can be put down to what it restores.
# Paired by seed with restore-goal-speed-2.yaml (its header has the commands).
name: restore-goal-speed-2-parameters
set:
  train.stop_when_solved: false
  env.params.goal_speed: 2.0
  ddpg.update_every: 4
  ddpg.gradient_steps: 1
  ddpg.batch_size: 256
  profiling.variant: three_points
  profiling.scope: actor_critic
grid:
  profiling.restore: [parameters]
  train.seed: [0, 1, 2, 3, 4]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
