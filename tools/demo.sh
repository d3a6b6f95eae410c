#!/usr/bin/env bash
# The whole mission on the simulated lab rig (README, `make demo`):
#   1. record a calibration session (12 cameras, 1280 x 1024: a double-sided ChArUco board held
#      in the volume, under the glass, and lying on the glass), calibrate it, evaluate the rig;
#   2. record foot sessions of two subjects (a right foot rocking, a left foot curling its
#      toes; other seeds), reconstruct every frameset with the CALIBRATED rig, evaluate;
#   3. label contact and fit SUPR-Foot to every frame, evaluate;
#   4. train the deformation network on the first subject's fits and fit the second subject
#      with it, evaluate with and without it (when `footscan train-deformer` is built);
#   5. write out/demo/summary.json and print a table of the figures against the targets
#      (tools/demo/targets.json). Exits non-zero when a step fails or a figure misses its gate.
#
#   tools/demo.sh [BUILD_DIR] [OUT_DIR]
# Sizes (environment): DEMO_CALIB_POSES (moving board poses, default 48), DEMO_FRAMES
# (framesets per subject, default 5), DEMO_SAMPLES (samples per pixel axis, default 2).
set -euo pipefail
build_dir="${1:-build/release}"
out="${2:-out/demo}"
calib_poses="${DEMO_CALIB_POSES:-48}"
frames="${DEMO_FRAMES:-5}"
samples="${DEMO_SAMPLES:-2}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
footscan="$build_dir/bin/footscan"
[[ -x "$footscan" ]] || { echo "demo: $footscan not built (run make build)" >&2; exit 1; }
rm -rf "$out"
mkdir -p "$out/subjects"
log="$out/demo.log"
timings="$out/timings.tsv"
: > "$log"
: > "$timings"
demo_start=$(date +%s)

step() {  # step NAME COMMAND...: runs the command, logs its output, stops the demo on failure
  local name="$1"; shift
  local start end
  start=$(date +%s%N)
  echo "== $name: $*" >> "$log"
  if ! "$@" >> "$log" 2>&1; then
    echo "demo: step '$name' failed; see $log" >&2
    tail -n 20 "$log" >&2
    exit 1
  fi
  end=$(date +%s%N)
  printf '%s\t%s\n' "$name" "$(( (end - start) / 1000000 ))e-3" >> "$timings"
  printf '  %-52s %7.1f s\n' "$name" "$(( (end - start) / 1000000 ))e-3"
}

to_file() {  # to_file FILE COMMAND...: the command's stdout into FILE (for --json summaries)
  local file="$1"; shift
  "$@" > "$file"
}

has_command() {  # has_command WORDS...: whether `footscan WORDS --help` works in this build
  "$footscan" "$@" --help > /dev/null 2>&1
}

echo "footscan demo -> $out (calibration: $calib_poses moving poses; $frames framesets per subject)"

# --- 0. The foot model and the rig ------------------------------------------------------------
step "model build (right and left foot)" bash -c "'$footscan' model build -o '$out/model/foot-right.npz' && \
    '$footscan' model build --side left -o '$out/model/foot-left.npz'"
step "model is deterministic" cmp "$out/model/foot-right.npz" "$build_dir/models/footscan-foot-right.npz"
step "rig check (lab rig)" "$footscan" rig check tests/data/rigs/lab.json

# --- 1. Calibration ---------------------------------------------------------------------------
cat > "$out/calib-scene.json" <<JSON
{
  "format": "footscan-sim-scene",
  "version": 1,
  "kind": "calibration",
  "name": "demo-calibration",
  "render": {"samples_per_axis": $samples, "noise": true, "seed": 5},
  "calibration": {"moving_poses": $calib_poses, "glass_poses": true, "seed": 3}
}
JSON
step "sim record (calibration session, 12 cameras)" "$footscan" --quiet sim record \
    "$out/calib-scene.json" -o "$out/calib-session" --no-masks
step "calibrate (detect, bundle adjustment with refraction)" to_file "$out/calibrate.json" \
    "$footscan" --json --quiet calibrate "$out/calib-session" -o "$out/calib/rig.json"
step "eval calib (against the true rig)" to_file "$out/eval-calib.json" \
    "$footscan" --json eval calib "$out/calib/rig.json" --truth "$out/calib-session/truth/rig.json"
rig="$out/calib/rig.json"

# --- 2./3. Two subjects: record, reconstruct with the calibrated rig, fit ----------------------
subject() {  # subject NAME SIDE MOTION SEED START_S
  local name="$1" side="$2" motion="$3" seed="$4" start="$5"
  local dir="$out/subjects/$name"
  mkdir -p "$dir"
  cat > "$dir/scene.json" <<JSON
{
  "format": "footscan-sim-scene",
  "version": 1,
  "kind": "foot",
  "name": "demo-$name",
  "render": {"samples_per_axis": $samples, "noise": true, "seed": $seed},
  "subject": {"side": "$side", "seed": $seed, "num_betas": 8},
  "motion": {"type": "$motion", "seed": $seed, "start_s": $start, "frames": $frames}
}
JSON
  step "$name: sim record ($frames framesets)" "$footscan" --quiet sim record "$dir/scene.json" \
      -o "$dir/session"
  step "$name: reconstruct (calibrated rig)" "$footscan" --quiet reconstruct "$dir/session" \
      --calib "$rig" -o "$dir/recon"
  step "$name: eval recon" to_file "$dir/eval-recon.json" \
      "$footscan" --json eval recon "$dir/recon" --truth "$dir/session/truth"
  step "$name: fit SUPR-Foot, label contact" "$footscan" --quiet fit "$dir/session" \
      --recon "$dir/recon" -o "$dir/fit"
  step "$name: eval fit" to_file "$dir/eval-fit.json" \
      "$footscan" --json eval fit "$dir/fit" --truth "$dir/session/truth"
}
subject right-rocking right rocking 2 0.25
subject left-toe-curl left toe_curl 5 0.10

# --- 4. The deformation network: trained on one subject, applied to the other ----------------
if has_command train-deformer; then
  train="$out/subjects/right-rocking"
  test="$out/subjects/left-toe-curl"
  step "train-deformer (on right-rocking)" "$footscan" --quiet train-deformer "$train/fit" \
      -o "$out/deformer.npz"
  step "left-toe-curl: fit with the network" "$footscan" --quiet fit "$test/session" \
      --recon "$test/recon" -o "$test/fit-deformer" --deformer "$out/deformer.npz"
  step "left-toe-curl: eval fit with the network" to_file "$test/eval-fit-deformer.json" \
      "$footscan" --json eval fit "$test/fit-deformer" --truth "$test/session/truth"
fi

# --- 5. Report and summary --------------------------------------------------------------------
if has_command report; then
  for dir in "$out"/subjects/*/; do
    name="$(basename "$dir")"
    fit="$dir/fit"
    [[ -d "$dir/fit-deformer" ]] && fit="$dir/fit-deformer"
    step "$name: report (HTML)" "$footscan" --quiet report -o "$dir/report" \
        --session "$dir/session" --recon "$dir/recon" --fit "$fit" \
        --calib-report "$out/calib/rig_report" --truth "$dir/session/truth" --title "footscan demo: $name"
  done
fi

echo
echo "Figures against the targets (tools/demo/targets.json):"
status=0
python3 "$here/demo/summarize.py" "$out" "$here/demo/targets.json" || status=$?
echo
echo "Outputs in $out/ (log: $log, summary: $out/summary.json):"
echo "  calibration: $out/calib/rig.json, report $out/calib/rig_report/report.html"
echo "  per subject: $out/subjects/<name>/{session,recon/frames,fit}, eval-*.json"
echo "  reports: $out/subjects/<name>/report/index.html (where footscan report is built)"
echo "demo: $(( $(date +%s) - demo_start )) s"
exit "$status"
