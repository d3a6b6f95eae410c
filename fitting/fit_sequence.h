// Fitting a whole sequence of scans (one subject, one foot), in three steps that can also be
// run apart (the batch runs them as tasks of their own, docs/batch.md):
//   1. EstimateSequenceShape: side and shape. Unless given, the first usable frame is fitted
//      with the right model and its mirror (the left) and the better fit decides, so either
//      foot fits without a hint; `shape_frames` frames spread over the sequence are fitted
//      alone, then jointly with one shared shape (FootFitter::FitShared). The result is a
//      small file, FIT/shape.json (SequenceShape); the shape is fixed afterwards.
//   2. ChunkFitter::Fit: a chunk of frames [begin, end) with the fixed shape; each frame starts
//      from the previous frame's solution with a temporal prior to it, the chunk's first frame
//      from the automatic initialisation (or, with `chunk_from_previous`, tracked from the
//      record of the frame before the chunk when there is one). With a deformation network
//      (`deformer`) the fitted frames get the deformer stage (fit_frame.h) and their records
//      keep the linear-only fit too (its parameters, contact, residuals and surface
//      NNNNNN-linear-surface.ply); the shape always comes from linear fits. Frames with an "ok"
//      record are not fitted again (resume; the next frame tracks from the record's
//      parameters, which JSON round-trips exactly). A frame that fails (not a foot, empty) gets
//      a record with its error and the others are still fitted.
//   3. WriteFitSummary: FIT/fit.json over all frames, written last.
// FitSequence does the three in one call (`footscan fit`): the frames split into contiguous
// chunks fitted in parallel. Output per frame: a JSON record (parameters, contact vector,
// residuals, measurements) and two PLY meshes (model mesh and fitted surface). The output
// format is in docs/formats.md, "Fit output"; shape.json in docs/batch.md.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/mesh.h"
#include "core/types.h"
#include "fitting/fit_frame.h"
#include "fitting/foot_measurements.h"

namespace footscan {

inline constexpr std::string_view kFitFormat = "footscan-fit";
inline constexpr std::string_view kFitFrameFormat = "footscan-fit-frame";
// Version 2 added the deformer stage's keys ("linear", "deformer"); version 1 files still read.
inline constexpr int kFitFormatVersion = 2;
inline constexpr int kFitFormatMinVersion = 1;

struct SequenceFitOptions {
  FitOptions first_frame;        // the side, shape and chunk-start fits
  FitOptions tracking;           // tracked frames (fit_shape is ignored: the shape is fixed)
  int shape_frames = 4;          // frames of the joint shape estimate, >= 1
  std::string side = "auto";     // "auto", "right" or "left"
  int num_chunks = 0;            // parallel tracking chunks (0: one per thread), >= 0
  int min_chunk_frames = 10;     // chunks are at least this long, >= 1
  // A chunk's first frame tracks from the "ok" record of the frame before the chunk when that
  // exists (sequential chunks then equal one chunk exactly); off: the automatic initialisation
  // (chunks independent of each other, what parallel and batch fits need).
  bool chunk_from_previous = false;
  bool resume = true;            // skip frames whose record exists (with status "ok")
  bool progress = true;          // a progress bar (quiet in tests anyway)
  // The deformation network of the right-foot model (null: linear fits only); applied to the
  // tracked and chunk-start frames, mirrored for a left foot.
  std::shared_ptr<const DeformerNetwork> deformer;

  SequenceFitOptions();
  void Check() const;  // throws InvalidArgument naming the field
};

// The scans of a sequence: frameset ids and a loader (called from worker threads).
struct SequenceInput {
  std::vector<frameset_id_t> framesets;
  std::function<TriMesh(size_t index)> load;
};

// The linear-only fit of a frame fitted with the deformer stage.
struct LinearFitRecord {
  FootFitParams params;
  std::vector<uint8_t> contact;
  FitResiduals residuals;
};

// A frame's record as written (and read back for resuming and evaluation).
struct FrameFitRecord {
  frameset_id_t frameset = 0;
  bool ok = false;
  std::string error;              // when !ok
  std::string side;               // "right" / "left"
  FootFitParams params;
  std::vector<uint8_t> contact;   // the model's contact vector
  int scan_contact_vertices = 0;
  FitResiduals residuals;
  std::optional<FootMeasurements> measurements;
  std::string measurement_error;  // when the measurements failed
  double seconds = 0;
  bool tracked = false;           // started from the previous frame
  // Deformer stage: the linear-only fit, and the network's offsets (|rest offset| over the
  // model vertices, metres).
  std::optional<LinearFitRecord> linear;
  double mean_rest_offset_m = 0, max_rest_offset_m = 0;

  nlohmann::json ToJson() const;
  static FrameFitRecord FromJson(const nlohmann::json& json, const std::string& file);
};

struct SequenceFitSummary {
  std::string side;
  Eigen::VectorXd betas;
  int num_frames = 0, num_fitted = 0, num_failed = 0, num_resumed = 0;
  double mean_scan_rms_m = 0, max_scan_rms_m = 0;
  double mean_contact_vertices = 0;
  double shape_seconds = 0, tracking_seconds = 0;
  double mean_frame_seconds = 0;
  bool deformer = false;              // the deformer stage was applied
  double mean_linear_scan_rms_m = 0;  // deformer frames: the linear fits' scan RMS
  double mean_rest_offset_m = 0;      // deformer frames: mean |offset| over vertices and frames
  std::vector<std::string> errors;  // "frameset N: message" of the failed frames

  std::string BriefReport() const;
  nlohmann::json ToJson() const;
};

inline constexpr std::string_view kSequenceShapeFormat = "footscan-batch-shape";
inline constexpr int kSequenceShapeVersion = 1;

// The per-sequence side and shape, FIT/shape.json (format "footscan-batch-shape", version 1,
// the name it had when only the batch wrote it).
struct SequenceShape {
  std::string side;                      // "right" / "left"
  Eigen::VectorXd betas;                 // the shared shape
  std::vector<frameset_id_t> framesets;  // the frames it was estimated from (fitted ones)
  std::vector<std::string> errors;       // "frameset N: message" of shape frames that failed

  nlohmann::json ToJson() const;
  static SequenceShape FromJson(const nlohmann::json& json, const std::string& file);
};

std::filesystem::path ShapeFilePath(const std::filesystem::path& fit_dir);  // FIT/shape.json
void WriteSequenceShape(const std::filesystem::path& file, const SequenceShape& shape);
SequenceShape ReadSequenceShape(const std::filesystem::path& file);  // ParseError naming the key

// Step 1. Throws NumericalError when no shape frame could be fitted.
SequenceShape EstimateSequenceShape(const SequenceInput& input,
                                    std::shared_ptr<const SuprModel> right_model,
                                    const SequenceFitOptions& options);

struct ChunkFitSummary {
  int num_fitted = 0, num_failed = 0, num_resumed = 0;
  std::vector<std::string> errors;  // "frameset N: message"
};

// Step 2: the fitters of one side with a fixed shape; Fit may run from several threads.
class ChunkFitter {
 public:
  ChunkFitter(std::shared_ptr<const SuprModel> right_model, const SequenceShape& shape,
              const SequenceFitOptions& options);

  // Fits input frames [begin, end) into FIT/frames (created); `on_frame` (may be empty) is
  // called after each frame, fitted or resumed.
  ChunkFitSummary Fit(const SequenceInput& input, size_t begin, size_t end,
                      const std::filesystem::path& fit_dir,
                      const std::function<void()>& on_frame = {}) const;

  const SuprModel& model() const { return *model_; }

 private:
  std::shared_ptr<const SuprModel> model_;  // the side's model
  SequenceShape shape_;
  SequenceFitOptions options_;
  std::unique_ptr<FootFitter> starter_, tracker_;
};

// Step 3: FIT/fit.json from the records of `framesets` (a missing record counts as failed).
// `timing` (may be null) supplies num_resumed, shape_seconds and tracking_seconds.
SequenceFitSummary WriteFitSummary(const std::vector<frameset_id_t>& framesets,
                                   const SequenceShape& shape, const std::string& model_name,
                                   const SequenceFitOptions& options,
                                   const std::filesystem::path& fit_dir,
                                   const nlohmann::json& info,
                                   const SequenceFitSummary* timing = nullptr);

// The side's model: the right model or its mirror.
std::shared_ptr<const SuprModel> SideFootModel(std::shared_ptr<const SuprModel> right_model,
                                               const std::string& side);

// Steps 1-3: fits the sequence and writes FIT (created), shape.json included. `right_model` is
// a right-foot model (the left is its mirror); `info` goes into fit.json (e.g. session and
// recon paths). Resuming, the shape comes from shape.json (or, for fits written before it
// existed, from the first "ok" record).
SequenceFitSummary FitSequence(const SequenceInput& input,
                               std::shared_ptr<const SuprModel> right_model,
                               const SequenceFitOptions& options,
                               const std::filesystem::path& fit_dir,
                               const nlohmann::json& info = nlohmann::json::object());

// Frame record file names: FIT/frames/NNNNNN.json, NNNNNN.ply (model), NNNNNN-surface.ply,
// NNNNNN-linear-surface.ply (deformer fits).
std::filesystem::path FrameRecordPath(const std::filesystem::path& fit_dir, frameset_id_t id);
std::filesystem::path FrameSurfacePath(const std::filesystem::path& fit_dir, frameset_id_t id,
                                       bool linear = false);
FrameFitRecord ReadFrameRecord(const std::filesystem::path& file);

// The per-frame scans of a reconstruction output folder: OUT/frames/NNNNNN.ply, or a folder
// of NNNNNN.ply files itself. Throws NotFound when there is none.
SequenceInput ReconFrames(const std::filesystem::path& recon_dir);

}  // namespace footscan
