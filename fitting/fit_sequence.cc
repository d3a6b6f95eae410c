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

// One side's fitters (first-frame and tracking options).
struct SideModel {
  std::string side;
  std::shared_ptr<const SuprModel> model;
  std::unique_ptr<FootFitter> first, tracking, starter;  // starter: chunk starts, shape fixed
};

SideModel MakeSide(std::string side, std::shared_ptr<const SuprModel> model,
                   const SequenceFitOptions& options) {
  SideModel out;
  out.side = std::move(side);
  out.model = model;
  const DeformerStage deformer{options.deformer, out.side == "left"};
  out.first = std::make_unique<FootFitter>(model, options.first_frame);
  out.tracking = std::make_unique<FootFitter>(model, options.tracking, deformer);
  FitOptions start_options = options.first_frame;
  start_options.fit_shape = false;
  out.starter = std::make_unique<FootFitter>(model, start_options, deformer);
  return out;
}

PreparedScan LoadScan(const SequenceInput& input, size_t index, const FitOptions& options) {
  const TriMesh mesh = input.load(index);
  return PrepareScan(MeshVertices(mesh), MeshFaces(mesh), options);
}

// Writes a frame's record and meshes (meshes first, the record last).
void WriteFrame(const std::filesystem::path& fit_dir, const FrameFitRecord& record,
                const SideModel* side, const FrameFit* fit) {
  const std::filesystem::path json = FrameRecordPath(fit_dir, record.frameset);
  if (fit != nullptr && side != nullptr) {
    std::filesystem::path mesh = json;
    WriteMesh(mesh.replace_extension(".ply"),
              MeshFromArrays(fit->model_vertices, side->model->faces));
    const FaceMatrix& faces = side->first->surface().fine_faces;
    WriteMesh(FrameSurfacePath(fit_dir, record.frameset),
              MeshFromArrays(fit->surface_vertices, faces));
    if (fit->linear) {
      WriteMesh(FrameSurfacePath(fit_dir, record.frameset, true),
                MeshFromArrays(fit->linear->surface_vertices, faces));
    }
  }
  WriteJsonFileAtomic(json, record.ToJson());
}

FrameFitRecord MakeRecord(frameset_id_t id, const SideModel& side, const FrameFit& fit,
                          bool tracked) {
  FrameFitRecord record;
  record.frameset = id;
  record.ok = true;
  record.side = side.side;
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
    measure.side = ParseFootSide(side.side);
    record.measurements = MeasureFoot(fit.surface_vertices, side.first->surface().fine_faces, measure);
  } catch (const Error& e) {
    record.measurement_error = e.what();
  }
  return record;
}

FrameFitRecord FailedRecord(frameset_id_t id, const std::string& side, const std::string& error) {
  FrameFitRecord record;
  record.frameset = id;
  record.side = side;
  record.error = error;
  return record;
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
  SequenceFitSummary summary;
  summary.num_frames = static_cast<int>(n);
  const auto t0 = Clock::now();

  // Existing records (resume).
  std::vector<std::optional<FrameFitRecord>> records(n);
  if (options.resume) {
    for (size_t i = 0; i < n; ++i) {
      const auto path = FrameRecordPath(fit_dir, input.framesets[i]);
      if (!std::filesystem::exists(path)) continue;
      FrameFitRecord record = ReadFrameRecord(path);
      if (record.ok) records[i] = std::move(record);
    }
  }

  // 1-2. Side and shape (from resumed records when there are any).
  std::vector<SideModel> sides;
  std::optional<size_t> chosen;
  const SideModel* side = nullptr;
  Eigen::VectorXd betas;
  for (const auto& record : records) {
    if (!record) continue;
    summary.side = record->side;
    betas = record->params.betas;
    break;
  }
  auto side_model = [&](const std::string& name) {
    return name == "right" ? right_model : std::make_shared<const SuprModel>(MirrorFootModel(*right_model));
  };
  std::vector<std::string> failures(n);
  if (!summary.side.empty()) {
    sides.push_back(MakeSide(summary.side, side_model(summary.side), options));
    side = &sides[0];
  } else {
    const std::vector<std::string> candidates =
        options.side == "auto" ? std::vector<std::string>{"right", "left"}
                               : std::vector<std::string>{options.side};
    for (const auto& name : candidates) sides.push_back(MakeSide(name, side_model(name), options));
    // Shape frames spread over the sequence.
    const size_t k = std::min<size_t>(n, static_cast<size_t>(options.shape_frames));
    std::vector<size_t> shape_indices;
    for (size_t j = 0; j < k; ++j) shape_indices.push_back(k == 1 ? 0 : j * (n - 1) / (k - 1));
    std::vector<PreparedScan> scans;
    std::vector<FootFitParams> starts;
    for (size_t index : shape_indices) {
      try {
        PreparedScan scan = LoadScan(input, index, options.first_frame);
        if (side == nullptr) {  // the side: the better of the candidates on this frame
          double best = 1e9;
          std::string last_error;
          std::optional<FootFitParams> best_params;
          for (const SideModel& candidate : sides) {
            try {
              const FrameFit fit = candidate.first->Fit(scan, candidate.first->Initialize(scan));
              if (fit.residuals.scan_to_model_rms_m < best) {
                best = fit.residuals.scan_to_model_rms_m;
                side = &candidate;
                best_params = fit.params;
              }
            } catch (const Error& e) {
              last_error = e.what();
            }
          }
          if (side == nullptr) throw NumericalError(last_error);
          starts.push_back(*best_params);
          FOOTSCAN_LOG_INFO("fitting", "side: {} (scan RMS {:.2f} mm)", side->side, best * 1e3);
        } else {
          starts.push_back(side->first->Fit(scan, side->first->Initialize(scan)).params);
        }
        scans.push_back(std::move(scan));
      } catch (const Error& e) {
        failures[index] = e.what();
        FOOTSCAN_LOG_WARN("fitting", "frameset {}: {}", input.framesets[index], e.what());
      }
    }
    if (side == nullptr || scans.empty()) {
      throw NumericalError("no frame of the sequence could be fitted for the shape estimate (" +
                           std::to_string(shape_indices.size()) + " tried; first error: " +
                           (failures[shape_indices[0]].empty() ? std::string("none")
                                                               : failures[shape_indices[0]]) + ")");
    }
    std::vector<const PreparedScan*> pointers;
    for (const auto& scan : scans) pointers.push_back(&scan);
    try {
      betas = side->first->FitShared(pointers, starts)[0].params.betas;
    } catch (const Error& e) {
      FOOTSCAN_LOG_WARN("fitting", "joint shape fit failed ({}); using the first frame's", e.what());
      betas = starts[0].betas;
    }
    summary.side = side->side;
  }
  summary.betas = betas;
  summary.shape_seconds = Since(t0);

  // 3. Tracking in parallel chunks.
  const auto t1 = Clock::now();
  const size_t threads = static_cast<size_t>(std::max(1, NumThreads()));
  size_t chunks = options.num_chunks > 0 ? static_cast<size_t>(options.num_chunks) : threads;
  chunks = std::clamp<size_t>(std::min(chunks, n / static_cast<size_t>(options.min_chunk_frames)),
                              1, n);
  ProgressReporter progress("fit", n,
                            options.progress ? ProgressReporter::Mode::kAuto
                                             : ProgressReporter::Mode::kNever);
  std::mutex mutex;
  ParallelFor(0, chunks, [&](size_t chunk) {
    const size_t begin = chunk * n / chunks, end = (chunk + 1) * n / chunks;
    std::optional<FootFitParams> previous;
    for (size_t i = begin; i < end; ++i) {
      const frameset_id_t id = input.framesets[i];
      if (records[i]) {
        previous = records[i]->params;
        std::lock_guard lock(mutex);
        ++summary.num_resumed;
        progress.Advance();
        continue;
      }
      FrameFitRecord record;
      try {
        FrameFit fit;
        if (previous) {
          const PreparedScan scan = LoadScan(input, i, options.tracking);
          fit = side->tracking->Fit(scan, *previous, &*previous);
        } else {
          const FootFitter& starter = *side->starter;
          const PreparedScan scan = LoadScan(input, i, options.first_frame);
          fit = starter.Fit(scan, starter.Initialize(scan, &betas));
        }
        record = MakeRecord(id, *side, fit, previous.has_value());
        WriteFrame(fit_dir, record, side, &fit);
        previous = fit.params;
      } catch (const Error& e) {
        record = FailedRecord(id, side->side, failures[i].empty() ? e.what() : failures[i]);
        WriteFrame(fit_dir, record, nullptr, nullptr);
        FOOTSCAN_LOG_WARN("fitting", "frameset {}: {}", id, record.error);
      }
      std::lock_guard lock(mutex);
      records[i] = record;
      progress.Advance();
    }
  });
  progress.Finish();
  summary.tracking_seconds = Since(t1);

  // 4. Summary (last, so a complete fit.json means a complete fit).
  nlohmann::json frames = nlohmann::json::array();
  double sum_rms = 0, sum_contact = 0, sum_seconds = 0, sum_linear_rms = 0, sum_offset = 0;
  int num_deformer = 0;
  for (size_t i = 0; i < n; ++i) {
    const FrameFitRecord& record = *records[i];
    frames.push_back({{"frameset", record.frameset},
                      {"file", "frames/" + FrameRecordPath("", record.frameset).filename().string()},
                      {"status", record.ok ? "ok" : "failed"}});
    if (!record.ok) {
      ++summary.num_failed;
      summary.errors.push_back(fmt::format("frameset {}: {}", record.frameset, record.error));
      continue;
    }
    ++summary.num_fitted;
    sum_rms += record.residuals.scan_to_model_rms_m;
    summary.max_scan_rms_m = std::max(summary.max_scan_rms_m, record.residuals.scan_to_model_rms_m);
    int contact = 0;
    for (uint8_t c : record.contact) contact += c;
    sum_contact += contact;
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
  json["model"] = side->model->name;
  json["surface_levels"] = options.first_frame.surface_levels;
  json["info"] = info;
  json["frames"] = frames;
  WriteJsonFileAtomic(fit_dir / "fit.json", json);
  return summary;
}

}  // namespace footscan
