// EvaluateFit: a fit output folder against the simulator's truth folder.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "fitting/contact_labels.h"
#include "fitting/fit_sequence.h"
#include "fitting/foot_measurements.h"
#include "sim/fit_eval.h"
#include "sim/ground_truth.h"

namespace footscan {

namespace {

FrameEvaluation EvaluateFrame(const std::filesystem::path& frames_dir,
                              const FrameFitRecord& record, const TruthFrameset& truth,
                              const std::string& side) {
  FrameEvaluation out;
  out.frameset = record.frameset;
  if (!record.ok) {
    out.error = record.error;
    return out;
  }
  const std::filesystem::path fit_dir = frames_dir.parent_path();
  const TriMesh surface = ReadMesh(FrameSurfacePath(fit_dir, record.frameset));
  out.surface = MeasureSurfaceError(MeshVertices(surface), truth.fine_vertices, truth.fine_faces,
                                    truth.fine_contact);
  out.truth_contact = std::any_of(truth.fine_contact.begin(), truth.fine_contact.end(),
                                  [](uint8_t c) { return c != 0; });
  if (record.contact.size() != truth.model_contact.size()) {
    throw InvalidArgument(fmt::format(
        "frameset {}: the fit's contact vector has {} entries, the truth's model {}: the fit "
        "used another model than the simulation",
        record.frameset, record.contact.size(), truth.model_contact.size()));
  }
  out.contact_iou = ContactIoU(record.contact, truth.model_contact);
  if (record.linear) {
    const TriMesh linear = ReadMesh(FrameSurfacePath(fit_dir, record.frameset, true));
    out.deformer = true;
    out.linear_surface = MeasureSurfaceError(MeshVertices(linear), truth.fine_vertices,
                                             truth.fine_faces, truth.fine_contact);
    out.linear_contact_iou = ContactIoU(record.linear->contact, truth.model_contact);
  }
  if (record.measurements) {
    FootMeasurementOptions options;
    options.side = ParseFootSide(side);
    const FootMeasurements m = MeasureFoot(truth.fine_vertices, truth.fine_faces, options);
    out.foot_length_error_m = record.measurements->foot_length_m - m.foot_length_m;
    out.ball_width_error_m = record.measurements->ball_width_m - m.ball_width_m;
    out.heel_width_error_m = record.measurements->heel_width_m - m.heel_width_m;
  }
  out.fitted = true;
  return out;
}

void Accumulate(FitAccuracy& a, const SurfaceError& e, double iou, bool contact) {
  if (a.num_frames == 0) a.min_contact_iou = 1.0;
  ++a.num_frames;
  a.mean_error_m += e.mean_m;
  a.p95_error_m += e.p95_m;
  a.mean_contact_iou += iou;
  a.min_contact_iou = std::min(a.min_contact_iou, iou);
  if (contact) {
    a.contact_mean_error_m += e.contact_mean_m;
    a.contact_p95_error_m += e.contact_p95_m;
  }
}

void Finish(FitAccuracy& a, int contact_frames) {
  if (a.num_frames == 0) return;
  a.mean_error_m /= a.num_frames;
  a.p95_error_m /= a.num_frames;
  a.mean_contact_iou /= a.num_frames;
  if (contact_frames > 0) {
    a.contact_mean_error_m /= contact_frames;
    a.contact_p95_error_m /= contact_frames;
  }
}

// The linear and deformer sections over the frames fitted with the deformer stage.
void SummarizeDeformer(FitEvaluation& eval) {
  int contact_frames = 0;
  eval.no_contact_max_increase_m = -1e9;
  for (const FrameEvaluation& f : eval.frames) {
    if (!f.fitted || !f.deformer) continue;
    eval.deformer = true;
    Accumulate(eval.linear, f.linear_surface, f.linear_contact_iou, f.truth_contact);
    Accumulate(eval.with_deformer, f.surface, f.contact_iou, f.truth_contact);
    contact_frames += f.truth_contact ? 1 : 0;
    if (!f.truth_contact) {
      ++eval.num_no_contact_frames;
      eval.no_contact_max_increase_m = std::max(eval.no_contact_max_increase_m,
                                                f.surface.mean_m - f.linear_surface.mean_m);
    }
  }
  if (eval.num_no_contact_frames == 0) eval.no_contact_max_increase_m = 0.0;
  Finish(eval.linear, contact_frames);
  Finish(eval.with_deformer, contact_frames);
}

}  // namespace

nlohmann::json FitAccuracy::ToJson() const {
  return {{"num_frames", num_frames},
          {"mean_error_mm", mean_error_m * 1e3},
          {"p95_error_mm", p95_error_m * 1e3},
          {"contact_mean_error_mm", contact_mean_error_m * 1e3},
          {"contact_p95_error_mm", contact_p95_error_m * 1e3},
          {"mean_contact_iou", mean_contact_iou},
          {"min_contact_iou", min_contact_iou}};
}

FitEvaluation EvaluateFit(const std::filesystem::path& fit_dir,
                          const std::filesystem::path& truth_dir) {
  const std::filesystem::path fit_file = fit_dir / "fit.json";
  const nlohmann::json json = ReadJsonFile(fit_file);
  const JsonReader root(json, fit_file.string());
  if (root.Get<std::string>("format") != kFitFormat) {
    root.Fail("format", "expected \"" + std::string(kFitFormat) + "\"");
  }
  const int version = root.Get<int>("version");
  if (version < kFitFormatMinVersion || version > kFitFormatVersion) {
    root.Fail("version", "expected " + std::to_string(kFitFormatMinVersion) + " to " +
                             std::to_string(kFitFormatVersion));
  }
  const std::string side = root.Get<std::string>("side");
  const GroundTruth truth = ReadGroundTruth(truth_dir);
  std::map<frameset_id_t, const TruthFrameset*> by_id;
  for (const TruthFrameset& t : truth.framesets) by_id[t.frameset] = &t;
  FitEvaluation eval;
  for (const JsonReader& frame : root.Array("frames")) {
    const frameset_id_t id = frame.Get<frameset_id_t>("frameset");
    const auto it = by_id.find(id);
    if (it == by_id.end()) continue;
    const FrameFitRecord record = ReadFrameRecord(fit_dir / frame.Get<std::string>("file"));
    eval.frames.push_back(EvaluateFrame(fit_dir / "frames", record, *it->second, side));
  }
  if (eval.frames.empty()) {
    throw InvalidArgument("no frameset of " + fit_file.string() + " is in the truth " +
                          truth_dir.string() + ": is it the truth of the same session?");
  }
  eval.min_contact_iou = 1.0;
  for (const FrameEvaluation& f : eval.frames) {
    if (!f.fitted) {
      ++eval.num_failed;
      continue;
    }
    ++eval.num_fitted;
    eval.mean_error_m += f.surface.mean_m;
    eval.p95_error_m += f.surface.p95_m;
    eval.contact_mean_error_m += f.surface.contact_mean_m;
    eval.contact_p95_error_m += f.surface.contact_p95_m;
    eval.mean_contact_iou += f.contact_iou;
    eval.min_contact_iou = std::min(eval.min_contact_iou, f.contact_iou);
    eval.max_abs_foot_length_error_m =
        std::max(eval.max_abs_foot_length_error_m, std::abs(f.foot_length_error_m));
    eval.max_abs_ball_width_error_m =
        std::max(eval.max_abs_ball_width_error_m, std::abs(f.ball_width_error_m));
    eval.max_abs_heel_width_error_m =
        std::max(eval.max_abs_heel_width_error_m, std::abs(f.heel_width_error_m));
  }
  if (eval.num_fitted > 0) {
    const double n = eval.num_fitted;
    eval.mean_error_m /= n;
    eval.p95_error_m /= n;
    eval.contact_mean_error_m /= n;
    eval.contact_p95_error_m /= n;
    eval.mean_contact_iou /= n;
  } else {
    eval.min_contact_iou = 0.0;
  }
  SummarizeDeformer(eval);
  return eval;
}

nlohmann::json FitEvaluation::ToJson() const {
  nlohmann::json frames_json = nlohmann::json::array();
  for (const FrameEvaluation& f : frames) {
    nlohmann::json j = {{"frameset", f.frameset}, {"fitted", f.fitted}};
    if (!f.fitted) {
      j["error"] = f.error;
    } else {
      j["mean_error_mm"] = f.surface.mean_m * 1e3;
      j["p95_error_mm"] = f.surface.p95_m * 1e3;
      j["contact_mean_error_mm"] = f.surface.contact_mean_m * 1e3;
      j["contact_p95_error_mm"] = f.surface.contact_p95_m * 1e3;
      j["contact_iou"] = f.contact_iou;
      j["foot_length_error_mm"] = f.foot_length_error_m * 1e3;
      j["ball_width_error_mm"] = f.ball_width_error_m * 1e3;
      j["heel_width_error_mm"] = f.heel_width_error_m * 1e3;
      j["truth_contact"] = f.truth_contact;
      if (f.deformer) {
        j["linear"] = {{"mean_error_mm", f.linear_surface.mean_m * 1e3},
                       {"p95_error_mm", f.linear_surface.p95_m * 1e3},
                       {"contact_mean_error_mm", f.linear_surface.contact_mean_m * 1e3},
                       {"contact_p95_error_mm", f.linear_surface.contact_p95_m * 1e3},
                       {"contact_iou", f.linear_contact_iou}};
      }
    }
    frames_json.push_back(j);
  }
  nlohmann::json out = {{"num_frames", frames.size()},
          {"num_fitted", num_fitted},
          {"num_failed", num_failed},
          {"mean_error_mm", mean_error_m * 1e3},
          {"p95_error_mm", p95_error_m * 1e3},
          {"contact_mean_error_mm", contact_mean_error_m * 1e3},
          {"contact_p95_error_mm", contact_p95_error_m * 1e3},
          {"mean_contact_iou", mean_contact_iou},
          {"min_contact_iou", min_contact_iou},
          {"max_abs_foot_length_error_mm", max_abs_foot_length_error_m * 1e3},
          {"max_abs_ball_width_error_mm", max_abs_ball_width_error_m * 1e3},
          {"max_abs_heel_width_error_mm", max_abs_heel_width_error_m * 1e3},
          {"frames", frames_json}};
  if (deformer) {
    out["linear"] = linear.ToJson();
    out["deformer"] = with_deformer.ToJson();
    out["deformer"]["no_contact_frames"] = num_no_contact_frames;
    out["deformer"]["no_contact_max_increase_mm"] = no_contact_max_increase_m * 1e3;
    const double lin = linear.contact_mean_error_m;
    out["deformer"]["contact_error_reduction"] =
        lin > 0 ? (lin - with_deformer.contact_mean_error_m) / lin : 0.0;
  }
  return out;
}

std::string FitEvaluation::Table() const {
  std::string out = fmt::format(
      "frames evaluated             {} ({} fitted, {} failed)\n"
      "vertex error, mean           {:.2f} mm\n"
      "vertex error, 95th pct       {:.2f} mm\n"
      "contact region, mean / p95   {:.2f} / {:.2f} mm\n"
      "contact IoU, mean / min      {:.3f} / {:.3f}\n"
      "max |error| foot length      {:.2f} mm\n"
      "max |error| ball width       {:.2f} mm\n"
      "max |error| heel width       {:.2f} mm\n",
      frames.size(), num_fitted, num_failed, mean_error_m * 1e3, p95_error_m * 1e3,
      contact_mean_error_m * 1e3, contact_p95_error_m * 1e3, mean_contact_iou, min_contact_iou,
      max_abs_foot_length_error_m * 1e3, max_abs_ball_width_error_m * 1e3,
      max_abs_heel_width_error_m * 1e3);
  if (!deformer) return out;
  out += fmt::format(
      "\n{:<29}{:>10}{:>10}\n"
      "{:<29}{:>10.2f}{:>10.2f} mm\n{:<29}{:>10.2f}{:>10.2f} mm\n"
      "{:<29}{:>10.2f}{:>10.2f} mm\n{:<29}{:>10.3f}{:>10.3f}\n"
      "frames without contact       {} (largest increase with the network {:+.3f} mm)\n",
      "", "linear", "deformer", "vertex error, mean", linear.mean_error_m * 1e3,
      with_deformer.mean_error_m * 1e3, "vertex error, 95th pct", linear.p95_error_m * 1e3,
      with_deformer.p95_error_m * 1e3, "contact region, mean", linear.contact_mean_error_m * 1e3,
      with_deformer.contact_mean_error_m * 1e3, "contact IoU, mean", linear.mean_contact_iou,
      with_deformer.mean_contact_iou, num_no_contact_frames, no_contact_max_increase_m * 1e3);
  return out;
}

}  // namespace footscan
