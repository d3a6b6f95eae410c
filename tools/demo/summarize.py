#!/usr/bin/env python3
"""The figures of `make demo` against the targets (tools/demo/targets.json).

  summarize.py OUT_DIR TARGETS_JSON

Reads the evaluations the demo wrote into OUT_DIR (eval-calib.json, subjects/*/eval-recon.json,
subjects/*/eval-fit.json, subjects/*/eval-fit-deformer.json) and the stage times
(timings.tsv), writes OUT_DIR/summary.json, prints a table, and exits 1 if any figure misses
its gate (the issue's target, or the documented measured level where the target is not yet
met). Debian's python3 and its standard library only.
"""
import json
import math
import os
import sys


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as error:  # a missing figure fails its gate, it is not hidden
        return {"error": f"{path}: {error}"}


def figures_of(out, stage, subject):
    """The figures of one stage as a flat dict (percent for fractions)."""
    if stage == "calib":
        return load(os.path.join(out, "eval-calib.json"))
    base = os.path.join(out, "subjects", subject)
    if stage == "recon":
        overall = load(os.path.join(base, "eval-recon.json")).get("overall", {})
        figures = dict(overall)
        for key in ("completeness", "completeness_sole"):
            if key in overall:
                figures[key + "_percent"] = 100.0 * overall[key]
        return figures
    if stage == "fit":
        return load(os.path.join(base, "eval-fit.json"))
    if stage == "deformer":
        path = os.path.join(base, "eval-fit-deformer.json")
        return load(path) if os.path.exists(path) else None
    raise ValueError(stage)


def deformer_summary(out, subjects):
    """Training figures (train-deformer.json) and, per subject fitted with the network, on how
    many frames its refit was kept (frame records: deformer.accepted)."""
    info = {}
    training = load(os.path.join(out, "train-deformer.json"))
    if "training" in training:
        t, d = training["training"], training.get("dataset", {})
        info["training"] = {
            "samples": d.get("num_samples", t["train_samples"] + t["validation_samples"]),
            "runs": d.get("num_runs", 0), "validation_samples": t["validation_samples"],
            "validation_groups": len(t["validation_groups"]), "epochs": t["epochs_run"],
            "validation_rms_mm": 1e3 * t["best_validation_rms_m"]}
    kept = {}
    for subject in subjects:
        frames = os.path.join(out, "subjects", subject, "fit-deformer", "frames")
        if not os.path.isdir(frames):
            continue
        counts = {"frames": 0, "kept": 0}
        for name in sorted(os.listdir(frames)):
            if not name.endswith(".json"):
                continue
            record = load(os.path.join(frames, name))
            if record.get("status") != "ok" or "deformer" not in record:
                continue
            counts["frames"] += 1
            counts["kept"] += 1 if record["deformer"].get("accepted", True) else 0
        kept[subject] = counts
    info["refits_kept"] = kept
    return info


def passes(value, op, bound):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return False
    return value <= bound if op == "le" else value >= bound


def main():
    out, targets_file = sys.argv[1], sys.argv[2]
    targets = load(targets_file)
    subjects = sorted(os.listdir(os.path.join(out, "subjects"))) \
        if os.path.isdir(os.path.join(out, "subjects")) else []
    rows, failed = [], []
    for t in targets["stages"]:
        scopes = [None] if t["stage"] == "calib" else subjects
        for subject in scopes:
            figures = figures_of(out, t["stage"], subject)
            if figures is None:
                continue  # the stage did not run (e.g. no deformer built yet): reported below
            value = figures
            for key in t["figure"].split("."):  # "deformer.contact_error_reduction"
                value = value.get(key) if isinstance(value, dict) else None
            gate = t.get("gate", t["target"])
            ok = passes(value, t["op"], gate)
            row = {"stage": t["stage"], "subject": subject, "figure": t["figure"],
                   "label": t["label"], "unit": t["unit"], "value": value, "op": t["op"],
                   "target": t["target"], "gate": gate,
                   "target_met": passes(value, t["op"], t["target"]),
                   "passed": ok}
            if "error" in figures:
                row["error"] = figures["error"]
            if "note" in t:
                row["note"] = t["note"]
            rows.append(row)
            if not ok:
                failed.append(row)
    timings = []
    timings_file = os.path.join(out, "timings.tsv")
    if os.path.exists(timings_file):
        with open(timings_file) as f:
            for line in f:
                name, seconds = line.rstrip("\n").split("\t")
                timings.append({"step": name, "seconds": float(seconds)})
    deformer_info = deformer_summary(out, subjects)
    stages_run = sorted({r["stage"] for r in rows})
    summary = {"format": "footscan-demo-summary", "version": 1, "passed": not failed,
               "stages_run": stages_run, "figures": rows, "timings": timings,
               "deformer": deformer_info,
               "total_seconds": sum(t["seconds"] for t in timings)}
    with open(os.path.join(out, "summary.json") + ".tmp", "w") as f:
        json.dump(summary, f, indent=2)
    os.replace(os.path.join(out, "summary.json") + ".tmp", os.path.join(out, "summary.json"))

    sign = {"le": "<=", "ge": ">="}
    print(f"  {'stage':<9}{'subject':<16}{'figure':<34}{'value':>10}  {'target':<14}status")
    for r in rows:
        value = "missing" if r["value"] is None else f"{r['value']:.3f}"
        target = f"{sign[r['op']]} {r['target']:g} {r['unit']}".rstrip()
        if not r["passed"]:
            status = f"FAILED (gate {sign[r['op']]} {r['gate']:g})"
        elif r["target_met"]:
            status = "met"
        else:
            status = f"target not yet met (gate {sign[r['op']]} {r['gate']:g}: held)"
        print(f"  {r['stage']:<9}{(r['subject'] or '-'):<16}{r['label']:<34}{value:>10}  "
              f"{target:<14}{status}")
    if deformer_info.get("training"):
        t = deformer_info["training"]
        print(f"  deformer training: {t['samples']} samples from {t['runs']} sessions, "
              f"{t['validation_samples']} held out ({t['validation_groups']} sessions); "
              f"validation RMS {t['validation_rms_mm']:.3f} mm, {t['epochs']} epochs")
    for name, kept in sorted(deformer_info.get("refits_kept", {}).items()):
        print(f"  {name}: the network's refit kept on {kept['kept']} of {kept['frames']} frames "
              "(the others keep the linear fit: it explained the scan better)")
    if "deformer" not in stages_run:
        print("  deformer: not run (footscan train-deformer is not built in this tree)")
    print(f"  total {summary['total_seconds']:.0f} s over {len(timings)} steps")
    if failed:
        print(f"demo: {len(failed)} figure(s) missed their gate:", file=sys.stderr)
        for r in failed:
            print(f"  {r['stage']} {r['subject'] or ''} {r['figure']} = {r['value']} "
                  f"(gate {sign[r['op']]} {r['gate']}) {r.get('error', '')}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
