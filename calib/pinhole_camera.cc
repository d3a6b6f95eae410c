#include "calib/pinhole_camera.h"

#include "core/options.h"

#include <ceres/jet.h>

#include <cmath>

namespace footscan {

std::optional<Eigen::Vector2d> BrownConradyUndistort(const double* intrinsics,
                                                     const Eigen::Vector2d& distorted) {
  const double k1 = intrinsics[4], k2 = intrinsics[5], p1 = intrinsics[6], p2 = intrinsics[7],
               k3 = intrinsics[8];
  constexpr int kMaxIterations = 30;
  Eigen::Vector2d p = distorted;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double d_radial = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);  // d radial / d r^2
    const Eigen::Vector2d residual(
        x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - distorted.x(),
        y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - distorted.y());
    Eigen::Matrix2d jacobian;
    jacobian(0, 0) = radial + 2.0 * x * x * d_radial + 2.0 * p1 * y + 6.0 * p2 * x;
    jacobian(0, 1) = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y;
    jacobian(1, 0) = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y;
    jacobian(1, 1) = radial + 2.0 * y * y * d_radial + 6.0 * p1 * y + 2.0 * p2 * x;
    // Cramer's rule for the 2x2 Newton system J step = residual.
    const double det = jacobian(0, 0) * jacobian(1, 1) - jacobian(0, 1) * jacobian(1, 0);
    if (!std::isfinite(det) || std::abs(det) < 1e-12) return std::nullopt;
    const Eigen::Vector2d step(
        (jacobian(1, 1) * residual.x() - jacobian(0, 1) * residual.y()) / det,
        (jacobian(0, 0) * residual.y() - jacobian(1, 0) * residual.x()) / det);
    p -= step;
    if (step.norm() <= 1e-16 * (1.0 + p.norm())) return p;
    if (residual.norm() == 0.0) return p;
  }
  // Accept a final state whose residual is at rounding level even if the step criterion was
  // never met exactly (steps can oscillate at the last bit).
  Eigen::Vector2d check;
  BrownConradyDistort(intrinsics, p.x(), p.y(), &check.x(), &check.y());
  if ((check - distorted).norm() <= 1e-14 * (1.0 + distorted.norm())) return p;
  return std::nullopt;
}

std::array<double, kPinholeNumParams> BrownConradyIntrinsics::ToArray() const {
  return {fx, fy, cx, cy, k1, k2, p1, p2, k3};
}

BrownConradyIntrinsics BrownConradyIntrinsics::FromArray(const double* params) {
  return {params[0], params[1], params[2], params[3], params[4],
          params[5], params[6], params[7], params[8]};
}

PinholeCamera::PinholeCamera(const BrownConradyIntrinsics& intrinsics, int width, int height)
    : intrinsics_(intrinsics), params_(intrinsics.ToArray()), width_(width), height_(height) {
  OptionChecker check("PinholeCamera");
  check.Greater("width", width, 0);
  check.Greater("height", height, 0);
  check.Greater("fx", intrinsics.fx, 0.0);
  check.Greater("fy", intrinsics.fy, 0.0);
  for (double value : params_)
    check.That("intrinsics", value, std::isfinite(value), "must be finite");
}

ProjectionResult PinholeCamera::ProjectFromCam(const Eigen::Vector3d& point_in_cam) const {
  ProjectionResult result;
  if (!PinholeProjectFromCam(params_.data(), point_in_cam.data(), result.pixel.data())) {
    result.status = ProjectionStatus::kBehindCamera;
  }
  return result;
}

PinholeJacobians PinholeCamera::ProjectWithJacobians(const Eigen::Vector3d& point_in_cam) const {
  using Jet = ceres::Jet<double, 3 + kPinholeNumParams>;
  Jet point[3];
  Jet params[kPinholeNumParams];
  for (int i = 0; i < 3; ++i) point[i] = Jet(point_in_cam[i], i);
  for (int i = 0; i < kPinholeNumParams; ++i) params[i] = Jet(params_[i], 3 + i);
  Jet pixel[2];
  PinholeJacobians result;
  if (!PinholeProjectFromCam(params, point, pixel)) {
    result.status = ProjectionStatus::kBehindCamera;
    return result;
  }
  for (int row = 0; row < 2; ++row) {
    result.pixel[row] = pixel[row].a;
    result.d_pixel_d_point.row(row) = pixel[row].v.head<3>();
    result.d_pixel_d_intrinsics.row(row) = pixel[row].v.tail<kPinholeNumParams>();
  }
  return result;
}

std::optional<Eigen::Vector3d> PinholeCamera::UnprojectToCam(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - intrinsics_.cx) / intrinsics_.fx,
                                  (pixel.y() - intrinsics_.cy) / intrinsics_.fy);
  const std::optional<Eigen::Vector2d> normalized =
      BrownConradyUndistort(params_.data(), distorted);
  if (!normalized) return std::nullopt;
  return Eigen::Vector3d(normalized->x(), normalized->y(), 1.0);
}

bool PinholeCamera::InImage(const Eigen::Vector2d& pixel, double margin_px) const {
  return pixel.x() >= -0.5 + margin_px && pixel.x() <= width_ - 0.5 - margin_px &&
         pixel.y() >= -0.5 + margin_px && pixel.y() <= height_ - 0.5 - margin_px;
}

}  // namespace footscan
