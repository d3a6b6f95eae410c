// The fit output records (docs/formats.md, "Fit output") and the reconstruction folder reader.
#include <fmt/format.h>

#include <algorithm>
#include <regex>

#include "core/error.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "core/rigid3.h"
#include "fitting/fit_sequence.h"

namespace footscan {

namespace {

nlohmann::json Vector(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

Eigen::VectorXd ToVector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

std::filesystem::path FrameRecordPath(const std::filesystem::path& fit_dir, frameset_id_t id) {
  return fit_dir / "frames" / fmt::format("{:06d}.json", id);
}

std::filesystem::path FrameSurfacePath(const std::filesystem::path& fit_dir, frameset_id_t id,
                                       bool linear) {
  return fit_dir / "frames" / fmt::format("{:06d}{}.ply", id, linear ? "-linear-surface" : "-surface");
}

namespace {

nlohmann::json ParamsJson(const FootFitParams& params) {
  return {{"rotation", Vector(params.rotation)},
          {"translation", Vector(params.translation)},
          {"pose", Vector(params.ModelParams().pose)},
          {"betas", Vector(params.betas)}};
}

FootFitParams ReadParams(const JsonReader& params) {
  FootFitParams out;
  out.rotation = ToVector(params.Numbers("rotation", 3));
  out.translation = ToVector(params.Numbers("translation", 3));
  const std::vector<double> pose = params.Numbers("pose");
  if (pose.size() < 6 || pose.size() % 3 != 0) params.Fail("pose", "expected 3 J values");
  out.pose = ToVector(pose).tail(static_cast<Eigen::Index>(pose.size() - 3));
  out.betas = ToVector(params.Numbers("betas"));
  return out;
}

std::vector<uint8_t> ReadContact(const JsonReader& root) {
  std::vector<uint8_t> contact;
  for (const JsonReader& c : root.Array("contact")) contact.push_back(c.As<int>() != 0);
  return contact;
}

FitResiduals ReadResiduals(const JsonReader& residuals) {
  FitResiduals out;
  out.scan_to_model_rms_m = residuals.Get<double>("scan_to_model_rms_m");
  out.scan_to_model_mean_m = residuals.Get<double>("scan_to_model_mean_m");
  out.model_to_scan_rms_m = residuals.Get<double>("model_to_scan_rms_m");
  out.inlier_fraction = residuals.Get<double>("inlier_fraction");
  out.below_glass_max_m = residuals.Get<double>("below_glass_max_m");
  out.num_scan_points = residuals.Get<int>("num_scan_points");
  out.num_model_points = residuals.Get<int>("num_model_points");
  out.final_cost = residuals.Get<double>("final_cost");
  out.outer_iterations = residuals.Get<int>("outer_iterations");
  out.solver_iterations = residuals.Get<int>("solver_iterations");
  return out;
}

}  // namespace

nlohmann::json FrameFitRecord::ToJson() const {
  nlohmann::json json = {{"format", kFitFrameFormat}, {"version", kFitFormatVersion},
                         {"frameset", frameset},      {"status", ok ? "ok" : "failed"},
                         {"side", side}};
  if (!ok) {
    json["error"] = error;
    return json;
  }
  const Eigen::Matrix3d r = params.WorldFromModelRotation3();
  const Eigen::Quaterniond q(r);
  json["world_from_model"] = {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                              {"translation", Vector(params.translation)}};
  json["params"] = ParamsJson(params);
  json["contact"] = contact;
  json["scan_contact_vertices"] = scan_contact_vertices;
  json["residuals"] = residuals.ToJson();
  if (measurements) {
    json["measurements"] = measurements->ToJson();
  } else {
    json["measurements"] = nullptr;
    json["measurement_error"] = measurement_error;
  }
  json["mesh"] = fmt::format("{:06d}.ply", frameset);
  json["surface_mesh"] = fmt::format("{:06d}-surface.ply", frameset);
  json["seconds"] = seconds;
  json["tracked"] = tracked;
  if (linear) {
    json["linear"] = {{"params", ParamsJson(linear->params)},
                      {"contact", linear->contact},
                      {"residuals", linear->residuals.ToJson()},
                      {"surface_mesh", fmt::format("{:06d}-linear-surface.ply", frameset)}};
    // The deformer stage keeps the linear fit, without offsets, when the network's refit
    // explains the scan worse (fit_frame.h): such a frame has no offset.
    json["deformer"] = {{"mean_rest_offset_m", mean_rest_offset_m},
                        {"max_rest_offset_m", max_rest_offset_m},
                        {"accepted", max_rest_offset_m > 0.0}};
  }
  return json;
}

FrameFitRecord FrameFitRecord::FromJson(const nlohmann::json& json, const std::string& file) {
  const JsonReader root(json, file);
  if (root.Get<std::string>("format") != kFitFrameFormat) {
    root.Fail("format", "expected \"" + std::string(kFitFrameFormat) + "\"");
  }
  const int version = root.Get<int>("version");
  if (version < kFitFormatMinVersion || version > kFitFormatVersion) {
    root.Fail("version", "expected " + std::to_string(kFitFormatMinVersion) + " to " +
                             std::to_string(kFitFormatVersion));
  }
  FrameFitRecord record;
  record.frameset = root.Get<frameset_id_t>("frameset");
  const std::string status = root.Get<std::string>("status");
  if (status != "ok" && status != "failed") root.Fail("status", "expected \"ok\" or \"failed\"");
  record.ok = status == "ok";
  record.side = root.Get<std::string>("side");
  if (!record.ok) {
    record.error = root.Get<std::string>("error");
    return record;
  }
  record.params = ReadParams(root.Object("params"));
  record.contact = ReadContact(root);
  record.scan_contact_vertices = root.Get<int>("scan_contact_vertices");
  record.residuals = ReadResiduals(root.Object("residuals"));
  if (root.Has("linear")) {
    const JsonReader linear = root.Object("linear");
    record.linear = LinearFitRecord{ReadParams(linear.Object("params")), ReadContact(linear),
                                    ReadResiduals(linear.Object("residuals"))};
    const JsonReader deformer = root.Object("deformer");
    record.mean_rest_offset_m = deformer.Get<double>("mean_rest_offset_m");
    record.max_rest_offset_m = deformer.Get<double>("max_rest_offset_m");
  }
  if (root.Has("measurements") && !json["measurements"].is_null()) {
    const JsonReader m = root.Object("measurements");
    FootMeasurements out;
    out.foot_length_m = m.Get<double>("foot_length_m");
    out.ball_width_m = m.Get<double>("ball_width_m");
    out.heel_width_m = m.Get<double>("heel_width_m");
    out.ball_girth_m = m.Get<double>("ball_girth_m");
    out.instep_girth_m = m.Get<double>("instep_girth_m");
    out.arch_height_m = m.Get<double>("arch_height_m");
    out.truncated_length_m = m.Get<double>("truncated_length_m");
    out.arch_height_index = m.Get<double>("arch_height_index");
    record.measurements = out;
  } else {
    record.measurement_error = root.GetOr<std::string>("measurement_error", "");
  }
  record.seconds = root.Get<double>("seconds");
  record.tracked = root.Get<bool>("tracked");
  return record;
}

FrameFitRecord ReadFrameRecord(const std::filesystem::path& file) {
  return FrameFitRecord::FromJson(ReadJsonFile(file), file.string());
}

std::string SequenceFitSummary::BriefReport() const {
  std::string out = fmt::format(
      "fitted {} of {} frames ({} failed, {} resumed), {} foot\n"
      "scan to model RMS: mean {:.2f} mm, max {:.2f} mm; contact vertices {:.1f} per frame\n"
      "shape {:.2f} s, tracking {:.2f} s, {:.0f} ms per frame\n",
      num_fitted, num_frames, num_failed, num_resumed, side, mean_scan_rms_m * 1e3,
      max_scan_rms_m * 1e3, mean_contact_vertices, shape_seconds, tracking_seconds,
      mean_frame_seconds * 1e3);
  if (deformer) {
    out += fmt::format("deformer stage: linear scan RMS {:.2f} mm -> {:.2f} mm, mean offset {:.2f} mm\n",
                       mean_linear_scan_rms_m * 1e3, mean_scan_rms_m * 1e3, mean_rest_offset_m * 1e3);
  }
  for (const std::string& e : errors) out += "  " + e + "\n";
  return out;
}

nlohmann::json SequenceFitSummary::ToJson() const {
  return {{"side", side},
          {"betas", Vector(betas)},
          {"num_frames", num_frames},
          {"num_fitted", num_fitted},
          {"num_failed", num_failed},
          {"num_resumed", num_resumed},
          {"mean_scan_rms_m", mean_scan_rms_m},
          {"max_scan_rms_m", max_scan_rms_m},
          {"mean_contact_vertices", mean_contact_vertices},
          {"shape_seconds", shape_seconds},
          {"tracking_seconds", tracking_seconds},
          {"mean_frame_seconds", mean_frame_seconds},
          {"deformer", deformer},
          {"mean_linear_scan_rms_m", mean_linear_scan_rms_m},
          {"mean_rest_offset_m", mean_rest_offset_m},
          {"errors", errors}};
}

SequenceInput ReconFrames(const std::filesystem::path& recon_dir) {
  std::filesystem::path dir = recon_dir / "frames";
  if (!std::filesystem::is_directory(dir)) dir = recon_dir;
  if (!std::filesystem::is_directory(dir)) {
    throw NotFound("reconstruction folder " + recon_dir.string() +
                   " does not exist; run `footscan reconstruct` first");
  }
  static const std::regex kName(R"((\d{6})\.ply)");
  std::vector<std::pair<frameset_id_t, std::filesystem::path>> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::smatch match;
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, match, kName)) {
      files.emplace_back(static_cast<frameset_id_t>(std::stoul(match[1].str())), entry.path());
    }
  }
  if (files.empty()) {
    throw NotFound("no frame meshes (NNNNNN.ply) in " + dir.string() +
                   "; expected the output of `footscan reconstruct`");
  }
  std::sort(files.begin(), files.end());
  SequenceInput input;
  auto paths = std::make_shared<std::vector<std::filesystem::path>>();
  for (const auto& [id, path] : files) {
    input.framesets.push_back(id);
    paths->push_back(path);
  }
  input.load = [paths](size_t index) { return ReadMesh((*paths)[index]); };
  return input;
}

}  // namespace footscan
