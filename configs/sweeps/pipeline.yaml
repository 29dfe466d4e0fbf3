# Issue 23: does pipelined acting and learning (one update of policy lag) change what the
# default learner learns? 5 seeds each way, stopping when solved (the default), paired by seed;
# the solved episode and the final policy's score (reacher-eval of the last checkpoint).
#
#   reacher-sweep configs/sweeps/pipeline.yaml --results-dir benchmarks/study
#   reacher-sweep summarize benchmarks/study/pipeline --against pipeline=false --per-seed
name: pipeline
grid:
  train.seed: [0, 1, 2, 3, 4]
  train.pipeline: [false, true]
trial:
  episodes: 300
  cpus: 1
  torch_threads: 1
  max_retries: 3
  eval_episodes: 5
