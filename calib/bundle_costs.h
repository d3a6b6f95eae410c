// Ceres cost functors of the calibration bundle adjustment (calib/bundle.h): the reprojection
// error of one board corner in a camera above the glass (pinhole) or below it (exact
// refraction through the plate). Poses are 7-vectors {qx, qy, qz, qw, tx, ty, tz} (Eigen's
// quaternion order, ceres::EigenQuaternionManifold x EuclideanManifold<3>).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "calib/pinhole_camera.h"
#include "calib/plate_crossing.h"
#include "calib/refractive_camera.h"

namespace footscan::internal {

inline constexpr int kPoseSize = 7;

// world point of a board corner: world_from_board * corner.
template <typename T>
void BoardCornerInWorld(const T* world_from_board, const Eigen::Vector3d& corner, T* point) {
  const T corner_t[3] = {T(corner.x()), T(corner.y()), T(corner.z())};
  QuaternionRotate(world_from_board, corner_t, point);
  for (int i = 0; i < 3; ++i) point[i] += world_from_board[4 + i];
}

class PinholeCornerCost {
 public:
  PinholeCornerCost(const Eigen::Vector2d& pixel, const Eigen::Vector3d& corner_in_board)
      : pixel_(pixel), corner_(corner_in_board) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_world, const T* world_from_board,
                  T* residual) const {
    T point[3];
    BoardCornerInWorld(world_from_board, corner_, point);
    T projected[2];
    if (!PinholeProject(intrinsics, cam_from_world, cam_from_world + 4, point, projected)) {
      return false;
    }
    residual[0] = T(pixel_.x()) - projected[0];
    residual[1] = T(pixel_.y()) - projected[1];
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& pixel,
                                     const Eigen::Vector3d& corner_in_board) {
    return new ceres::AutoDiffCostFunction<PinholeCornerCost, 2, kPinholeNumParams, kPoseSize,
                                           kPoseSize>(new PinholeCornerCost(pixel, corner_in_board));
  }

 private:
  Eigen::Vector2d pixel_;
  Eigen::Vector3d corner_;
};

// Plate parameters as three blocks: normal[3] (ceres::SphereManifold<3>), offset[1],
// thickness[1], assembled into calib/refractive_camera.h's plate[5]. With `on_top_surface`
// (the back face of the board lying on the glass) the corner is taken as touching the top
// surface: it is moved along the normal onto it, p - (n . p - offset) n, so that a change of
// the normal never puts the contact below the glass top, where it could not be seen. With
// `downward` the camera is above the glass and the corner below it (a board held under the
// plate): the plate is turned over (calib/plate_crossing.h).
class RefractiveCornerCost {
 public:
  RefractiveCornerCost(const Eigen::Vector2d& pixel, const Eigen::Vector3d& corner_in_board,
                       double refractive_index, bool on_top_surface, bool downward = false)
      : pixel_(pixel),
        corner_(corner_in_board),
        refractive_index_(refractive_index),
        on_top_surface_(on_top_surface),
        downward_(downward) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_world, const T* world_from_board,
                  const T* normal, const T* offset, const T* thickness, T* residual) const {
    T point[3];
    BoardCornerInWorld(world_from_board, corner_, point);
    if (on_top_surface_) {
      using std::sqrt;
      const T inverse_norm =
          T(1) / sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
      const T unit[3] = {normal[0] * inverse_norm, normal[1] * inverse_norm,
                         normal[2] * inverse_norm};
      const T height = unit[0] * point[0] + unit[1] * point[1] + unit[2] * point[2] - offset[0];
      for (int i = 0; i < 3; ++i) point[i] -= height * unit[i];
    }
    T plate[kPlateNumParams] = {normal[0], normal[1], normal[2], offset[0], thickness[0]};
    if (downward_) {
      const T upright[kPlateNumParams] = {normal[0], normal[1], normal[2], offset[0], thickness[0]};
      FlippedPlate(upright, plate);
    }
    // Corners down to half the thickness below the top are projected as above it: a board
    // lying on the glass may settle microns into it (the noise), and is never dropped for it.
    T projected[2];
    if (RefractiveProject(intrinsics, cam_from_world, cam_from_world + 4, plate,
                          refractive_index_, point, projected,
                          -0.5 * internal::ScalarPart(thickness[0])) != ProjectionStatus::kOk) {
      return false;
    }
    residual[0] = T(pixel_.x()) - projected[0];
    residual[1] = T(pixel_.y()) - projected[1];
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& pixel,
                                     const Eigen::Vector3d& corner_in_board,
                                     double refractive_index, bool on_top_surface,
                                     bool downward = false) {
    return new ceres::AutoDiffCostFunction<RefractiveCornerCost, 2, kPinholeNumParams, kPoseSize,
                                           kPoseSize, 3, 1, 1>(new RefractiveCornerCost(
        pixel, corner_in_board, refractive_index, on_top_surface, downward));
  }

 private:
  Eigen::Vector2d pixel_;
  Eigen::Vector3d corner_;
  double refractive_index_;
  bool on_top_surface_;
  bool downward_;
};

}  // namespace footscan::internal
