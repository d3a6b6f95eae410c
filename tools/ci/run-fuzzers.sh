#!/usr/bin/env bash
# Runs every libFuzzer target of the fuzz build for a bounded time on its seed corpus
# (fuzz/corpus/<target>/, read-only: new inputs go to a scratch copy) and fails on any crash,
# leak, timeout or out-of-memory. docs/reliability.md lists the targets and what they found.
#   tools/ci/run-fuzzers.sh [BUILD_DIR] [TARGET...]     (default build/asan, every target)
# Environment:
#   FUZZ_SECONDS   time per target, seconds (default 20)
#   FUZZ_RSS_MB    RSS and single-allocation limit, MiB (default 2048)
#   FUZZ_WORK      scratch folder for the growing corpus and crash artifacts (default: temp)
# Exit 1 if any target found something; its artifact (crash-*, leak-*, timeout-*, oom-*) is
# left in $FUZZ_WORK/<target>/artifacts/ and named in the output. A summary line per target
# gives its executions.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$here/build/asan}"
shift || true
seconds="${FUZZ_SECONDS:-20}"
rss_mb="${FUZZ_RSS_MB:-2048}"
work="${FUZZ_WORK:-$(mktemp -d -t footscan-fuzz.XXXXXX)}"

# Largest input per target, bytes: a few times the largest seed (segments are 4 KiB aligned).
declare -A max_len=(
  [frame_record_fuzz]=8192 [segment_fuzz]=24576 [session_index_fuzz]=8192
  [session_json_fuzz]=8192 [capture_config_fuzz]=8192 [rig_fuzz]=16384 [board_fuzz]=4096
  [npy_fuzz]=4096 [npz_fuzz]=16384 [supr_model_fuzz]=16384 [mesh_ply_fuzz]=8192
  [mesh_obj_fuzz]=8192 [mesh_stl_fuzz]=8192 [trigger_protocol_fuzz]=128 [json_fuzz]=16384
  [deformer_network_fuzz]=16384 [deformer_dataset_fuzz]=8192 [detection_cache_fuzz]=4096
  [batch_plan_fuzz]=4096 [sim_scene_fuzz]=4096
)

targets=("$@")
if ((${#targets[@]} == 0)); then
  mapfile -t targets < <(printf '%s\n' "${!max_len[@]}" | sort)
fi

# The targets write their inputs under $TMPDIR (libFuzzer exits without running atexit
# handlers, so their scratch folders stay): keep them in the scratch folder of this run.
export TMPDIR="$work/tmp"
mkdir -p "$TMPDIR"

failed=()
printf '%-24s %10s %8s %s\n' target executions seconds result
for target in "${targets[@]}"; do
  exe="$build/fuzz/$target"
  [[ -x "$exe" ]] || { echo "run-fuzzers: $exe not built (make fuzz, or cmake --preset fuzz && cmake --build build/asan --target fuzzers)"; exit 2; }
  corpus="$work/$target/corpus"
  artifacts="$work/$target/artifacts/"
  mkdir -p "$corpus" "$artifacts"
  log="$work/$target/log.txt"
  start=$(date +%s)
  set +e
  "$exe" "$corpus" "$here/fuzz/corpus/$target" -max_total_time="$seconds" \
      -max_len="${max_len[$target]:-8192}" -rss_limit_mb="$rss_mb" -malloc_limit_mb="$rss_mb" \
      -timeout=10 -print_final_stats=1 -artifact_prefix="$artifacts" > "$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  elapsed=$(( $(date +%s) - start ))
  if ((rc == 0)); then
    printf '%-24s %10s %8s %s\n' "$target" "${execs:-?}" "$elapsed" ok
  else
    printf '%-24s %10s %8s %s\n' "$target" "${execs:-?}" "$elapsed" "FAILED (exit $rc)"
    grep -E 'ERROR: |SUMMARY: |Test unit written to|==[0-9]+== ' "$log" | head -20 | sed 's/^/    /'
    failed+=("$target")
  fi
done

if ((${#failed[@]})); then
  echo "run-fuzzers: findings in: ${failed[*]} (logs and artifacts in $work)"
  exit 1
fi
echo "run-fuzzers: ${#targets[@]} targets clean, ${seconds} s each"
