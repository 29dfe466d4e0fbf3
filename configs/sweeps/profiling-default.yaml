# Does reward profiling stabilize the Reacher? The mission's schedule over whole default runs:
# vanilla DDPG against three_points (every 50 episodes, E = 5, 5 voters), 300 episodes, the
# same 5 seeds for both. Two trials at a time on a 2-core machine, one torch thread each.
#
#   reacher-sweep configs/sweeps/profiling-default.yaml --results-dir benchmarks/study
name: profiling-default
set:
  train.stop_when_solved: false
grid:
  profiling.variant: [vanilla, three_points]
  train.seed: [0, 1, 2, 3, 4]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
