// The fit of a sequence cut into tasks (docs/batch.md): FitSequence (fitting/fit_sequence.h)
// does side, shape and tracking in one call with chunks of its own choosing; a batch needs the
// per-sequence shape as a task of its own (Slurm runs it between the reconstruction and the fit
// arrays) and fit chunks fixed by the plan, so these are the same three steps, split:
//   EstimateSequenceShape  side and shared shape from `shape_frames` frames spread over the
//                          sequence (FitSequence's steps 1-2), written to FIT/shape.json;
//   FitChunk               frames [begin, end): the first from the automatic initialisation
//                          with the fixed shape, each next one tracked from the previous
//                          (FitSequence's step 3 for one chunk), records in the Fit output
//                          format (docs/formats.md) so `footscan eval fit` reads them;
//   WriteFitSummary        FIT/fit.json over all frames (FitSequence's step 4).
// A chunk resumes after a crash: frames with an "ok" record are kept and the next frame tracks
// from the record's parameters (JSON doubles round-trip exactly), so a resumed chunk gives the
// same records as an uninterrupted one.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fitting/fit_sequence.h"

namespace footscan {

inline constexpr std::string_view kBatchShapeFormat = "footscan-batch-shape";
inline constexpr int kBatchShapeVersion = 1;

// FIT/shape.json.
struct SequenceShape {
  std::string side;                       // "right" / "left"
  Eigen::VectorXd betas;                  // the shared shape
  std::vector<frameset_id_t> framesets;   // the frames it was estimated from (fitted ones)
  std::vector<std::string> errors;        // "frameset N: message" of shape frames that failed

  nlohmann::json ToJson() const;
  static SequenceShape FromJson(const nlohmann::json& json, const std::string& file);
};

// Throws NumericalError when no shape frame could be fitted.
SequenceShape EstimateSequenceShape(const SequenceInput& input,
                                    std::shared_ptr<const SuprModel> right_model,
                                    const SequenceFitOptions& options);

struct ChunkFitSummary {
  int num_fitted = 0, num_failed = 0, num_resumed = 0;
  std::vector<std::string> errors;  // "frameset N: message"
};

// Fits input frames [begin, end) into FIT/frames (created).
ChunkFitSummary FitChunk(const SequenceInput& input, size_t begin, size_t end,
                         std::shared_ptr<const SuprModel> right_model, const SequenceShape& shape,
                         const SequenceFitOptions& options, const std::filesystem::path& fit_dir);

// FIT/fit.json from the records of `framesets` (a missing record counts as failed).
SequenceFitSummary WriteFitSummary(const std::vector<frameset_id_t>& framesets,
                                   const SequenceShape& shape, const std::string& model_name,
                                   const SequenceFitOptions& options,
                                   const std::filesystem::path& fit_dir,
                                   const nlohmann::json& info);

// The side's model: the right model or its mirror.
std::shared_ptr<const SuprModel> SideFootModel(std::shared_ptr<const SuprModel> right_model,
                                           const std::string& side);

}  // namespace footscan
