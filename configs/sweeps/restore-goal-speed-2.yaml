# Issue 38, under issue 36's update schedule (4 decisions between updates, batch 256: set here
# so that the study measures that learner whatever the defaults become): vanilla and
# three_points (scope: actor, restore: parameters) at goal_speed 2, 300 episodes, 5 paired seeds.
# Its third setting, the full restore, is restore-goal-speed-2-full.yaml; compare the three with
#
#   reacher-sweep configs/sweeps/restore-goal-speed-2.yaml --results-dir benchmarks/study
#   reacher-sweep configs/sweeps/restore-goal-speed-2-full.yaml --results-dir benchmarks/study
#   reacher-sweep summarize benchmarks/study/restore-goal-speed-2 \
#       benchmarks/study/restore-goal-speed-2-full --against variant=three_points --per-seed --rounds
name: restore-goal-speed-2
set:
  train.stop_when_solved: false
  env.params.goal_speed: 2.0
  ddpg.update_every: 4
  ddpg.gradient_steps: 1
  ddpg.batch_size: 256
grid:
  profiling.variant: [vanilla, three_points]
  train.seed: [0, 1, 2, 3, 4]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
