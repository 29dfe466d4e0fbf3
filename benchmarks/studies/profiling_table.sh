#!/usr/bin/env bash
# The runs behind docs/benchmarks's reward-profiling table, two at a time (one torch thread each),
# then the two summaries and plots. Vanilla runs once, to the longer budget; the every-10 table
# reads its first EPISODES_10 episodes.
#
#   benchmarks/studies/profiling_table.sh [RESULTS_DIR]     # default results/bench-profiling
#
# Env: EPISODES_50 (default 106), EPISODES_10 (default 70), SEEDS (default "0 1 2"),
#      VARIANTS_50 (default "three_points lookback mixup"), VARIANTS_10 (the same).
set -euo pipefail
cd "$(dirname "$0")/../.."
DIR=${1:-results/bench-profiling}
E50=${EPISODES_50:-106}
E10=${EPISODES_10:-70}
SEEDS=${SEEDS:-0 1 2}
V50=${VARIANTS_50:-three_points lookback mixup}
V10=${VARIANTS_10:-three_points lookback mixup}
BENCH=(.venv/bin/python -m benchmarks.studies.profiling_variants --results-dir "$DIR")

{  # one line per run, the longest first: variant, seed, budget, schedule
  for s in $SEEDS; do echo "vanilla $s $E50 50"; done
  for v in $V10; do for s in $SEEDS; do echo "$v $s $E10 10"; done; done
  for v in $V50; do for s in $SEEDS; do echo "$v $s $E50 50"; done; done
} | xargs -P 2 -L 1 sh -c "${BENCH[*]} --jobs 2 --runs-only"' --variants $0 --seeds $1 --episodes $2 --every $3'

# shellcheck disable=SC2086
"${BENCH[@]}" --summary-only --seeds $SEEDS --every 10 --episodes "$E10" --variants vanilla $V10 \
  --plot benchmarks/profiling_every10.png
# shellcheck disable=SC2086
"${BENCH[@]}" --summary-only --seeds $SEEDS --every 50 --episodes "$E50" --variants vanilla $V50 \
  --plot benchmarks/profiling_every50.png
