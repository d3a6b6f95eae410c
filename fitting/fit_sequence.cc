#include "fitting/fit_sequence.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <mutex>

#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "core/options.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "fitting/foot_model_builder.h"

namespace footscan {

SequenceFitOptions::SequenceFitOptions() {
  first_frame.max_outer_iterations = 10;
  first_frame.max_solver_iterations = 10;
  tracking.max_outer_iterations = 4;
  tracking.max_solver_iterations = 6;
  tracking.fit_shape = false;
}

void SequenceFitOptions::Check() const {
  first_frame.Check();
  tracking.Check();
  OptionChecker check("SequenceFitOptions");
  check.GreaterEqual("shape_frames", shape_frames, 1);
  check.That("side", side, side == "auto" || side == "right" || side == "left",
             "must be auto, right or left");
  check.GreaterEqual("num_chunks", num_chunks, 0);
  check.GreaterEqual("min_chunk_frames", min_chunk_frames, 1);
  check.That("tracking.num_betas", tracking.num_betas,
             tracking.num_betas == first_frame.num_betas, "must equal first_frame.num_betas");
}

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

PreparedScan LoadScan(const SequenceInput& input, size_t index, const FitOptions& options) {
  const TriMesh mesh = input.load(index);
  return PrepareScan(MeshVertices(mesh), MeshFaces(mesh), options);
}

std::vector<double> ToStd(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

// Writes a frame's record and meshes (meshes first, the record last: a frame with a record is
// complete).
void WriteFrame(const std::filesystem::path& fit_dir, const FrameFitRecord& record,
                const FootFitter* fitter, const FrameFit* fit) {
  const std::filesystem::path json = FrameRecordPath(fit_dir, record.frameset);
  if (fit != nullptr && fitter != nullptr) {
    std::filesystem::path mesh = json;
    WriteMesh(mesh.replace_extension(".ply"),
              MeshFromArrays(fit->model_vertices, fitter->model().faces));
    const FaceMatrix& faces = fitter->surface().fine_faces;
    WriteMesh(FrameSurfacePath(fit_dir, record.frameset),
              MeshFromArrays(fit->surface_vertices, faces));
    if (fit->linear) {
      WriteMesh(FrameSurfacePath(fit_dir, record.frameset, true),
                MeshFromArrays(fit->linear->surface_vertices, faces));
    }
  }
  WriteJsonFileAtomic(json, record.ToJson());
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
  if (fit.linear) {
    record.linear = LinearFitRecord{fit.linear->params, fit.linear->contact, fit.linear->residuals};
    const Eigen::VectorXd norms = fit.rest_offsets.rowwise().norm();
    record.mean_rest_offset_m = norms.size() > 0 ? norms.mean() : 0.0;
    record.max_rest_offset_m = norms.size() > 0 ? norms.maxCoeff() : 0.0;
  }
  try {
    FootMeasurementOptions measure;
    measure.side = ParseFootSide(side);
    record.measurements = MeasureFoot(fit.surface_vertices, fitter.surface().fine_faces, measure);
  } catch (const Error& e) {
    record.measurement_error = e.what();
  }
  return record;
}

// The "ok" record of a frame, if it has one.
std::optional<FrameFitRecord> OkRecord(const std::filesystem::path& fit_dir, frameset_id_t id) {
  const std::filesystem::path path = FrameRecordPath(fit_dir, id);
  if (!std::filesystem::exists(path)) return std::nullopt;
  FrameFitRecord record = ReadFrameRecord(path);
  if (!record.ok) return std::nullopt;
  return record;
}

// The better of the candidate sides on one scan (index into `fitters`), with its fit.
std::pair<size_t, FootFitParams> ChooseSide(const std::vector<std::unique_ptr<FootFitter>>& fitters,
                                            const PreparedScan& scan) {
  std::optional<FootFitParams> best_params;
  double best = 1e9;
  size_t best_side = 0;
  std::string last_error = "no candidate side";
  for (size_t c = 0; c < fitters.size(); ++c) {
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
  FOOTSCAN_LOG_INFO("fitting", "side: candidate {} of {} (scan RMS {:.2f} mm)", best_side + 1,
                    fitters.size(), best * 1e3);
  return {best_side, *best_params};
}

}  // namespace

std::shared_ptr<const SuprModel> SideFootModel(std::shared_ptr<const SuprModel> right_model,
                                               const std::string& side) {
  if (side == "right") return right_model;
  return std::make_shared<const SuprModel>(MirrorFootModel(*right_model));
}

nlohmann::json SequenceShape::ToJson() const {
  return {{"format", kSequenceShapeFormat}, {"version", kSequenceShapeVersion},
          {"side", side},                   {"betas", ToStd(betas)},
          {"framesets", framesets},         {"errors", errors}};
}

SequenceShape SequenceShape::FromJson(const nlohmann::json& json, const std::string& file) {
  const JsonReader root(json, file);
  if (root.Get<std::string>("format") != kSequenceShapeFormat) {
    root.Fail("format", fmt::format("expected \"{}\"", kSequenceShapeFormat));
  }
  if (root.Get<int>("version") != kSequenceShapeVersion) {
    root.Fail("version", fmt::format("expected {}", kSequenceShapeVersion));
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

std::filesystem::path ShapeFilePath(const std::filesystem::path& fit_dir) {
  return fit_dir / "shape.json";
}

void WriteSequenceShape(const std::filesystem::path& file, const SequenceShape& shape) {
  WriteJsonFileAtomic(file, shape.ToJson());
}

SequenceShape ReadSequenceShape(const std::filesystem::path& file) {
  return SequenceShape::FromJson(ReadJsonFile(file), file.string());
}

SequenceShape EstimateSequenceShape(const SequenceInput& input,
                                    std::shared_ptr<const SuprModel> right_model,
                                    const SequenceFitOptions& options) {
  options.Check();
  if (!right_model) throw InvalidArgument("EstimateSequenceShape: no model");
  const size_t n = input.framesets.size();
  if (n == 0) throw InvalidArgument("shape estimate: the sequence has no frames");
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
  std::vector<PreparedScan> scans;
  std::vector<FootFitParams> starts;
  for (size_t j = 0; j < k; ++j) {
    const size_t index = k == 1 ? 0 : j * (n - 1) / (k - 1);
    try {
      PreparedScan scan = LoadScan(input, index, options.first_frame);
      auto [side, params] = ChooseSide(fitters, scan);
      if (shape.side.empty()) {  // keep only the chosen side's fitter
        shape.side = candidates[side];
        std::unique_ptr<FootFitter> chosen = std::move(fitters[side]);
        fitters.clear();
        fitters.push_back(std::move(chosen));
        FOOTSCAN_LOG_INFO("fitting", "side: {}", shape.side);
      }
      starts.push_back(params);
      scans.push_back(std::move(scan));
      shape.framesets.push_back(input.framesets[index]);
    } catch (const Error& e) {
      shape.errors.push_back(fmt::format("frameset {}: {}", input.framesets[index], e.what()));
      FOOTSCAN_LOG_WARN("fitting", "frameset {}: {}", input.framesets[index], e.what());
    }
  }
  if (shape.side.empty() || scans.empty()) {
    throw NumericalError(fmt::format(
        "no frame of the sequence could be fitted for the shape estimate ({} tried; first "
        "error: {})", k, shape.errors.empty() ? "none" : shape.errors[0]));
  }
  std::vector<const PreparedScan*> pointers;
  for (const PreparedScan& scan : scans) pointers.push_back(&scan);
  try {
    shape.betas = fitters[0]->FitShared(pointers, starts)[0].params.betas;
  } catch (const Error& e) {
    FOOTSCAN_LOG_WARN("fitting", "joint shape fit failed ({}); using the first frame's", e.what());
    shape.betas = starts[0].betas;
  }
  return shape;
}

ChunkFitter::ChunkFitter(std::shared_ptr<const SuprModel> right_model, const SequenceShape& shape,
                         const SequenceFitOptions& options)
    : shape_(shape), options_(options) {
  options_.Check();
  if (!right_model) throw InvalidArgument("ChunkFitter: no model");
  if (shape.side != "right" && shape.side != "left") {
    throw InvalidArgument("ChunkFitter: the shape's side must be right or left, got '" +
                          shape.side + "'");
  }
  model_ = SideFootModel(right_model, shape.side);
  const DeformerStage deformer{options.deformer, shape.side == "left"};
  FitOptions start_options = options.first_frame;
  start_options.fit_shape = false;
  starter_ = std::make_unique<FootFitter>(model_, start_options, deformer);
  tracker_ = std::make_unique<FootFitter>(model_, options.tracking, deformer);
}

ChunkFitSummary ChunkFitter::Fit(const SequenceInput& input, size_t begin, size_t end,
                                 const std::filesystem::path& fit_dir,
                                 const std::function<void()>& on_frame) const {
  std::filesystem::create_directories(fit_dir / "frames");
  end = std::min(end, input.framesets.size());
  ChunkFitSummary summary;
  std::optional<FootFitParams> previous;
  if (options_.chunk_from_previous && begin > 0 && begin < end) {
    if (auto record = OkRecord(fit_dir, input.framesets[begin - 1])) previous = record->params;
  }
  for (size_t i = begin; i < end; ++i) {
    const frameset_id_t id = input.framesets[i];
    if (options_.resume) {
      if (auto record = OkRecord(fit_dir, id)) {
        previous = record->params;
        ++summary.num_resumed;
        if (on_frame) on_frame();
        continue;
      }
    }
    try {
      FrameFit fit;
      if (previous) {
        fit = tracker_->Fit(LoadScan(input, i, options_.tracking), *previous, &*previous);
      } else {
        const PreparedScan scan = LoadScan(input, i, options_.first_frame);
        fit = starter_->Fit(scan, starter_->Initialize(scan, &shape_.betas));
      }
      WriteFrame(fit_dir, MakeRecord(id, shape_.side, *starter_, fit, previous.has_value()),
                 starter_.get(), &fit);
      previous = fit.params;
      ++summary.num_fitted;
    } catch (const Error& e) {
      FrameFitRecord record;
      record.frameset = id;
      record.side = shape_.side;
      record.error = e.what();
      WriteFrame(fit_dir, record, nullptr, nullptr);
      FOOTSCAN_LOG_WARN("fitting", "frameset {}: {}", id, record.error);
      summary.errors.push_back(fmt::format("frameset {}: {}", id, e.what()));
      ++summary.num_failed;
    }
    if (on_frame) on_frame();
  }
  return summary;
}

SequenceFitSummary WriteFitSummary(const std::vector<frameset_id_t>& framesets,
                                   const SequenceShape& shape, const std::string& model_name,
                                   const SequenceFitOptions& options,
                                   const std::filesystem::path& fit_dir,
                                   const nlohmann::json& info, const SequenceFitSummary* timing) {
  SequenceFitSummary summary;
  if (timing != nullptr) {
    summary.num_resumed = timing->num_resumed;
    summary.shape_seconds = timing->shape_seconds;
    summary.tracking_seconds = timing->tracking_seconds;
  }
  summary.side = shape.side;
  summary.betas = shape.betas;
  summary.num_frames = static_cast<int>(framesets.size());
  nlohmann::json frames = nlohmann::json::array();
  double sum_rms = 0, sum_contact = 0, sum_seconds = 0, sum_linear_rms = 0, sum_offset = 0;
  int num_deformer = 0;
  for (frameset_id_t id : framesets) {
    const std::filesystem::path path = FrameRecordPath(fit_dir, id);
    FrameFitRecord record;
    record.frameset = id;
    if (std::filesystem::exists(path)) {
      record = ReadFrameRecord(path);
    } else {
      record.error = "no fit record (its chunk was not fitted)";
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
    if (record.linear) {
      ++num_deformer;
      sum_linear_rms += record.linear->residuals.scan_to_model_rms_m;
      sum_offset += record.mean_rest_offset_m;
    }
  }
  summary.deformer = num_deformer > 0;
  if (num_deformer > 0) {
    summary.mean_linear_scan_rms_m = sum_linear_rms / num_deformer;
    summary.mean_rest_offset_m = sum_offset / num_deformer;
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

namespace {

// The shape of a resumed fit: shape.json, or (fits written before it) the first "ok" record.
std::optional<SequenceShape> ResumedShape(const SequenceInput& input,
                                          const std::filesystem::path& fit_dir) {
  if (std::filesystem::exists(ShapeFilePath(fit_dir))) {
    return ReadSequenceShape(ShapeFilePath(fit_dir));
  }
  for (frameset_id_t id : input.framesets) {
    if (auto record = OkRecord(fit_dir, id)) {
      SequenceShape shape;
      shape.side = record->side;
      shape.betas = record->params.betas;
      return shape;
    }
  }
  return std::nullopt;
}

}  // namespace

SequenceFitSummary FitSequence(const SequenceInput& input,
                               std::shared_ptr<const SuprModel> right_model,
                               const SequenceFitOptions& options,
                               const std::filesystem::path& fit_dir, const nlohmann::json& info) {
  options.Check();
  if (!right_model) throw InvalidArgument("FitSequence: no model");
  const size_t n = input.framesets.size();
  if (n == 0) throw InvalidArgument("FitSequence: the sequence has no frames");
  std::filesystem::create_directories(fit_dir / "frames");
  SequenceFitSummary timing;
  const auto t0 = Clock::now();

  // 1. Side and shape (from an earlier run when resuming).
  std::optional<SequenceShape> shape;
  if (options.resume) shape = ResumedShape(input, fit_dir);
  if (!shape) {
    shape = EstimateSequenceShape(input, right_model, options);
    WriteSequenceShape(ShapeFilePath(fit_dir), *shape);
  }
  timing.shape_seconds = Since(t0);

  // 2. Tracking in parallel chunks.
  const auto t1 = Clock::now();
  const ChunkFitter fitter(right_model, *shape, options);
  const size_t threads = static_cast<size_t>(std::max(1, NumThreads()));
  size_t chunks = options.num_chunks > 0 ? static_cast<size_t>(options.num_chunks) : threads;
  chunks = std::clamp<size_t>(std::min(chunks, n / static_cast<size_t>(options.min_chunk_frames)),
                              1, n);
  ProgressReporter progress("fit", n,
                            options.progress ? ProgressReporter::Mode::kAuto
                                             : ProgressReporter::Mode::kNever);
  std::mutex mutex;
  ParallelFor(0, chunks, [&](size_t chunk) {
    const ChunkFitSummary part =
        fitter.Fit(input, chunk * n / chunks, (chunk + 1) * n / chunks, fit_dir, [&] {
          std::lock_guard lock(mutex);
          progress.Advance();
        });
    std::lock_guard lock(mutex);
    timing.num_resumed += part.num_resumed;
  });
  progress.Finish();
  timing.tracking_seconds = Since(t1);

  // 3. Summary (last, so a complete fit.json means a complete fit).
  return WriteFitSummary(input.framesets, *shape, fitter.model().name, options, fit_dir, info,
                         &timing);
}

}  // namespace footscan
