# Issue 25's robustness benchmark: the default learner (three_points) trained with a
# goal_speed curriculum of 0.5, 1.5 and 3 (a lesson ends when the smoothed mean score of its
# last 10 episodes is above 30), 300 episodes, 3 seeds; the final policies are then scored over
# goal_speed 0.25-4 by benchmarks/studies/goal_speeds.py (reacher-eval's robustness report), beside the
# other two settings.
#
#   reacher-sweep configs/sweeps/robustness-curriculum.yaml --results-dir benchmarks/study
name: robustness-curriculum
set:
  train.stop_when_solved: false
  env.params.goal_speed:
    curriculum:
      - name: slow
        completion_criteria: {measure: reward, behavior: Reacher, threshold: 30, min_lesson_length: 10, signal_smoothing: true}
        value: 0.5
      - name: medium
        completion_criteria: {measure: reward, behavior: Reacher, threshold: 30, min_lesson_length: 10, signal_smoothing: true}
        value: 1.5
      - name: fast
        value: 3.0
grid:
  train.seed: [0, 1, 2]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
