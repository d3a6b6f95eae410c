#include "pipeline/batch_fit.h"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "fitting/foot_measurements.h"
#include "fitting/foot_model_builder.h"

namespace footscan {
namespace {

PreparedScan LoadScan(const SequenceInput& input, size_t index, const FitOptions& options) {
  const TriMesh mesh = input.load(index);
  return PrepareScan(MeshVertices(mesh), MeshFaces(mesh), options);
}

FrameFitRecord MakeRecord(frameset_id_t id, const std::string& side, const FootFitter& fitter,
                          const FrameFit& fit, bool tracked) {
  FrameFitRecord record;
  record.frameset = id;
  record.ok = true;
  record.side = side;
  record.params = fit.params;
  record.contact = fit.contact;
  record.scan_contact_vertices = fit.scan_contact.num_contact;
  record.residuals = fit.residuals;
  record.seconds = fit.seconds;
  record.tracked = tracked;
  try {
    FootMeasurementOptions measure;
    measure.side = ParseFootSide(side);
    record.measurements = MeasureFoot(fit.surface_vertices, fitter.surface().fine_faces, measure);
  } catch (const Error& e) {
    record.measurement_error = e.what();
  }
  return record;
}

// Meshes first, the record last: a frame with a record is complete.
void WriteFrame(const std::filesystem::path& fit_dir, const FrameFitRecord& record,
                const FootFitter* fitter, const FrameFit* fit) {
  const std::filesystem::path json = FrameRecordPath(fit_dir, record.frameset);
  if (fitter != nullptr && fit != nullptr) {
    std::filesystem::path mesh = json;
    WriteMesh(mesh.replace_extension(".ply"),
              MeshFromArrays(fit->model_vertices, fitter->model().faces));
    WriteMesh(json.parent_path() / (json.stem().string() + "-surface.ply"),
              MeshFromArrays(fit->surface_vertices, fitter->surface().fine_faces));
  }
  WriteJsonFileAtomic(json, record.ToJson());
}

std::vector<double> ToStd(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

}  // namespace

std::shared_ptr<const SuprModel> SideFootModel(std::shared_ptr<const SuprModel> right_model,
                                           const std::string& side) {
  if (side == "right") return right_model;
  return std::make_shared<const SuprModel>(MirrorFootModel(*right_model));
}

nlohmann::json SequenceShape::ToJson() const {
  return {{"format", kBatchShapeFormat}, {"version", kBatchShapeVersion}, {"side", side},
          {"betas", ToStd(betas)},       {"framesets", framesets},        {"errors", errors}};
}

SequenceShape SequenceShape::FromJson(const nlohmann::json& json, const std::string& file) {
  const JsonReader root(json, file);
  if (root.Get<std::string>("format") != kBatchShapeFormat) {
    root.Fail("format", fmt::format("expected \"{}\"", kBatchShapeFormat));
  }
  if (root.Get<int>("version") != kBatchShapeVersion) {
    root.Fail("version", fmt::format("expected {}", kBatchShapeVersion));
  }
  SequenceShape shape;
  shape.side = root.Get<std::string>("side");
  if (shape.side != "right" && shape.side != "left") root.Fail("side", "expected right or left");
  const std::vector<double> betas = root.Numbers("betas");
  shape.betas = Eigen::Map<const Eigen::VectorXd>(betas.data(), static_cast<Eigen::Index>(betas.size()));
  for (const JsonReader& id : root.Array("framesets")) {
    shape.framesets.push_back(id.As<frameset_id_t>());
  }
  for (const JsonReader& e : root.Array("errors")) shape.errors.push_back(e.As<std::string>());
  return shape;
}

SequenceShape EstimateSequenceShape(const SequenceInput& input,
                                    std::shared_ptr<const SuprModel> right_model,
                                    const SequenceFitOptions& options) {
  options.Check();
  const size_t n = input.framesets.size();
  if (n == 0) throw InvalidArgument("shape estimate: the sequence has no reconstructed frame");
  const std::vector<std::string> candidates =
      options.side == "auto" ? std::vector<std::string>{"right", "left"}
                             : std::vector<std::string>{options.side};
  std::vector<std::unique_ptr<FootFitter>> fitters;
  for (const std::string& side : candidates) {
    fitters.push_back(
        std::make_unique<FootFitter>(SideFootModel(right_model, side), options.first_frame));
  }
  // Frames spread over the sequence; the side from the first that fits (the better candidate).
  const size_t k = std::min<size_t>(n, static_cast<size_t>(options.shape_frames));
  SequenceShape shape;
  const FootFitter* chosen = nullptr;
  std::vector<PreparedScan> scans;
  std::vector<FootFitParams> starts;
  for (size_t j = 0; j < k; ++j) {
    const size_t index = k == 1 ? 0 : j * (n - 1) / (k - 1);
    try {
      PreparedScan scan = LoadScan(input, index, options.first_frame);
      std::optional<FootFitParams> best_params;
      double best = 1e9;
      size_t best_side = 0;
      std::string last_error = "no candidate side";
      for (size_t c = 0; c < fitters.size(); ++c) {
        if (chosen != nullptr && chosen != fitters[c].get()) continue;
        try {
          const FrameFit fit = fitters[c]->Fit(scan, fitters[c]->Initialize(scan));
          if (fit.residuals.scan_to_model_rms_m < best) {
            best = fit.residuals.scan_to_model_rms_m;
            best_params = fit.params;
            best_side = c;
          }
        } catch (const Error& e) {
          last_error = e.what();
        }
      }
      if (!best_params) throw NumericalError(last_error);
      if (chosen == nullptr) {
        chosen = fitters[best_side].get();
        shape.side = candidates[best_side];
        FOOTSCAN_LOG_INFO("pipeline", "side: {} (scan RMS {:.2f} mm)", shape.side, best * 1e3);
      }
      starts.push_back(*best_params);
      scans.push_back(std::move(scan));
      shape.framesets.push_back(input.framesets[index]);
    } catch (const Error& e) {
      shape.errors.push_back(fmt::format("frameset {}: {}", input.framesets[index], e.what()));
    }
  }
  if (chosen == nullptr || scans.empty()) {
    throw NumericalError(fmt::format(
        "no frame of the sequence could be fitted for the shape estimate ({} tried; first "
        "error: {})", k, shape.errors.empty() ? "none" : shape.errors[0]));
  }
  std::vector<const PreparedScan*> pointers;
  for (const PreparedScan& scan : scans) pointers.push_back(&scan);
  try {
    shape.betas = chosen->FitShared(pointers, starts)[0].params.betas;
  } catch (const Error& e) {
    FOOTSCAN_LOG_WARN("pipeline", "joint shape fit failed ({}); using the first frame's", e.what());
    shape.betas = starts[0].betas;
  }
  return shape;
}

ChunkFitSummary FitChunk(const SequenceInput& input, size_t begin, size_t end,
                         std::shared_ptr<const SuprModel> right_model, const SequenceShape& shape,
                         const SequenceFitOptions& options, const std::filesystem::path& fit_dir) {
  options.Check();
  std::filesystem::create_directories(fit_dir / "frames");
  const std::shared_ptr<const SuprModel> model = SideFootModel(right_model, shape.side);
  FitOptions start_options = options.first_frame;
  start_options.fit_shape = false;
  const FootFitter starter(model, start_options);
  const FootFitter tracker(model, options.tracking);
  ChunkFitSummary summary;
  std::optional<FootFitParams> previous;
  for (size_t i = begin; i < std::min(end, input.framesets.size()); ++i) {
    const frameset_id_t id = input.framesets[i];
    const std::filesystem::path path = FrameRecordPath(fit_dir, id);
    if (options.resume && std::filesystem::exists(path)) {
      const FrameFitRecord record = ReadFrameRecord(path);
      if (record.ok) {
        previous = record.params;
        ++summary.num_resumed;
        continue;
      }
    }
    try {
      FrameFit fit;
      if (previous) {
        fit = tracker.Fit(LoadScan(input, i, options.tracking), *previous, &*previous);
      } else {
        const PreparedScan scan = LoadScan(input, i, options.first_frame);
        fit = starter.Fit(scan, starter.Initialize(scan, &shape.betas));
      }
      WriteFrame(fit_dir, MakeRecord(id, shape.side, starter, fit, previous.has_value()),
                 &starter, &fit);
      previous = fit.params;
      ++summary.num_fitted;
    } catch (const Error& e) {
      FrameFitRecord record;
      record.frameset = id;
      record.side = shape.side;
      record.error = e.what();
      WriteFrame(fit_dir, record, nullptr, nullptr);
      summary.errors.push_back(fmt::format("frameset {}: {}", id, e.what()));
      ++summary.num_failed;
    }
  }
  return summary;
}

SequenceFitSummary WriteFitSummary(const std::vector<frameset_id_t>& framesets,
                                   const SequenceShape& shape, const std::string& model_name,
                                   const SequenceFitOptions& options,
                                   const std::filesystem::path& fit_dir,
                                   const nlohmann::json& info) {
  SequenceFitSummary summary;
  summary.side = shape.side;
  summary.betas = shape.betas;
  summary.num_frames = static_cast<int>(framesets.size());
  nlohmann::json frames = nlohmann::json::array();
  double sum_rms = 0, sum_contact = 0, sum_seconds = 0;
  for (frameset_id_t id : framesets) {
    const std::filesystem::path path = FrameRecordPath(fit_dir, id);
    FrameFitRecord record;
    record.frameset = id;
    if (std::filesystem::exists(path)) {
      record = ReadFrameRecord(path);
    } else {
      record.error = "no fit record (its fit task did not run)";
    }
    frames.push_back({{"frameset", id},
                      {"file", "frames/" + path.filename().string()},
                      {"status", record.ok ? "ok" : "failed"}});
    if (!record.ok) {
      ++summary.num_failed;
      summary.errors.push_back(fmt::format("frameset {}: {}", id, record.error));
      continue;
    }
    ++summary.num_fitted;
    sum_rms += record.residuals.scan_to_model_rms_m;
    summary.max_scan_rms_m = std::max(summary.max_scan_rms_m, record.residuals.scan_to_model_rms_m);
    for (uint8_t c : record.contact) sum_contact += c;
    sum_seconds += record.seconds;
  }
  if (summary.num_fitted > 0) {
    summary.mean_scan_rms_m = sum_rms / summary.num_fitted;
    summary.mean_contact_vertices = sum_contact / summary.num_fitted;
    summary.mean_frame_seconds = sum_seconds / summary.num_fitted;
  }
  nlohmann::json json = summary.ToJson();
  json["format"] = kFitFormat;
  json["version"] = kFitFormatVersion;
  json["model"] = model_name;
  json["surface_levels"] = options.first_frame.surface_levels;
  json["info"] = info;
  json["frames"] = frames;
  WriteJsonFileAtomic(fit_dir / "fit.json", json);
  return summary;
}

}  // namespace footscan
