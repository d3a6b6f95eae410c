#!/usr/bin/env bash
# Runs every built benchmark (build/<tree>/bench/*_benchmark) and writes their JSON results to
# out/bench/<name>.json, printing a short table. Figures go into docs/performance.md by hand,
# with the command that reproduced them.
#   tools/run-benchmarks.sh [BUILD_DIR] [--filter REGEX]
set -euo pipefail
build_dir="${1:-build/release}"
filter="${3:-.}"
out_dir="out/bench"
mkdir -p "$out_dir"
shopt -s nullglob
benches=("$build_dir"/bench/*_benchmark)
if ((${#benches[@]} == 0)); then
  echo "run-benchmarks: no benchmarks in $build_dir/bench; build first (make build)" >&2
  exit 1
fi
for bench in "${benches[@]}"; do
  name="$(basename "$bench")"
  echo "== $name"
  "$bench" --benchmark_filter="$filter" --benchmark_out="$out_dir/$name.json" \
    --benchmark_out_format=json --benchmark_counters_tabular=true
done
echo "results in $out_dir/"
