# Issue 25's robustness benchmark: the default learner (three_points) trained with
# the default fixed parameters (goal_speed 1), 300 episodes, 3 seeds; the final policies are then scored over goal_speed
# 0.25-4 by benchmarks/studies/goal_speeds.py (reacher-eval's robustness report), beside the
# other two settings.
#
#   reacher-sweep configs/sweeps/robustness-fixed.yaml --results-dir benchmarks/study
name: robustness-fixed
set:
  train.stop_when_solved: false
  env.params.goal_speed: 1.0
grid:
  train.seed: [0, 1, 2]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
