# The same comparison in a harder setting inside the build's spec: the goals move up to twice as
# fast (the build's own goal_speed parameter, sensible range 0.2-4; default 1).
#
#   reacher-sweep configs/sweeps/profiling-goal-speed-2.yaml --results-dir benchmarks/study
name: profiling-goal-speed-2
set:
  train.stop_when_solved: false
  env.params.goal_speed: 2.0
grid:
  profiling.variant: [vanilla, three_points]
  train.seed: [0, 1, 2, 3, 4]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
