# Issue 25's robustness benchmark: the default learner (three_points) trained with
# goal_speed drawn for each episode from uniform(0.5, 3), 300 episodes, 3 seeds; the final policies are then scored over goal_speed
# 0.25-4 by benchmarks/studies/goal_speeds.py (reacher-eval's robustness report), beside the
# other two settings.
#
#   reacher-sweep configs/sweeps/robustness-uniform.yaml --results-dir benchmarks/study
name: robustness-uniform
set:
  train.stop_when_solved: false
  env.params.goal_speed:
    sampler_type: uniform
    sampler_parameters: {min_value: 0.5, max_value: 3.0}
grid:
  train.seed: [0, 1, 2]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
