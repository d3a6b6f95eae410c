// Detector accuracy against a known truth: every detected corner of a calibration data set
// compared with the projection of the true board corner by the true rig (through the glass
// where the ray crosses it, calib/plate_crossing.h). For simulated sessions, whose renderer
// is exact, this measures the detector's own noise and bias per camera, per kind of view
// (direct, upward through the glass from below, downward through it from above) and as the
// mean offset of each view: the figure a calibration's reprojection RMS is compared with, and
// a bias the bundle adjustment would absorb into principal points and rotations.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "calib/calibrate.h"
#include "calib/rig.h"
#include "core/rigid3.h"

namespace footscan {

// Statistics of detected - true pixel over a set of corners.
struct DetectionErrorStats {
  int num_corners = 0;
  Eigen::Vector2d mean_px = Eigen::Vector2d::Zero();  // mean error (a bias), px
  double rms_px = 0.0;       // sqrt(mean |error|^2) over the corners within 1 px
  double rms_all_px = 0.0;   // the same over every corner
  double median_px = 0.0;    // median |error|
  double max_px = 0.0;
  int num_far = 0;           // corners farther than 1 px
};

struct DetectionCameraTruth {
  std::string name;
  DetectionErrorStats all;
  DetectionErrorStats direct;    // no glass between the camera and the board
  DetectionErrorStats through;   // seen through the glass (up from below, or down from above)
  double max_view_bias_px = 0.0;  // largest |mean error| of one view (>= 6 corners)
};

struct DetectionTruthReport {
  DetectionErrorStats all;
  DetectionErrorStats direct;
  DetectionErrorStats upward;    // cameras below, boards above the glass
  DetectionErrorStats downward;  // cameras above, boards under the glass
  std::vector<DetectionCameraTruth> cameras;  // in data.cameras order
  int num_views = 0;
};

// Compares every view of `data` with the truth. `truth` must have every camera of `data` (by
// name); `world_from_board[f]` is the true pose of frame f (nullopt: frame skipped).
// Throws InvalidArgument for a camera missing from the truth or a frame count mismatch.
DetectionTruthReport CompareDetectionsWithTruth(
    const CalibrationData& data, const Rig& truth,
    const std::vector<std::optional<Rigid3d>>& world_from_board);

// As JSON: {"all": stats, "direct", "upward", "downward", "num_views", "cameras": [{"name",
// "all", "direct", "through", "max_view_bias_px"}]}, stats {"num_corners", "mean_px" [x, y],
// "rms_px", "rms_all_px", "median_px", "max_px", "num_far"}; and as a readable table.
nlohmann::json DetectionTruthJson(const DetectionTruthReport& report);
std::string DetectionTruthText(const DetectionTruthReport& report);

}  // namespace footscan
