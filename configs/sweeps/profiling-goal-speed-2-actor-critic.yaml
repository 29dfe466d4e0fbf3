# Issue 26, the rewind hypothesis: three_points at goal_speed 2 with rounds that decide the
# critic too (scope: actor_critic), so a round that keeps `old` does not put an old actor under a
# critic that went on learning (the target networks are not replaced: they track the replaced
# networks with tau). Paired by seed with vanilla and three_points (scope: actor) of
# profiling-goal-speed-2.yaml, made by the same code. Results: docs/benchmarks, "Reward
# profiling on whole runs" (no steadier curve; the episode after an `old` round drops by about 16 points).
#
#   reacher-sweep configs/sweeps/profiling-goal-speed-2-actor-critic.yaml --results-dir benchmarks/study
name: profiling-goal-speed-2-actor-critic
set:
  train.stop_when_solved: false
  env.params.goal_speed: 2.0
  profiling.variant: three_points
grid:
  profiling.scope: [actor_critic]
  train.seed: [0, 1, 2, 3, 4]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
