#include "calib/bundle.h"

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <ceres/sphere_manifold.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include "calib/bundle_costs.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"

namespace footscan {
namespace {

using internal::kPoseSize;
using Pose = std::array<double, kPoseSize>;

constexpr std::array<const char*, kPinholeNumParams> kIntrinsicNames = {
    "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};

Pose PoseFromRigid(const Rigid3d& transform) {
  const Eigen::Quaterniond& q = transform.rotation;
  return {q.x(), q.y(), q.z(), q.w(), transform.translation.x(), transform.translation.y(),
          transform.translation.z()};
}

Rigid3d RigidFromPose(const Pose& pose) {
  return Rigid3d(Eigen::Quaterniond(pose[3], pose[0], pose[1], pose[2]),
                 Eigen::Vector3d(pose[4], pose[5], pose[6]));
}

// The parameters being optimised, in stable storage (Ceres keeps pointers into it).
struct Parameters {
  std::vector<std::array<double, kPinholeNumParams>> intrinsics;
  std::vector<Pose> cam_from_world;
  std::vector<Pose> world_from_board;
  std::array<double, 3> normal = {0.0, 0.0, 1.0};
  double offset = 0.0;
  double thickness = 0.0;
  double refractive_index = 1.0;
};

Parameters MakeParameters(const BundleInput& input) {
  Parameters parameters;
  for (const RigCamera& camera : input.cameras) {
    parameters.intrinsics.push_back(camera.intrinsics.ToArray());
    parameters.cam_from_world.push_back(PoseFromRigid(camera.cam_from_world));
  }
  for (const Rigid3d& pose : input.world_from_board) {
    parameters.world_from_board.push_back(PoseFromRigid(pose));
  }
  if (input.plate) {
    const Eigen::Vector3d normal = input.plate->normal.normalized();
    parameters.normal = {normal.x(), normal.y(), normal.z()};
    parameters.offset = input.plate->offset_m;
    parameters.thickness = input.plate->thickness_m;
    parameters.refractive_index = input.plate->refractive_index;
  }
  return parameters;
}

bool PoseBelowGlass(const BundleInput& input, int pose_index) {
  return !input.pose_below_glass.empty() && input.pose_below_glass[pose_index];
}

// How the ray of an observation crosses the plate (kNone for every one without refraction).
PlateCrossing Crossing(const BundleInput& input, const CornerObservation& observation,
                       bool refraction) {
  if (!refraction) return PlateCrossing::kNone;
  return CrossingFor(input.cameras[observation.camera_index].role,
                     PoseBelowGlass(input, observation.pose_index));
}

// The back face of the fixed board (the board lying on the glass) touches the top surface.
bool OnTopSurface(const BundleInput& input, const CornerObservation& observation) {
  return observation.pose_index == input.fixed_pose && observation.face == BoardFace::kBack;
}

// Residual (detected - projected) of one observation; nullopt if it cannot be projected.
std::optional<Eigen::Vector2d> Residual(const BundleInput& input, const Parameters& parameters,
                                        const std::vector<Eigen::Vector3d>* corners,
                                        const CornerObservation& observation, bool refraction) {
  const int c = observation.camera_index;
  const Eigen::Vector3d& corner =
      corners[observation.face == BoardFace::kFront ? 0 : 1][observation.corner_id];
  Eigen::Vector2d residual;
  bool ok = false;
  const PlateCrossing crossing = Crossing(input, observation, refraction);
  if (crossing != PlateCrossing::kNone) {
    internal::RefractiveCornerCost cost(observation.pixel, corner, parameters.refractive_index,
                                        OnTopSurface(input, observation),
                                        crossing == PlateCrossing::kDownward);
    ok = cost(parameters.intrinsics[c].data(), parameters.cam_from_world[c].data(),
              parameters.world_from_board[observation.pose_index].data(),
              parameters.normal.data(), &parameters.offset, &parameters.thickness,
              residual.data());
  } else {
    internal::PinholeCornerCost cost(observation.pixel, corner);
    ok = cost(parameters.intrinsics[c].data(), parameters.cam_from_world[c].data(),
              parameters.world_from_board[observation.pose_index].data(), residual.data());
  }
  if (!ok) return std::nullopt;
  return residual;
}

void CheckInput(const BundleInput& input, const BundleOptions& options) {
  options.Check();
  input.board.Check();
  if (input.cameras.empty()) throw InvalidArgument("RunBundleAdjustment: no cameras");
  if (input.observations.empty()) throw InvalidArgument("RunBundleAdjustment: no observations");
  const int num_cameras = static_cast<int>(input.cameras.size());
  const int num_poses = static_cast<int>(input.world_from_board.size());
  if (input.fixed_pose < 0 && input.fixed_camera < 0) {
    throw InvalidArgument("RunBundleAdjustment: set fixed_pose or fixed_camera to fix the gauge");
  }
  if (input.fixed_pose >= num_poses || input.fixed_camera >= num_cameras) {
    throw InvalidArgument("RunBundleAdjustment: fixed_pose or fixed_camera out of range");
  }
  if (!input.pose_below_glass.empty() &&
      (static_cast<int>(input.pose_below_glass.size()) != num_poses || !input.plate)) {
    throw InvalidArgument("RunBundleAdjustment: pose_below_glass needs one entry per board pose "
                          "and a plate");
  }
  const int num_corners = input.board.NumCorners();
  for (size_t i = 0; i < input.observations.size(); ++i) {
    const CornerObservation& observation = input.observations[i];
    if (observation.camera_index < 0 || observation.camera_index >= num_cameras ||
        observation.pose_index < 0 || observation.pose_index >= num_poses ||
        observation.corner_id < 0 || observation.corner_id >= num_corners ||
        (observation.face == BoardFace::kBack && !input.board.double_sided)) {
      throw InvalidArgument(fmt::format(
          "RunBundleAdjustment: observation {} (camera {}, pose {}, corner {}) is out of range",
          i, observation.camera_index, observation.pose_index, observation.corner_id));
    }
    if (options.refraction && input.cameras[observation.camera_index].role == CameraRole::kBelow &&
        !input.plate) {
      throw InvalidArgument(fmt::format(
          "RunBundleAdjustment: camera \"{}\" is below the glass but the rig has no plate",
          input.cameras[observation.camera_index].name));
    }
  }
}

std::vector<int> FixedIntrinsicIndices(const BundleOptions& options) {
  std::vector<int> indices;
  for (const std::string& name : options.fixed_intrinsics) {
    const auto it = std::find(kIntrinsicNames.begin(), kIntrinsicNames.end(), name);
    indices.push_back(static_cast<int>(it - kIntrinsicNames.begin()));
  }
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  return indices;
}

ceres::LossFunction* MakeLoss(const BundleOptions& options) {
  if (options.loss == "huber") return new ceres::HuberLoss(options.loss_scale_px);
  if (options.loss == "cauchy") return new ceres::CauchyLoss(options.loss_scale_px);
  return nullptr;
}

// Which blocks take part, for manifolds and covariance.
struct ProblemBlocks {
  std::vector<bool> camera_used;
  bool plate_used = false;
};

ProblemBlocks BuildProblem(const BundleInput& input, const BundleOptions& options,
                           const std::vector<bool>& active, Parameters* parameters,
                           ceres::Problem* problem) {
  const std::vector<Eigen::Vector3d> corners[2] = {
      BoardCornerPositions(input.board, BoardFace::kFront),
      input.board.double_sided ? BoardCornerPositions(input.board, BoardFace::kBack)
                               : std::vector<Eigen::Vector3d>{}};
  ProblemBlocks blocks;
  blocks.camera_used.assign(input.cameras.size(), false);
  std::vector<bool> pose_used(input.world_from_board.size(), false);
  for (size_t i = 0; i < input.observations.size(); ++i) {
    if (!active[i]) continue;
    const CornerObservation& observation = input.observations[i];
    const int c = observation.camera_index;
    const Eigen::Vector3d& corner =
        corners[observation.face == BoardFace::kFront ? 0 : 1][observation.corner_id];
    double* intrinsics = parameters->intrinsics[c].data();
    double* camera = parameters->cam_from_world[c].data();
    double* board = parameters->world_from_board[observation.pose_index].data();
    const PlateCrossing crossing = Crossing(input, observation, options.refraction);
    if (crossing != PlateCrossing::kNone) {
      problem->AddResidualBlock(
          internal::RefractiveCornerCost::Create(observation.pixel, corner,
                                                 parameters->refractive_index,
                                                 OnTopSurface(input, observation),
                                                 crossing == PlateCrossing::kDownward),
                                MakeLoss(options), intrinsics, camera, board,
                                parameters->normal.data(), &parameters->offset,
                                &parameters->thickness);
      blocks.plate_used = true;
    } else {
      problem->AddResidualBlock(internal::PinholeCornerCost::Create(observation.pixel, corner),
                                MakeLoss(options), intrinsics, camera, board);
    }
    blocks.camera_used[c] = true;
    pose_used[observation.pose_index] = true;
  }
  const std::vector<int> fixed = FixedIntrinsicIndices(options);
  for (size_t c = 0; c < input.cameras.size(); ++c) {
    if (!blocks.camera_used[c]) continue;
    double* intrinsics = parameters->intrinsics[c].data();
    if (fixed.size() == kPinholeNumParams) {
      problem->SetParameterBlockConstant(intrinsics);
    } else if (!fixed.empty()) {
      problem->SetManifold(intrinsics, new ceres::SubsetManifold(kPinholeNumParams, fixed));
    }
    double* camera = parameters->cam_from_world[c].data();
    problem->SetManifold(camera, new ceres::ProductManifold<ceres::EigenQuaternionManifold,
                                                            ceres::EuclideanManifold<3>>());
    if (static_cast<int>(c) == input.fixed_camera) problem->SetParameterBlockConstant(camera);
  }
  for (size_t p = 0; p < pose_used.size(); ++p) {
    if (!pose_used[p]) continue;
    double* board = parameters->world_from_board[p].data();
    problem->SetManifold(board, new ceres::ProductManifold<ceres::EigenQuaternionManifold,
                                                           ceres::EuclideanManifold<3>>());
    if (static_cast<int>(p) == input.fixed_pose) problem->SetParameterBlockConstant(board);
  }
  if (blocks.plate_used) {
    problem->SetManifold(parameters->normal.data(), new ceres::SphereManifold<3>());
    if (!options.estimate_plate_normal) problem->SetParameterBlockConstant(parameters->normal.data());
    problem->SetParameterBlockConstant(&parameters->offset);
    if (!options.estimate_plate_thickness) problem->SetParameterBlockConstant(&parameters->thickness);
  }
  return blocks;
}

int NumThreads(const BundleOptions& options) {
  if (options.num_threads > 0) return options.num_threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

ceres::Solver::Summary Solve(const BundleOptions& options, size_t num_cameras,
                             ceres::Problem* problem) {
  ceres::Solver::Options solver;
  solver.linear_solver_type = num_cameras <= 40 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = NumThreads(options);
  solver.function_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-14;
  solver.parameter_tolerance = 1e-12;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, problem, &summary);
  return summary;
}

double RobustSigma(const std::vector<double>& errors) {
  if (errors.empty()) return 0.0;
  std::vector<double> sorted = errors;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  // The norm of a 2-D Gaussian error is Rayleigh distributed: median = sigma sqrt(2 ln 2).
  return sorted[sorted.size() / 2] / std::sqrt(2.0 * std::log(2.0));
}

// Standard deviations from ceres::Covariance, scaled by the residual variance.
void ComputeCovariance(const BundleInput& input, const ProblemBlocks& blocks,
                       const BundleOptions& options, double sigma2, Parameters* parameters,
                       ceres::Problem* problem, BundleSummary* summary) {
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t c = 0; c < input.cameras.size(); ++c) {
    if (!blocks.camera_used[c]) continue;
    const double* intrinsics = parameters->intrinsics[c].data();
    if (!problem->IsParameterBlockConstant(intrinsics)) pairs.emplace_back(intrinsics, intrinsics);
    const double* camera = parameters->cam_from_world[c].data();
    if (!problem->IsParameterBlockConstant(camera)) pairs.emplace_back(camera, camera);
  }
  const bool normal_free = blocks.plate_used && options.estimate_plate_normal;
  const bool thickness_free = blocks.plate_used && options.estimate_plate_thickness;
  if (normal_free) pairs.emplace_back(parameters->normal.data(), parameters->normal.data());
  if (thickness_free) pairs.emplace_back(&parameters->thickness, &parameters->thickness);
  ceres::Covariance::Options covariance_options;
  covariance_options.num_threads = NumThreads(options);
  ceres::Covariance covariance(covariance_options);
  if (!covariance.Compute(pairs, problem)) {
    summary->covariance_message =
        "ceres::Covariance failed: the Jacobian is rank deficient (a parameter is not observed; "
        "fix it or add views)";
    return;
  }
  summary->covariance_ok = true;
  const std::vector<int> fixed = FixedIntrinsicIndices(options);
  for (size_t c = 0, k = 0; c < input.cameras.size(); ++c) {
    if (!blocks.camera_used[c]) continue;
    BundleCameraSummary& camera_summary = summary->cameras[c];
    const double* intrinsics = parameters->intrinsics[c].data();
    if (!problem->IsParameterBlockConstant(intrinsics)) {
      Eigen::Matrix<double, kPinholeNumParams, kPinholeNumParams, Eigen::RowMajor> block;
      covariance.GetCovarianceBlock(intrinsics, intrinsics, block.data());
      for (int i = 0; i < kPinholeNumParams; ++i) {
        camera_summary.intrinsics_stddev[i] = std::sqrt(std::max(0.0, block(i, i) * sigma2));
      }
    }
    const double* camera = parameters->cam_from_world[c].data();
    if (!problem->IsParameterBlockConstant(camera)) {
      Eigen::Matrix<double, 6, 6, Eigen::RowMajor> tangent;
      covariance.GetCovarianceBlockInTangentSpace(camera, camera, tangent.data());
      // EigenQuaternionManifold's tangent is half the rotation vector.
      camera_summary.rotation_stddev_rad =
          2.0 * std::sqrt(std::max(0.0, tangent.topLeftCorner<3, 3>().diagonal().maxCoeff() * sigma2));
      camera_summary.translation_stddev_m =
          std::sqrt(std::max(0.0, tangent.bottomRightCorner<3, 3>().diagonal().maxCoeff() * sigma2));
    }
    ++k;
  }
  if (normal_free) {
    Eigen::Matrix<double, 2, 2, Eigen::RowMajor> tangent;
    covariance.GetCovarianceBlockInTangentSpace(parameters->normal.data(),
                                                parameters->normal.data(), tangent.data());
    summary->plate_normal_stddev_rad =
        std::sqrt(std::max(0.0, tangent.diagonal().maxCoeff() * sigma2));
  }
  if (thickness_free) {
    double variance = 0.0;
    covariance.GetCovarianceBlock(&parameters->thickness, &parameters->thickness, &variance);
    summary->plate_thickness_stddev_m = std::sqrt(std::max(0.0, variance * sigma2));
  }
}

}  // namespace

void BundleOptions::Check() const {
  OptionChecker check("BundleOptions");
  for (const std::string& name : fixed_intrinsics) {
    check.That("fixed_intrinsics", name,
               std::find(kIntrinsicNames.begin(), kIntrinsicNames.end(), name) !=
                   kIntrinsicNames.end(),
               "must be one of fx fy cx cy k1 k2 p1 p2 k3");
  }
  check.That("loss", loss, loss == "huber" || loss == "cauchy" || loss == "none",
             "must be \"huber\", \"cauchy\" or \"none\"");
  check.Greater("loss_scale_px", loss_scale_px, 0.0);
  check.GreaterEqual("outlier_rounds", outlier_rounds, 0);
  check.Greater("outlier_sigmas", outlier_sigmas, 0.0);
  check.Greater("outlier_min_px", outlier_min_px, 0.0);
  check.GreaterEqual("max_iterations", max_iterations, 1);
  check.GreaterEqual("num_threads", num_threads, 0);
}

std::string BundleSummary::BriefReport() const {
  std::string report = fmt::format(
      "bundle adjustment: {} corners ({} outliers), RMS {:.4f} px (initial {:.4f} px), {} "
      "iterations, {:.2f} s\n",
      num_observations, num_outliers, final_rms_px, initial_rms_px, num_iterations, solve_time_s);
  for (const BundleCameraSummary& camera : cameras) {
    report += fmt::format("  {:>16}: {:6d} corners, RMS {:.4f} px\n", camera.name,
                          camera.num_observations, camera.rms_px);
  }
  return report;
}

std::vector<Eigen::Vector2d> ComputeResiduals(const BundleInput& input, bool refraction) {
  const Parameters parameters = MakeParameters(input);
  const std::vector<Eigen::Vector3d> corners[2] = {
      BoardCornerPositions(input.board, BoardFace::kFront),
      input.board.double_sided ? BoardCornerPositions(input.board, BoardFace::kBack)
                               : std::vector<Eigen::Vector3d>{}};
  std::vector<Eigen::Vector2d> residuals;
  residuals.reserve(input.observations.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const CornerObservation& observation : input.observations) {
    residuals.push_back(Residual(input, parameters, corners, observation, refraction)
                            .value_or(Eigen::Vector2d(nan, nan)));
  }
  return residuals;
}

BundleResult RunBundleAdjustment(const BundleInput& input, const BundleOptions& options) {
  CheckInput(input, options);
  const auto start = std::chrono::steady_clock::now();
  Parameters parameters = MakeParameters(input);
  const std::vector<Eigen::Vector3d> corners[2] = {
      BoardCornerPositions(input.board, BoardFace::kFront),
      input.board.double_sided ? BoardCornerPositions(input.board, BoardFace::kBack)
                               : std::vector<Eigen::Vector3d>{}};
  const size_t n = input.observations.size();
  std::vector<bool> active(n, true);
  BundleResult result;
  result.residuals_px.resize(n);
  auto update_residuals = [&] {
    double sum = 0.0;
    int count = 0;
    for (size_t i = 0; i < n; ++i) {
      const auto residual =
          Residual(input, parameters, corners, input.observations[i], options.refraction);
      if (!residual) {
        active[i] = false;
        result.residuals_px[i].setConstant(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      result.residuals_px[i] = *residual;
      if (active[i]) {
        sum += residual->squaredNorm();
        ++count;
      }
    }
    return count > 0 ? std::sqrt(sum / count) : 0.0;
  };
  result.summary.initial_rms_px = update_residuals();
  if (std::count(active.begin(), active.end(), true) == 0) {
    throw NumericalError("RunBundleAdjustment: no observation can be projected with the initial "
                         "parameters; check the initial rig (cameras below the glass must be "
                         "under the plate)");
  }
  for (int round = 0; round <= options.outlier_rounds; ++round) {
    ceres::Problem problem;
    const ProblemBlocks blocks = BuildProblem(input, options, active, &parameters, &problem);
    const ceres::Solver::Summary solver_summary = Solve(options, input.cameras.size(), &problem);
    result.summary.num_iterations += static_cast<int>(solver_summary.iterations.size());
    result.summary.termination = solver_summary.BriefReport();
    FOOTSCAN_LOG_DEBUG("calib", "{}", solver_summary.FullReport());
    result.summary.final_rms_px = update_residuals();
    FOOTSCAN_LOG_INFO("calib", "bundle round {}: RMS {:.4f} px, {}", round,
                      result.summary.final_rms_px, solver_summary.BriefReport());
    std::vector<double> errors;
    for (size_t i = 0; i < n; ++i) {
      if (active[i]) errors.push_back(result.residuals_px[i].norm());
    }
    const double threshold =
        std::max(options.outlier_min_px, options.outlier_sigmas * RobustSigma(errors));
    int dropped = 0;
    for (size_t i = 0; i < n; ++i) {
      if (active[i] && result.residuals_px[i].norm() > threshold) {
        active[i] = false;
        ++dropped;
      }
    }
    const bool last = round == options.outlier_rounds || dropped == 0;
    if (dropped > 0) result.summary.final_rms_px = update_residuals();
    if (last) {
      // Summaries and covariance for the final inlier set (re-solved if any were dropped).
      ceres::Problem final_problem;
      const ProblemBlocks final_blocks =
          BuildProblem(input, options, active, &parameters, &final_problem);
      if (dropped > 0) {
        const ceres::Solver::Summary again = Solve(options, input.cameras.size(), &final_problem);
        result.summary.num_iterations += static_cast<int>(again.iterations.size());
        result.summary.termination = again.BriefReport();
        result.summary.final_rms_px = update_residuals();
      }
      result.summary.cameras.resize(input.cameras.size());
      double sum2 = 0.0;
      int inliers = 0;
      for (size_t c = 0; c < input.cameras.size(); ++c) {
        result.summary.cameras[c].name = input.cameras[c].name;
        result.summary.cameras[c].id = input.cameras[c].id;
      }
      for (size_t i = 0; i < n; ++i) {
        BundleCameraSummary& camera = result.summary.cameras[input.observations[i].camera_index];
        if (!active[i]) {
          ++camera.num_outliers;
          continue;
        }
        const double e2 = result.residuals_px[i].squaredNorm();
        camera.rms_px += e2;
        ++camera.num_observations;
        sum2 += e2;
        ++inliers;
      }
      for (BundleCameraSummary& camera : result.summary.cameras) {
        camera.rms_px = camera.num_observations > 0
                            ? std::sqrt(camera.rms_px / camera.num_observations)
                            : 0.0;
      }
      result.summary.num_observations = inliers;
      result.summary.num_outliers = static_cast<int>(n) - inliers;
      if (options.compute_covariance) {
        const int dof = 2 * inliers - final_problem.NumParameters();
        const double sigma2 = dof > 0 ? sum2 / dof : 0.0;
        ComputeCovariance(input, final_blocks, options, sigma2, &parameters, &final_problem,
                          &result.summary);
      }
      break;
    }
  }
  result.inlier = active;
  result.cameras = input.cameras;
  for (size_t c = 0; c < input.cameras.size(); ++c) {
    result.cameras[c].intrinsics = BrownConradyIntrinsics::FromArray(parameters.intrinsics[c].data());
    result.cameras[c].cam_from_world = RigidFromPose(parameters.cam_from_world[c]);
  }
  for (const Pose& pose : parameters.world_from_board) {
    result.world_from_board.push_back(RigidFromPose(pose));
  }
  if (input.plate) {
    result.plate = *input.plate;
    result.plate->normal =
        Eigen::Vector3d(parameters.normal[0], parameters.normal[1], parameters.normal[2]).normalized();
    result.plate->offset_m = parameters.offset;
    result.plate->thickness_m = parameters.thickness;
  }
  result.summary.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace footscan
