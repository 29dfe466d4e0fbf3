# Issue 26, the noise hypothesis: three_points at goal_speed 2 with E = 25 evaluation episodes
# per voter and candidate (5 times the mission's E = 5; scope: actor as in the study). Paired by
# seed with vanilla and three_points of profiling-goal-speed-2.yaml, made by the same code.
# Results: docs/benchmarks, "Reward profiling on whole runs" (no steadier curve resolved).
#
#   reacher-sweep configs/sweeps/profiling-goal-speed-2-e25.yaml --results-dir benchmarks/study
name: profiling-goal-speed-2-e25
set:
  train.stop_when_solved: false
  env.params.goal_speed: 2.0
  profiling.variant: three_points
grid:
  profiling.eval_episodes: [25]
  train.seed: [0, 1, 2, 3, 4]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
