// Evaluation of SUPR-Foot fits against the simulator's ground truth (sim owns the truth):
// distances of the fitted surface to the true deformed surface (mean and 95th percentile,
// overall and where the truth touches the glass), the contact vector's IoU and the foot
// measurements' errors. `footscan eval fit FIT --truth TRUTH` prints it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/mesh.h"
#include "core/types.h"

namespace footscan {

struct SurfaceError {
  double mean_m = 0, p95_m = 0, max_m = 0;  // over all fitted vertices
  double contact_mean_m = 0, contact_p95_m = 0;  // fitted vertices nearest a true contact vertex
  int num_vertices = 0, num_contact_vertices = 0;
};

// Distance of every fitted vertex to the true surface (closest point on its triangles). The
// contact region: fitted vertices whose closest true triangle has a vertex in contact.
SurfaceError MeasureSurfaceError(const VertexMatrix& fitted, const VertexMatrix& truth_vertices,
                                 const FaceMatrix& truth_faces,
                                 const std::vector<uint8_t>& truth_contact);

struct FrameEvaluation {
  frameset_id_t frameset = 0;
  bool fitted = false;            // false: the fit failed for the frame (error kept)
  std::string error;
  SurfaceError surface;
  double contact_iou = 0;
  bool deformer = false;          // fitted with the deformer stage: the linear-only fit below
  SurfaceError linear_surface;
  double linear_contact_iou = 0;
  bool truth_contact = false;     // the true foot touches the glass in this frame
  double foot_length_error_m = 0;  // fitted - true
  double ball_width_error_m = 0;
  double heel_width_error_m = 0;
};

// Surface and contact figures averaged over frames (one fit variant).
struct FitAccuracy {
  int num_frames = 0;
  double mean_error_m = 0, p95_error_m = 0;  // means over the frames
  double contact_mean_error_m = 0, contact_p95_error_m = 0;  // over frames with true contact
  double mean_contact_iou = 0, min_contact_iou = 0;
  nlohmann::json ToJson() const;  // millimetres
};

struct FitEvaluation {
  std::vector<FrameEvaluation> frames;
  // Fits with the deformer stage: the linear-only and the deformer results over the frames
  // that have both; `no_contact_max_increase_m`: the largest mean-error increase of the
  // deformer over linear on frames whose truth has no contact (negative: always better).
  bool deformer = false;
  FitAccuracy linear, with_deformer;
  int num_no_contact_frames = 0;
  double no_contact_max_increase_m = 0;
  int num_fitted = 0, num_failed = 0;
  double mean_error_m = 0, p95_error_m = 0;  // mean over the fitted frames
  double contact_mean_error_m = 0, contact_p95_error_m = 0;
  double mean_contact_iou = 0, min_contact_iou = 0;
  double max_abs_foot_length_error_m = 0, max_abs_ball_width_error_m = 0,
         max_abs_heel_width_error_m = 0;

  nlohmann::json ToJson() const;  // metres and millimetres fields, see docs/fitting.md
  std::string Table() const;      // millimetres
};

// Evaluates a fit output folder (docs/formats.md, "Fit output") against a truth folder
// (sim/ground_truth.h). Frames are matched by frameset id; truth frames without a fit are
// ignored. Throws ParseError / IoError naming the file for a malformed folder.
FitEvaluation EvaluateFit(const std::filesystem::path& fit_dir,
                          const std::filesystem::path& truth_dir);

}  // namespace footscan
