#!/usr/bin/env bash
# Regenerates bench/results/*.json: the raw Google Benchmark output behind
# every table of docs/performance.md. Run on a quiet machine, one benchmark
# binary at a time (each table's ratios come from one run).
# usage: bench/run_all.sh [BUILD_DIR] [NAME...]   (default build/release, all)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
shift || true
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(estimation planning message transport team scenario_full)
mkdir -p bench/results
for name in "${names[@]}"; do
  if [ "$name" = scenario_full ]; then
    # The keyframe-by-keyframe tables: cobsp-reference's JSON on the
    # 1000-keyframe scenario, incremental (the default) and batch.
    ref=../shared/reference/gtsam/scenario_full
    echo "run_all.sh: scenario_full" >&2
    "$build/tools/cobsp-reference" "$ref" > bench/results/scenario_full_incremental.json
    "$build/tools/cobsp-reference" "$ref" --batch > bench/results/scenario_full_batch.json
    continue
  fi
  bin="$build/bench/cobsp_${name}_bench"
  [ -x "$bin" ] || { echo "run_all.sh: $bin is not built" >&2; exit 1; }
  # Planning and team benchmarks fix their own iterations (seconds each); the others
  # are repeated for medians.
  reps=()
  [ "$name" = planning ] || [ "$name" = team ] ||
    reps=(--benchmark_repetitions=5 --benchmark_report_aggregates_only=true)
  echo "run_all.sh: $name" >&2
  "$bin" "${reps[@]}" --benchmark_out="bench/results/${name}.json" --benchmark_out_format=json
done
