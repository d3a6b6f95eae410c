#!/usr/bin/env bash
# The main job on the simulated rig, as far as the pipeline exists today (README, `make demo`).
# Builds the project's own SUPR-Foot-structured model, poses, exports and measures it, checks
# the default lab rig and projects the sole through the glass, lists the cameras of every
# backend, records a short synchronized session from 12 sim cameras, verifies and exports it,
# and renders a frameset of the simulated lab rig (foot pressed onto the glass) with its truth.
# Every step must succeed; the script exits non-zero at the first that does not.
#   tools/demo.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
build_dir="${1:-build/release}"
out="${2:-out/demo}"
footscan="$build_dir/bin/footscan"
[[ -x "$footscan" ]] || { echo "demo: $footscan not built (run make build)" >&2; exit 1; }
rm -rf "$out"
mkdir -p "$out"
log="$out/demo.log"
: > "$log"

step() {  # step NAME COMMAND...: runs the command, logs its output, stops the demo on failure
  local name="$1"; shift
  local start end
  start=$(date +%s%N)
  if ! "$@" >> "$log" 2>&1; then
    echo "demo: step '$name' failed; see $log" >&2
    tail -n 20 "$log" >&2
    exit 1
  fi
  end=$(date +%s%N)
  printf '  %-40s %7.2f s\n' "$name" "$(( (end - start) / 1000000 ))e-3"
}

json() {  # json FILE EXPR: one value from a JSON file (python3 is a dependency of the tests)
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$1" "$2"
}

echo "footscan demo -> $out"
# The build makes the models (build/<tree>/models/); the demo builds its own copy to show the
# command and checks the two are byte-identical (the builder is deterministic).
step "model build (right foot)"   "$footscan" model build -o "$out/model/foot-right.npz"
step "model build (left foot)"    "$footscan" model build --side left -o "$out/model/foot-left.npz"
step "model is deterministic"     cmp "$out/model/foot-right.npz" "$build_dir/models/footscan-foot-right.npz"
"$footscan" model info "$out/model/foot-right.npz" --json > "$out/model/info.json"
step "model export (5 shapes, 5 poses)" "$footscan" model export "$out/model/foot-right.npz" \
    -o "$out/model/meshes" --subdivide 2 --frame world
step "model pose (mean foot, world)" "$footscan" model pose "$out/model/foot-right.npz" \
    -o "$out/model/mean-foot.ply" --subdivide 2 --frame world
"$footscan" measure "$out/model/mean-foot.ply" --json > "$out/model/measurements.json"

step "rig check (lab rig)"        "$footscan" rig check tests/data/rigs/lab.json
"$footscan" rig project tests/data/rigs/lab.json --camera 8 0.06 0.0 0.0 --json \
    > "$out/sole-through-glass.json"
"$footscan" devices --sim 12 --no-aravis --json > "$out/devices.json"

python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
cams = [{"name": f"cam{i:02d}", "uri": f"sim:cam{i:02d}", "role": "above" if i < 8 else "below",
         "id": i, "pixel_format": "Mono8", "roi": [0, 0, 1280, 1024], "exposure_s": 0.002}
        for i in range(12)]
config = {"version": 1, "output": "session", "rig": os.path.abspath("tests/data/rigs/lab.json"),
          "frame_rate_hz": 30, "frame_count": 30, "trigger": {"uri": "software:"},
          "cameras": cams}
json.dump(config, open(f"{out}/capture.json", "w"), indent=2)
PY
step "capture (12 sim cameras, 30 framesets)" "$footscan" capture "$out/capture.json" --json --quiet
"$footscan" session info "$out/session" --json > "$out/session-info.json"
step "session verify"             "$footscan" session verify "$out/session"
step "session export (COLMAP folder)" "$footscan" session export "$out/session" \
    -o "$out/export" --frameset 0 --colmap

step "sim render (lab rig, rocking foot)" bash -c \
    "'$footscan' sim render -o '$out/render' --time 0.5 --json > '$out/render-summary.json'"

# The simulated pipeline on a short rocking sequence: record through the sim cameras and the
# recorder, reconstruct every frameset, fit the foot model, and evaluate both against the
# simulator's ground truth. Reconstruction uses the true rig here: calibrating a simulated
# session in the demo lands with the whole-pipeline issue. More frames: raise "frames".
cat > "$out/foot-scene.json" <<'JSON'
{
  "format": "footscan-sim-scene",
  "version": 1,
  "kind": "foot",
  "name": "demo-rocking",
  "render": {"samples_per_axis": 2, "noise": true, "seed": 3},
  "subject": {"side": "right", "seed": 2, "num_betas": 8},
  "motion": {"type": "rocking", "seed": 2, "start_s": 0.25, "frames": 2}
}
JSON
rm -rf "$out/foot-session" "$out/recon" "$out/fit"
step "sim record (lab rig, 2 rocking framesets)" "$footscan" sim record "$out/foot-scene.json" \
    -o "$out/foot-session" --quiet
step "reconstruct (2 framesets)" "$footscan" reconstruct "$out/foot-session" \
    --calib "$out/foot-session/truth/rig.json" -o "$out/recon" --quiet
step "eval recon" bash -c "'$footscan' eval recon '$out/recon' --truth '$out/foot-session/truth' \
    --json > '$out/eval-recon.json'"
step "fit (SUPR-Foot model, 2 frames)" "$footscan" fit "$out/foot-session" --recon "$out/recon" \
    -o "$out/fit" --quiet
step "eval fit" bash -c "'$footscan' eval fit '$out/fit' --truth '$out/foot-session/truth' \
    --json > '$out/eval-fit.json'"

echo
echo "Figures:"
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
def load(name):
    try:
        return json.load(open(f"{out}/{name}"))
    except Exception as e:  # a missing figure is reported, not hidden
        return {"error": str(e)}
info, meas, proj, sess = (load(n) for n in
    ("model/info.json", "model/measurements.json", "sole-through-glass.json", "session-info.json"))
def get(d, *keys, default="?"):
    for k in keys:
        if isinstance(d, dict) and k in d: d = d[k]
        else: return default
    return d
mm = lambda key: f"{1e3 * get(meas, key, default=float('nan')):.1f}"
print(f"  foot model: {get(info,'vertices')} vertices, {get(info,'faces')} faces, "
      f"{len(get(info,'joints',default=[]))} joints, {get(info,'shape_coeffs')} shape components")
print(f"  mean foot (smooth mesh): length {mm('foot_length_m')} mm, ball width {mm('ball_width_m')} mm, "
      f"heel width {mm('heel_width_m')} mm, arch height index {get(meas,'arch_height_index'):.3f}")
print(f"  sole point (0.06, 0, 0) seen through the glass by camera 8: {get(proj,'pixel')}")
print(f"  session: {get(sess,'framesets','complete')} complete framesets of {get(sess,'framesets','count')} "
      f"from {len(get(sess,'cameras',default=[]))} cameras, {get(sess,'framesets','missing_pulses')} missing pulses")
render = load("render-summary.json")
print(f"  rendered foot: {get(render,'model_vertices_in_contact')} model vertices on the glass, "
      f"contact area {get(render,'contact_area_cm2', default=float('nan')):.1f} cm2, "
      f"deepest deformation {get(render,'max_deformation_mm', default=float('nan')):.1f} mm "
      f"(views: {out}/render/contact-sheet.png)")
recon = get(load("eval-recon.json"), "overall", default={})
print(f"  reconstruction vs truth: accuracy median {get(recon,'accuracy_median_mm',default=float('nan')):.2f} mm, "
      f"p95 {get(recon,'accuracy_p95_mm',default=float('nan')):.2f} mm, completeness "
      f"{100*get(recon,'completeness',default=float('nan')):.1f} % (sole "
      f"{100*get(recon,'completeness_sole',default=float('nan')):.1f} %)")
fit = load("eval-fit.json")
print(f"  fit vs truth: vertex error mean {get(fit,'mean_error_mm',default=float('nan')):.2f} mm, "
      f"p95 {get(fit,'p95_error_mm',default=float('nan')):.2f} mm, contact IoU "
      f"{get(fit,'mean_contact_iou',default=float('nan')):.2f}, foot length within "
      f"{get(fit,'max_abs_foot_length_error_mm',default=float('nan')):.2f} mm")
PY
echo
echo "Outputs in $out/ (log: $log): meshes per frameset in $out/recon/frames, fits in $out/fit."
echo "Calibrating the simulated session, the deformation network and the report join the demo"
echo "with the whole-pipeline issue."
