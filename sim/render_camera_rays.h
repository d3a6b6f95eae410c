// Per-camera table of the exact undistortion, so the renderer does not run a Newton iteration
// per sample. The camera model (calib/pinhole_camera.h, PinholeCamera::UnprojectToCam) is
// evaluated exactly on a lattice of pixel positions every `spacing_px` pixels; a sample's
// normalised ray is interpolated bilinearly. Brown-Conrady undistortion is smooth, so the
// interpolation error is about spacing^2 / 8 times its second derivative: below 1e-3 px at
// 4 px spacing for the lab lenses (tested in render_camera_rays_test.cc against the model).
#pragma once

#include <Eigen/Core>

#include <memory>
#include <vector>

#include "calib/pinhole_camera.h"

namespace footscan {

class CameraRayTable {
 public:
  // Throws InvalidArgument for spacing < 1, NumericalError if the model cannot be undistorted
  // somewhere on the sensor (distortion far too strong).
  explicit CameraRayTable(const PinholeCamera& camera, int spacing_px = 4);

  // The undistorted normalised coordinates (x, y) of the ray (x, y, 1) in the camera frame
  // through the sensor position (u, v), pixel centres at integers; valid on
  // [-0.5, width - 0.5] x [-0.5, height - 0.5] (clamped outside).
  Eigen::Vector2d Normalized(double u, double v) const {
    const double gx = (u + 0.5) * inverse_spacing_, gy = (v + 0.5) * inverse_spacing_;
    int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
    ix = ix < 0 ? 0 : (ix > nodes_x_ - 2 ? nodes_x_ - 2 : ix);
    iy = iy < 0 ? 0 : (iy > nodes_y_ - 2 ? nodes_y_ - 2 : iy);
    const double fx = gx - ix, fy = gy - iy;
    const Eigen::Vector2d* row0 = nodes_.data() + static_cast<size_t>(iy) * nodes_x_ + ix;
    const Eigen::Vector2d* row1 = row0 + nodes_x_;
    const Eigen::Vector2d top = row0[0] + fx * (row0[1] - row0[0]);
    const Eigen::Vector2d bottom = row1[0] + fx * (row1[1] - row1[0]);
    return top + fy * (bottom - top);
  }

  int spacing_px() const { return spacing_px_; }

 private:
  int spacing_px_;
  double inverse_spacing_;
  int nodes_x_;
  int nodes_y_;
  std::vector<Eigen::Vector2d> nodes_;
};

// The table of a camera model, shared between framesets: the cameras do not change within a
// session, so each (intrinsics, image size, spacing) is built once and kept, up to
// kMaxSharedRayTables of them (the least recently used dropped). Thread-safe. The table is
// the one CameraRayTable(camera, spacing_px) builds, so renders do not depend on the cache.
inline constexpr size_t kMaxSharedRayTables = 32;
std::shared_ptr<const CameraRayTable> SharedCameraRayTable(const PinholeCamera& camera,
                                                           int spacing_px);

}  // namespace footscan
