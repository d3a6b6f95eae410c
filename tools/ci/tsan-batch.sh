#!/usr/bin/env bash
# The batch executor's tests under ThreadSanitizer, cheaply, on top of a release build:
# pipeline/ (the executor: task loop, per-task maps under its mutex, progress, records, the
# model cache) and its tests compiled with gcc -fsanitize=thread -O1 -g1 (as the tsan preset),
# every other module the release build's objects (uninstrumented), linked into a `footscan`
# command and the test executables with the TSan runtime. TSan then checks every access of the
# executor's code, and the lower layers through their allocations and their oneTBB hand-overs,
# which core/parallel.h marks with core/tsan_sync.h (weak TSan entry points, active in this
# process also in uninstrumented objects). docs/reliability-tsan-fuzz.md.
#
#   tools/ci/tsan-batch.sh [RELEASE_DIR] [OUT_DIR]     (defaults build/release, build/tsan-batch)
#
# Needs the release build of the same sources (make build / make test) with its
# compile_commands.json. Builds 8 + 3 objects and 4 links, then runs batch_plan_test,
# batch_train_test and batch_local_test with FOOTSCAN_TEST_TIME_SCALE (default 10) and
# halt_on_error=1. Environment: TSAN_BATCH_TESTS (the tests to run), TSAN_TIME_SCALE,
# TSAN_BATCH_LOG_DIR (set: collect every report there and keep going, instead of stopping at
# the first), TSAN_BATCH_LIB_OVERRIDE (a folder of lib*.a that replace the release's of the
# same name at link time; for checking a patch without rebuilding the release tree),
# TSAN_BATCH_SOURCE_DIR (sources of pipeline/ if not the release tree's).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
release="$(cd "${1:-$repo/build/release}" && pwd)"
out="${2:-$repo/build/tsan-batch}"
mkdir -p "$out"/obj "$out"/bin "$out"/tests
out="$(cd "$out" && pwd)"
tests="${TSAN_BATCH_TESTS:-batch_plan_test batch_train_test batch_local_test}"
scale="${TSAN_TIME_SCALE:-10}"
jobs="${JOBS:-$(nproc)}"

[[ -f "$release/compile_commands.json" && -x "$release/bin/footscan" ]] || {
  echo "tsan-batch: $release is not a built release tree (run make build first)" >&2; exit 1; }
release_src="$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$release/CMakeCache.txt")"
src="${TSAN_BATCH_SOURCE_DIR:-$release_src}"
grep -q TsanAcquire "$src/core/parallel.h" || {
  echo "tsan-batch: $src/core/parallel.h has no TSan hand-over marks (tools/ci/tsan-tbb-annotations.patch):" \
       "every oneTBB loop would be reported as a race" >&2; exit 1; }

# Compile commands of pipeline/'s library sources and of the tests, rewritten: TSan flags,
# -O1 -g1 instead of -O3, objects and dependency files under $out, FOOTSCAN_BINARY_DIR = $out.
python3 - "$release" "$release_src" "$src" "$out" $tests > "$out/compile.sh" <<'EOF'
import json, shlex, shutil, sys
release, release_src, src, out, tests = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5:]
for entry in json.load(open(f"{release}/compile_commands.json")):
    file = entry["file"]
    rel = file[len(release_src) + 1:] if file.startswith(release_src + "/") else None
    if rel is None or not rel.startswith("pipeline/") or rel.endswith("_benchmark.cc"):
        continue
    name = rel.rsplit("/", 1)[1][:-3]
    if name.endswith("_test") and name not in tests:
        continue
    args = shlex.split(entry["command"])
    keep, skip = [], False
    for a in args:
        if skip:
            skip = False
            continue
        if a in ("-o", "-MF", "-MT"):
            skip = True
            continue
        # Warnings are the release build's job (gcc's -Wtsan, e.g., is not an error here).
        if a in ("-MD", "-c", "-Werror", file) or a.startswith("-O"):
            continue
        if a == f"-I{release_src}":
            a = f"-I{src}"
        if a.startswith("-DFOOTSCAN_BINARY_DIR="):
            a = f'-DFOOTSCAN_BINARY_DIR="{out}"'
        keep.append(a)
    keep += ["-O1", "-g1", "-fsanitize=thread", "-fno-omit-frame-pointer",
             "-c", f"{src}/{rel}", "-o", f"{out}/obj/{name}.o"]
    launcher = ["ccache"] if shutil.which("ccache") else []
    print("cd " + shlex.quote(entry["directory"]) + " && " + shlex.join(launcher + keep))
EOF
echo "tsan-batch: compiling $(wc -l < "$out/compile.sh") pipeline sources with -fsanitize=thread"
xargs -P "$jobs" -I{} -d '\n' bash -c '{}' < "$out/compile.sh"
rm -f "$out/libfootscan_pipeline_tsan.a"
ar rcs "$out/libfootscan_pipeline_tsan.a" $(ls "$out"/obj/*.o | grep -v '_test\.o$')

# Link lines: the release tree's own (ninja -t commands), with the instrumented pipeline library
# and test object, the TSan runtime, and outputs under $out.
link() {  # target, output, [test object]
  local line
  line="$(ninja -C "$release" -t commands "$1" | tail -1)"
  line="${line/ -o bin\/footscan / -o $out/bin/footscan }"
  line="${line/ -o tests\/$1 / -o $out/tests/$1 }"
  line="${line/pipeline\/libfootscan_pipeline.a/$out/libfootscan_pipeline_tsan.a}"
  [[ -n "${3:-}" ]] && line="$(sed -E "s# [^ ]*CMakeFiles/$1\.dir/[^ ]*\.o # $3 #" <<< "$line")"
  if [[ -n "${TSAN_BATCH_LIB_OVERRIDE:-}" ]]; then
    for lib in "$TSAN_BATCH_LIB_OVERRIDE"/lib*.a; do
      line="$(sed -E "s# [^ ]*/$(basename "$lib") # $lib #g" <<< "$line")"
    done
  fi
  line="${line/ -o / -fsanitize=thread -o }"
  (cd "$release" && eval "$line")
}
link footscan "$out/bin/footscan" &
for t in $tests; do link "pipeline_$t" "$out/tests/pipeline_$t" "$out/obj/$t.o" & done
wait
for t in $tests; do [[ -x "$out/tests/pipeline_$t" ]] || { echo "tsan-batch: link of $t failed" >&2; exit 1; }; done
[[ -x "$out/bin/footscan" ]] || { echo "tsan-batch: link of footscan failed" >&2; exit 1; }
ln -sfn "$release/models" "$out/models"
# The tests record their simulated session once and keep it (MakeSession); the release tree's
# run of them (make test) left identical ones (same scene, same seeds). Reusing them spares the
# renderer's minutes in a TSan process; the executor, which is what this job checks, still
# runs every task. Sessions already under $out are kept.
for t in $tests; do
  if [[ -f "$release/testdata/$t/session/manifest.json" && ! -e "$out/testdata/$t/session" ]]; then
    mkdir -p "$out/testdata/$t"
    cp -a "$release/testdata/$t/session" "$out/testdata/$t/session"
  fi
done

options="second_deadlock_stack=1 suppressions=$repo/tools/ci/tsan-suppressions.txt"
if [[ -n "${TSAN_BATCH_LOG_DIR:-}" ]]; then
  mkdir -p "$TSAN_BATCH_LOG_DIR"
  options="halt_on_error=0 exitcode=0 log_path=$TSAN_BATCH_LOG_DIR/tsan $options"
else
  options="halt_on_error=1 $options"
fi
failed=0
for t in $tests; do
  start=$SECONDS
  echo "=== tsan-batch: pipeline/$t ($(date -u +%T), load $(cut -d' ' -f1-3 /proc/loadavg))"
  if ! (cd "$out" && env TSAN_OPTIONS="$options" FOOTSCAN_TEST_TIME_SCALE="$scale" \
          FOOTSCAN_PROGRESS=0 FOOTSCAN_BINARY_DIR="$out" FOOTSCAN_SOURCE_DIR="$src" \
          "$out/tests/pipeline_$t"); then
    failed=1
    echo "=== tsan-batch: pipeline/$t FAILED after $((SECONDS - start)) s"
  else
    echo "=== tsan-batch: pipeline/$t passed in $((SECONDS - start)) s"
  fi
done
exit $failed
