#!/usr/bin/env bash
# Measures what a precompiled header of the heavy third-party headers would save per
# translation unit in a configured tree (default build/asan, clang): each source is compiled to a
# scratch object with its own compile command, once as it is and once with -include-pch, and
# the CPU seconds (user + sys) of both are printed. Two PCHs are built first, one with the flags
# of a library source and one with those of a test source (they differ in -fPIC/-fPIE and the
# test definitions, which clang requires to match). docs/reliability-asan.md, "Precompiled
# headers, measured".
#
#   tools/ci/measure-pch.sh [BUILD_DIR] [LIB_SOURCE] [TEST_SOURCE] [SOURCES...]
#   e.g. tools/ci/measure-pch.sh build/asan fitting/fit_frame_init.cc fitting/fit_costs_test.cc \
#            recon/stereo_match.cc sim/render.cc
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$(cd "${1:-$repo/build/asan}" && pwd)"
lib_source="${2:-fitting/fit_frame_init.cc}"
test_source="${3:-fitting/fit_costs_test.cc}"
shift $(( $# < 3 ? $# : 3 ))
sources=("$lib_source" "$test_source" "$@")
work="$(mktemp -d /tmp/measure-pch.XXXXXX)"
trap 'rm -rf "$work"' EXIT

cat > "$work/pch.h" <<'EOF'
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>
#include <Eigen/Core>
#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
EOF

# The compile command of a source, as a shell line without its output and dependency options.
command_of() {
  python3 - "$build" "$repo/$1" <<'EOF'
import json, shlex, sys
build, file = sys.argv[1], sys.argv[2]
for entry in json.load(open(f"{build}/compile_commands.json")):
    if entry["file"] == file:
        args, keep, skip = shlex.split(entry["command"]), [], False
        for a in args:
            if skip:
                skip = False
            elif a in ("-o", "-MF", "-MT"):
                skip = True
            elif a not in ("-MD", "-c", file):
                keep.append(a)
        print(shlex.join(keep))
        break
else:
    sys.exit(f"measure-pch: {file} is not in {build}/compile_commands.json")
EOF
}

cpu() {  # runs "$@" in the build tree, prints its user+sys CPU seconds
  (cd "$build" && /usr/bin/time -f '%U %S' -o "$work/time" "$@" > /dev/null 2> "$work/stderr") ||
    { echo "measure-pch: failed: $(head -c 300 "$work/stderr")" >&2; echo "failed"; return 0; }
  awk '{printf "%.1f", $1 + $2}' "$work/time"
}

for kind in lib test; do
  src="$lib_source"; [[ $kind == test ]] && src="$test_source"
  eval "flags=($(command_of "$src"))"
  t=$(cpu "${flags[@]}" -x c++-header "$work/pch.h" -o "$work/$kind.pch" -Xclang -fno-pch-timestamp \
        -fpch-instantiate-templates)
  echo "pch ($kind flags, from $src): $t s CPU to build"
done
printf '%-40s %12s %12s\n' source "no PCH, s" "PCH, s"
for src in "${sources[@]}"; do
  kind=lib; [[ $src == *_test.cc ]] && kind=test
  eval "flags=($(command_of "$src"))"
  plain=$(cpu "${flags[@]}" -c "$repo/$src" -o "$work/out.o")
  with=$(cpu "${flags[@]}" -include-pch "$work/$kind.pch" -Xclang -fno-pch-timestamp \
           -c "$repo/$src" -o "$work/out.o")
  printf '%-40s %12s %12s\n' "$src" "$plain" "$with"
done
