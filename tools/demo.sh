#!/usr/bin/env bash
# The whole mission on the simulated lab rig (README, `make demo`):
#   1. record a calibration session (12 cameras, 1280 x 1024: a double-sided ChArUco board held
#      in the volume, under the glass, and lying on the glass), calibrate it, evaluate the rig;
#   2. record foot sessions of two subjects (a right foot rocking, a left foot curling its
#      toes; other seeds), reconstruct every frameset with the CALIBRATED rig, evaluate;
#   3. label contact and fit SUPR-Foot to every frame, evaluate;
#   4. record short training sessions of the first subject (rocking and toe curl, spread over
#      the motion's cycle), reconstruct and fit them; train the deformation network on all the
#      first subject's fits (held-out sessions for early stopping) and fit the second subject
#      with it, evaluate with and without it (when `footscan train-deformer` is built);
#   5. write out/demo/summary.json and print a table of the figures against the targets
#      (tools/demo/targets.json). Exits non-zero when a step fails or a figure misses its gate.
#
#   tools/demo.sh [BUILD_DIR] [OUT_DIR]
# Sizes (environment): DEMO_CALIB_POSES (moving board poses, default 48), DEMO_FRAMES
# (framesets per subject, default 5), DEMO_SAMPLES (samples per pixel axis, default 2),
# DEMO_TRAIN_SESSIONS (training sessions per motion of the first subject, default 2),
# DEMO_TRAIN_FRAMES (framesets per training session, default 6) and DEMO_TRAIN_PERIOD (the
# training motions' cycle, seconds, default 0.4) and DEMO_ABOVE_PROJECTORS (speckle projectors
# above the glass in the foot sessions, default 4: one between each two pods, so the side walls
# carry speckle; the layout's default of 2 lights them edge-on, docs/reconstruction.md).
set -euo pipefail
build_dir="${1:-build/release}"
out="${2:-out/demo}"
calib_poses="${DEMO_CALIB_POSES:-48}"
frames="${DEMO_FRAMES:-5}"
samples="${DEMO_SAMPLES:-2}"
train_sessions="${DEMO_TRAIN_SESSIONS:-2}"
train_frames="${DEMO_TRAIN_FRAMES:-6}"
train_period="${DEMO_TRAIN_PERIOD:-0.4}"
above_projectors="${DEMO_ABOVE_PROJECTORS:-4}"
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
foot_scene() {  # foot_scene FILE NAME SIDE MOTION SUBJECT_SEED MOTION_SEED RENDER_SEED START_S FRAMES [PERIOD_S]
  local period=""
  if [[ $# -ge 10 ]]; then period=", \"period_s\": ${10}"; fi
  cat > "$1" <<JSON
{
  "format": "footscan-sim-scene",
  "version": 1,
  "kind": "foot",
  "name": "demo-$2",
  "rig": {"above_projectors": $above_projectors},
  "render": {"samples_per_axis": $samples, "noise": true, "seed": $7},
  "subject": {"side": "$3", "seed": $5, "num_betas": 8},
  "motion": {"type": "$4", "seed": $6, "start_s": $8, "frames": $9$period}
}
JSON
}

record_and_reconstruct() {  # record_and_reconstruct NAME DIR FRAMES
  local name="$1" dir="$2" n="$3"
  step "$name: sim record ($n framesets)" "$footscan" --quiet sim record "$dir/scene.json" \
      -o "$dir/session"
  step "$name: reconstruct (calibrated rig)" "$footscan" --quiet reconstruct "$dir/session" \
      --calib "$rig" -o "$dir/recon"
}

subject() {  # subject NAME SIDE MOTION SEED START_S
  local name="$1" side="$2" motion="$3" seed="$4" start="$5"
  local dir="$out/subjects/$name"
  mkdir -p "$dir"
  foot_scene "$dir/scene.json" "$name" "$side" "$motion" "$seed" "$seed" "$seed" "$start" "$frames"
  record_and_reconstruct "$name" "$dir" "$frames"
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
# The training subject is right-rocking's (subject seed 2): besides its evaluated session, short
# sessions of it rocking (motion seed 2) and curling its toes (motion seed 7) at a faster cycle
# (DEMO_TRAIN_PERIOD, 0.4 s; the simulated deformation is quasi-static, so the period only sets
# which phases the framesets sample), their starts spread over the cycle: 2 sessions of 6
# framesets cover the rocking from heel (centre of mass 0.1) to forefoot (0.9) and both toe
# extremes. Each session is a group of the held-out split (train-deformer holds out whole
# sessions for early stopping).
training_session() {  # training_session MOTION MOTION_SEED INDEX
  local motion="$1" mseed="$2" k="$3"
  local name="train-$motion-$k" dir="$out/training/$motion-$k"
  local start
  start="$(awk -v k="$k" -v n="$train_sessions" -v p="$train_period" \
      'BEGIN { printf "%.4f", p * k / n }')"
  mkdir -p "$dir"
  foot_scene "$dir/scene.json" "$name" right "$motion" 2 "$mseed" "$((20 + k))" "$start" \
      "$train_frames" "$train_period"
  record_and_reconstruct "$name" "$dir" "$train_frames"
  step "$name: fit SUPR-Foot" "$footscan" --quiet fit "$dir/session" --recon "$dir/recon" \
      -o "$dir/fit"
}

if has_command train-deformer; then
  train="$out/subjects/right-rocking"
  test="$out/subjects/left-toe-curl"
  training_runs=("$train/fit")
  for k in $(seq 0 $((train_sessions - 1))); do
    training_session rocking 2 "$k"
    training_runs+=("$out/training/rocking-$k/fit")
    training_session toe_curl 7 "$k"
    training_runs+=("$out/training/toe_curl-$k/fit")
  done
  step "train-deformer (on the right-rocking subject, ${#training_runs[@]} sessions)" \
      to_file "$out/train-deformer.json" \
      "$footscan" --json --quiet train-deformer "${training_runs[@]}" -o "$out/deformer.npz"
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
