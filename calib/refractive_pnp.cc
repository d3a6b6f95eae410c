#include "calib/refractive_pnp.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>

#include <algorithm>
#include <array>
#include <limits>

#include "calib/board.h"
#include "calib/plate_crossing.h"
#include "calib/refractive_camera.h"

namespace footscan {
namespace {

constexpr int kPoseSize = 7;  // {qx, qy, qz, qw, tx, ty, tz}, as calib/bundle_costs.h

// Reprojection error of one corner through the slab, the camera at the origin of its frame.
class SlabCornerCost {
 public:
  SlabCornerCost(const std::array<double, kPinholeNumParams>& intrinsics,
                 const std::array<double, kPlateNumParams>& plate, double refractive_index,
                 const Eigen::Vector3d& corner, const Eigen::Vector2d& pixel)
      : intrinsics_(intrinsics),
        plate_(plate),
        refractive_index_(refractive_index),
        corner_(corner),
        pixel_(pixel) {}

  template <typename T>
  bool operator()(const T* cam_from_board, T* residual) const {
    const T corner[3] = {T(corner_.x()), T(corner_.y()), T(corner_.z())};
    T point[3];
    QuaternionRotate(cam_from_board, corner, point);
    for (int i = 0; i < 3; ++i) point[i] += cam_from_board[4 + i];
    T intrinsics[kPinholeNumParams];
    for (int i = 0; i < kPinholeNumParams; ++i) intrinsics[i] = T(intrinsics_[i]);
    T plate[kPlateNumParams];
    for (int i = 0; i < kPlateNumParams; ++i) plate[i] = T(plate_[i]);
    const T identity_q[4] = {T(0), T(0), T(0), T(1)};
    const T zero_t[3] = {T(0), T(0), T(0)};
    T projected[2];
    if (RefractiveProject(intrinsics, identity_q, zero_t, plate, refractive_index_, point,
                          projected) != ProjectionStatus::kOk) {
      return false;
    }
    residual[0] = T(pixel_.x()) - projected[0];
    residual[1] = T(pixel_.y()) - projected[1];
    return true;
  }

 private:
  std::array<double, kPinholeNumParams> intrinsics_;
  std::array<double, kPlateNumParams> plate_;
  double refractive_index_;
  Eigen::Vector3d corner_;
  Eigen::Vector2d pixel_;
};

// How far the board centre moves in the camera frame, mm.
double CentreMoveMm(const Rigid3d& before, const Rigid3d& after, const Eigen::Vector3d& centre) {
  return 1e3 * ((after * centre) - (before * centre)).norm();
}

}  // namespace

std::optional<Rigid3d> RefinePoseThroughSlab(const BrownConradyIntrinsics& intrinsics,
                                             const SlabInCamera& slab,
                                             const std::vector<Eigen::Vector3d>& corners_in_board,
                                             const std::vector<Eigen::Vector2d>& pixels,
                                             const Rigid3d& initial_cam_from_board) {
  if (corners_in_board.size() != pixels.size() || corners_in_board.size() < 4) return std::nullopt;
  const Eigen::Vector3d normal = slab.normal_in_cam.normalized();
  // Place the slab half-way to the nearest corner (where it lies does not change the image).
  double nearest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& corner : corners_in_board) {
    nearest = std::min(nearest, normal.dot(initial_cam_from_board * corner));
  }
  if (!(nearest > 2.0 * slab.thickness_m)) return std::nullopt;
  const std::array<double, kPlateNumParams> plate = {
      normal.x(), normal.y(), normal.z(), 0.5 * (nearest + slab.thickness_m), slab.thickness_m};
  const Eigen::Quaterniond& q = initial_cam_from_board.rotation;
  const Eigen::Vector3d& t = initial_cam_from_board.translation;
  std::array<double, kPoseSize> pose = {q.x(), q.y(), q.z(), q.w(), t.x(), t.y(), t.z()};
  ceres::Problem problem;
  const std::array<double, kPinholeNumParams> k = intrinsics.ToArray();
  for (size_t i = 0; i < pixels.size(); ++i) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<SlabCornerCost, 2, kPoseSize>(
            new SlabCornerCost(k, plate, slab.refractive_index, corners_in_board[i], pixels[i])),
        new ceres::HuberLoss(1.0), pose.data());
  }
  problem.SetManifold(pose.data(), new ceres::ProductManifold<ceres::EigenQuaternionManifold,
                                                              ceres::EuclideanManifold<3>>());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 50;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return std::nullopt;
  return Rigid3d(Eigen::Quaterniond(pose[3], pose[0], pose[1], pose[2]).normalized(),
                 Eigen::Vector3d(pose[4], pose[5], pose[6]));
}

GlassViewRefinement RefineEdgesThroughGlass(const CalibrationData& data, const GlassPlate& plate,
                                            const std::vector<RigCamera>& cameras,
                                            const std::vector<bool>& pose_below_glass,
                                            const std::vector<int>& view_of_edge,
                                            std::vector<ViewGraphEdge>* edges) {
  const std::vector<Eigen::Vector3d> corners[2] = {
      BoardCornerPositions(data.board, BoardFace::kFront),
      data.board.double_sided ? BoardCornerPositions(data.board, BoardFace::kBack)
                              : std::vector<Eigen::Vector3d>{}};
  const Eigen::Vector3d centre(0.5 * data.board.PatternWidth(), 0.5 * data.board.PatternHeight(), 0.0);
  GlassViewRefinement summary;
  std::vector<double> shifts;
  for (size_t e = 0; e < edges->size(); ++e) {
    ViewGraphEdge& edge = (*edges)[e];
    const RigCamera& camera = cameras[edge.camera_index];
    const bool below = !pose_below_glass.empty() && pose_below_glass[edge.pose_index];
    const PlateCrossing crossing = CrossingFor(camera.role, below);
    if (crossing == PlateCrossing::kNone) continue;
    const BoardDetection& detection = data.views[view_of_edge[e]].detection;
    const auto& face = corners[detection.face == BoardFace::kFront ? 0 : 1];
    std::vector<Eigen::Vector3d> points;
    for (int id : detection.corner_ids) points.push_back(face[id]);
    // The normal from the camera's side of the glass towards the board.
    const Eigen::Vector3d away = crossing == PlateCrossing::kUpward ? plate.normal : -plate.normal;
    SlabInCamera slab{camera.cam_from_world.rotation * away.normalized(),
                      plate.thickness_m, plate.refractive_index};
    const std::optional<Rigid3d> refined = RefinePoseThroughSlab(
        camera.intrinsics, slab, points, detection.pixels, edge.cam_from_board);
    if (!refined) {
      ++summary.num_failed;
      continue;
    }
    shifts.push_back(CentreMoveMm(edge.cam_from_board, *refined, centre));
    edge.cam_from_board = *refined;
    ++summary.num_refined;
  }
  if (!shifts.empty()) {
    std::nth_element(shifts.begin(), shifts.begin() + shifts.size() / 2, shifts.end());
    summary.median_shift_mm = shifts[shifts.size() / 2];
  }
  return summary;
}

}  // namespace footscan
