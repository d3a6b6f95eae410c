// One Ceres bundle adjustment over a whole rig calibration: every camera's intrinsics
// (pinhole + Brown-Conrady k1, k2, p1, p2, k3; any of them can be held fixed), every camera's
// extrinsics, every board pose, and the glass plate shared by all cameras under it (normal on
// the unit sphere, thickness; the offset held fixed because refraction alone cannot observe it,
// REFRACTION.md; the refractive index is a constant from the rig file). Cameras below the glass
// are projected exactly through the plate (calib/refractive_camera.h, automatic derivatives),
// cameras above it as plain pinholes. The gauge is fixed by holding one board pose fixed (the
// board lying on the glass defines the world frame) or, for plain image sets, one camera.
//
// Residual of one corner: the detected pixel minus the projection of the board corner (the
// back face of the fixed board on the glass is held on the top surface, bundle_costs.h)
//   world_from_board * corner_in_board  (corner_in_board from BoardCornerPositions(face)),
// under a robust loss; after each solve, corners whose error exceeds
// max(outlier_min_px, outlier_sigmas * 1.4826 * median error) are dropped and the problem is
// solved again. The covariance of the parameters (ceres::Covariance at the optimum, scaled by
// the residual variance) is reported as standard deviations.
#pragma once

#include <Eigen/Core>

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/rig.h"
#include "core/rigid3.h"

namespace footscan {

// One detected board corner in one image.
struct CornerObservation {
  int camera_index = 0;   // into BundleInput::cameras
  int pose_index = 0;     // into BundleInput::world_from_board
  BoardFace face = BoardFace::kFront;
  int corner_id = 0;      // into BoardCornerPositions(board, face)
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // px, pixel centres at integers
};

struct BundleInput {
  std::vector<RigCamera> cameras;          // initial values; the role selects the model
  std::optional<GlassPlate> plate;         // initial plate; required for cameras below
  BoardDefinition board;
  std::vector<Rigid3d> world_from_board;   // initial board poses
  // Per board pose: held under the glass (seen directly from below, through the glass from
  // above, calib/plate_crossing.h); empty: every pose above the glass.
  std::vector<bool> pose_below_glass;
  std::vector<CornerObservation> observations;
  int fixed_pose = -1;    // board pose held fixed (defines the world), or -1
  int fixed_camera = -1;  // camera whose cam_from_world is held fixed, or -1
};

struct BundleOptions {
  bool refraction = true;  // false: cameras below are treated as pinholes (for comparison)
  std::vector<std::string> fixed_intrinsics;  // names among fx fy cx cy k1 k2 p1 p2 k3
  bool estimate_plate_normal = true;     // refine the plate normal (2 dof on the sphere)
  bool estimate_plate_thickness = true;  // refine the thickness (else the rig file's)
  std::string loss = "huber";      // "huber", "cauchy" or "none"
  double loss_scale_px = 1.0;      // robust loss scale, px, > 0
  int outlier_rounds = 2;          // re-solves after dropping outliers, >= 0
  double outlier_sigmas = 5.0;     // outlier threshold in robust sigmas, > 0
  double outlier_min_px = 1.0;     // never drop corners with an error below this, px, > 0
  int max_iterations = 100;        // Levenberg-Marquardt iterations per solve, >= 1
  bool compute_covariance = true;  // standard deviations from ceres::Covariance
  int num_threads = 0;             // 0: all cores

  // Throws InvalidArgument naming the field.
  void Check() const;
};

struct BundleCameraSummary {
  std::string name;
  camera_id_t id = 0;
  int num_observations = 0;   // corners used (inliers)
  int num_outliers = 0;       // corners dropped
  double rms_px = 0.0;        // sqrt(mean |residual|^2) over the inliers
  std::array<double, kPinholeNumParams> intrinsics_stddev{};  // fx fy cx cy k1 k2 p1 p2 k3
  double rotation_stddev_rad = 0.0;     // of cam_from_world (largest axis)
  double translation_stddev_m = 0.0;    // of cam_from_world.translation (largest axis)
};

struct BundleSummary {
  double initial_rms_px = 0.0;
  double final_rms_px = 0.0;
  int num_observations = 0;   // inliers
  int num_outliers = 0;
  int num_iterations = 0;     // over all solves
  double solve_time_s = 0.0;
  bool covariance_ok = false;
  std::string covariance_message;  // why it failed, if it did
  double plate_normal_stddev_rad = 0.0;  // largest tangent direction
  double plate_thickness_stddev_m = 0.0;
  std::vector<BundleCameraSummary> cameras;
  std::string termination;  // Ceres' brief report of the last solve

  std::string BriefReport() const;
};

struct BundleResult {
  std::vector<RigCamera> cameras;
  std::optional<GlassPlate> plate;
  std::vector<Rigid3d> world_from_board;
  std::vector<Eigen::Vector2d> residuals_px;  // per observation: detected - projected
  std::vector<bool> inlier;                   // per observation
  BundleSummary summary;
};

// Runs the adjustment. Throws InvalidArgument for inconsistent input (indices out of range, a
// camera below without a plate, no gauge) and NumericalError if projection fails at the start.
BundleResult RunBundleAdjustment(const BundleInput& input, const BundleOptions& options = {});

// Residuals of every observation for given parameters (no optimisation); NaN where the point
// cannot be projected.
std::vector<Eigen::Vector2d> ComputeResiduals(const BundleInput& input, bool refraction);

}  // namespace footscan
