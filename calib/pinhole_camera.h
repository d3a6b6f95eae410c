// Pinhole camera with Brown-Conrady distortion, in OpenCV's parameterisation and pixel
// convention (pixel centres at integer coordinates), so that it agrees with cv::projectPoints:
//   x = X/Z, y = Y/Z, r^2 = x^2 + y^2, radial = 1 + k1 r^2 + k2 r^4 + k3 r^6
//   x_d = x radial + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y radial + p1 (r^2 + 2 y^2) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy
// (Brown 1966, Conrady 1919; OpenCV calib3d documentation, "Camera Calibration and 3D
// Reconstruction".)
//
// Two layers: templated free functions on raw parameter arrays, usable inside Ceres autodiff
// functors, and the PinholeCamera class for double use (project, unproject, Jacobians).
// Parameter layouts (documented in docs/formats.md):
//   intrinsics[kPinholeNumParams] = {fx, fy, cx, cy, k1, k2, p1, p2, k3}  (px, px, px, px, -)
//   cam_from_world_q[4] = {x, y, z, w}  (Eigen's coefficient order; Ceres:
//                                          ceres::EigenQuaternionManifold)
//   cam_from_world_t[3]  metres
#pragma once

#include "calib/projection.h"

#include <Eigen/Core>

#include <array>
#include <optional>

namespace footscan {

inline constexpr int kPinholeNumParams = 9;

// Rotates `point` by the quaternion q = {x, y, z, w}; q need not be normalised (it is divided
// by |q|^2), which keeps autodiff derivatives correct off the unit sphere.
template <typename T>
void QuaternionRotate(const T* q, const T* point, T* rotated) {
  // v' = v + 2 (w (u x v) + u x (u x v)) / |q|^2, u = (x, y, z).
  const T scale = T(2) / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const T uv[3] = {q[1] * point[2] - q[2] * point[1], q[2] * point[0] - q[0] * point[2],
                   q[0] * point[1] - q[1] * point[0]};
  const T uuv[3] = {q[1] * uv[2] - q[2] * uv[1], q[2] * uv[0] - q[0] * uv[2],
                    q[0] * uv[1] - q[1] * uv[0]};
  for (int i = 0; i < 3; ++i) rotated[i] = point[i] + scale * (q[3] * uv[i] + uuv[i]);
}

// Brown-Conrady distortion of normalised image coordinates (x, y) -> (x_d, y_d).
template <typename T>
void BrownConradyDistort(const T* intrinsics, const T& x, const T& y, T* x_d, T* y_d) {
  const T& k1 = intrinsics[4];
  const T& k2 = intrinsics[5];
  const T& p1 = intrinsics[6];
  const T& p2 = intrinsics[7];
  const T& k3 = intrinsics[8];
  const T xx = x * x;
  const T yy = y * y;
  const T xy = x * y;
  const T r2 = xx + yy;
  const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
  *x_d = x * radial + T(2) * p1 * xy + p2 * (r2 + T(2) * xx);
  *y_d = y * radial + p1 * (r2 + T(2) * yy) + T(2) * p2 * xy;
}

// Projects a direction or point in the camera frame to a pixel. Returns false (pixel
// untouched) if the point is not in front of the camera (Z <= 0).
template <typename T>
bool PinholeProjectFromCam(const T* intrinsics, const T* point_in_cam, T* pixel) {
  if (!(point_in_cam[2] > T(0))) return false;
  const T x = point_in_cam[0] / point_in_cam[2];
  const T y = point_in_cam[1] / point_in_cam[2];
  T x_d, y_d;
  BrownConradyDistort(intrinsics, x, y, &x_d, &y_d);
  pixel[0] = intrinsics[0] * x_d + intrinsics[2];
  pixel[1] = intrinsics[1] * y_d + intrinsics[3];
  return true;
}

// Projects a world point: point_in_cam = cam_from_world * point_in_world.
template <typename T>
bool PinholeProject(const T* intrinsics, const T* cam_from_world_q, const T* cam_from_world_t,
                    const T* point_in_world, T* pixel) {
  T point_in_cam[3];
  QuaternionRotate(cam_from_world_q, point_in_world, point_in_cam);
  for (int i = 0; i < 3; ++i) point_in_cam[i] += cam_from_world_t[i];
  return PinholeProjectFromCam(intrinsics, point_in_cam, pixel);
}

// Inverts the distortion: the normalised point (x, y) whose distortion is `distorted`, by
// Newton's method with the analytic 2x2 Jacobian of the distortion, started at `distorted`.
// Converges to < 1e-15 in normalised units (about 1e-12 px) for mild to moderate distortion;
// nullopt if it does not converge (e.g. far outside the region where the map is invertible).
std::optional<Eigen::Vector2d> BrownConradyUndistort(const double* intrinsics,
                                                     const Eigen::Vector2d& distorted);

// Intrinsic parameters by name; ToArray() gives the layout of the templated functions.
struct BrownConradyIntrinsics {
  double fx = 0.0;  // focal length along x, px, > 0
  double fy = 0.0;  // focal length along y, px, > 0
  double cx = 0.0;  // principal point x, px (pixel centres at integers)
  double cy = 0.0;  // principal point y, px
  double k1 = 0.0;  // radial distortion r^2 coefficient
  double k2 = 0.0;  // radial distortion r^4 coefficient
  double p1 = 0.0;  // tangential distortion coefficient
  double p2 = 0.0;  // tangential distortion coefficient
  double k3 = 0.0;  // radial distortion r^6 coefficient

  std::array<double, kPinholeNumParams> ToArray() const;
  static BrownConradyIntrinsics FromArray(const double* params);
  bool operator==(const BrownConradyIntrinsics&) const = default;
};

// Jacobians of a projection at one point.
struct PinholeJacobians {
  ProjectionStatus status = ProjectionStatus::kOk;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  Eigen::Matrix<double, 2, 3> d_pixel_d_point = Eigen::Matrix<double, 2, 3>::Zero();
  Eigen::Matrix<double, 2, kPinholeNumParams> d_pixel_d_intrinsics =
      Eigen::Matrix<double, 2, kPinholeNumParams>::Zero();
};

// A pinhole camera with Brown-Conrady distortion and its image size, in the camera frame
// (x right, y down, z forward). The constructor checks the parameters (InvalidArgument).
class PinholeCamera {
 public:
  PinholeCamera(const BrownConradyIntrinsics& intrinsics, int width, int height);

  const BrownConradyIntrinsics& intrinsics() const { return intrinsics_; }
  const double* params() const { return params_.data(); }
  int width() const { return width_; }
  int height() const { return height_; }

  // Pixel of a point in the camera frame (kBehindCamera if Z <= 0).
  ProjectionResult ProjectFromCam(const Eigen::Vector3d& point_in_cam) const;
  // The pixel and its derivatives with respect to the point and the intrinsics (exact, by
  // forward-mode automatic differentiation).
  PinholeJacobians ProjectWithJacobians(const Eigen::Vector3d& point_in_cam) const;
  // The ray through a pixel as a direction in the camera frame with Z = 1; nullopt if the
  // undistortion does not converge.
  std::optional<Eigen::Vector3d> UnprojectToCam(const Eigen::Vector2d& pixel) const;

  // Whether a pixel lies on the sensor: [-0.5, width - 0.5] x [-0.5, height - 0.5], shrunk by
  // `margin_px`.
  bool InImage(const Eigen::Vector2d& pixel, double margin_px = 0.0) const;

 private:
  BrownConradyIntrinsics intrinsics_;
  std::array<double, kPinholeNumParams> params_;
  int width_;
  int height_;
};

}  // namespace footscan
