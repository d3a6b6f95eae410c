#include "calib/refractive_camera.h"

#include "core/options.h"

#include <fmt/format.h>

#include <cmath>
#include <utility>

namespace footscan {

std::array<double, kPlateNumParams> GlassPlate::ToArray() const {
  return {normal.x(), normal.y(), normal.z(), offset_m, thickness_m};
}

void GlassPlate::Check() const {
  OptionChecker check("GlassPlate");
  const double norm = normal.norm();
  check.That("normal", fmt::format("[{}, {}, {}]", normal.x(), normal.y(), normal.z()),
             std::abs(norm - 1.0) <= 1e-6, fmt::format("must be a unit vector, has norm {}", norm));
  check.That("offset_m", offset_m, std::isfinite(offset_m), "must be finite");
  check.Greater("thickness_m", thickness_m, 0.0);
  check.Greater("refractive_index", refractive_index, 1.0);
  check.Greater("size_x_m", size_x_m, 0.0);
  check.Greater("size_y_m", size_y_m, 0.0);
}

RefractiveCamera::RefractiveCamera(PinholeCamera pinhole, const Rigid3d& cam_from_world,
                                   const GlassPlate& plate)
    : pinhole_(std::move(pinhole)),
      cam_from_world_(cam_from_world),
      plate_(plate),
      plate_params_(plate.ToArray()) {
  plate_.Check();
  const double gap = plate_.offset_m - plate_.thickness_m - plate_.normal.dot(center_in_world());
  if (!(gap > 0.0)) {
    throw InvalidArgument(fmt::format(
        "RefractiveCamera: the camera centre is {:.4f} m above the glass plate's bottom surface; "
        "a camera seeing through the plate must be below it (check cam_from_world and the "
        "plate's offset and thickness)",
        -gap));
  }
}

ProjectionResult RefractiveCamera::Project(const Eigen::Vector3d& point_in_world) const {
  ProjectionResult result;
  result.status =
      RefractiveProject(pinhole_.params(), cam_from_world_.rotation.coeffs().data(),
                        cam_from_world_.translation.data(), plate_params_.data(),
                        plate_.refractive_index, point_in_world.data(), result.pixel.data());
  return result;
}

RefractiveJacobians RefractiveCamera::ProjectWithJacobians(
    const Eigen::Vector3d& point_in_world) const {
  constexpr int kPoint = 0, kIntrinsics = 3, kPlate = 3 + kPinholeNumParams;
  using Jet = ceres::Jet<double, kPlate + kPlateNumParams>;
  Jet point[3], intrinsics[kPinholeNumParams], plate[kPlateNumParams], q[4], t[3], pixel[2];
  for (int i = 0; i < 3; ++i) point[i] = Jet(point_in_world[i], kPoint + i);
  for (int i = 0; i < kPinholeNumParams; ++i)
    intrinsics[i] = Jet(pinhole_.params()[i], kIntrinsics + i);
  for (int i = 0; i < kPlateNumParams; ++i) plate[i] = Jet(plate_params_[i], kPlate + i);
  for (int i = 0; i < 4; ++i) q[i] = Jet(cam_from_world_.rotation.coeffs()[i]);
  for (int i = 0; i < 3; ++i) t[i] = Jet(cam_from_world_.translation[i]);
  RefractiveJacobians result;
  result.status = RefractiveProject(intrinsics, q, t, plate, plate_.refractive_index, point, pixel);
  if (result.status != ProjectionStatus::kOk) return result;
  for (int row = 0; row < 2; ++row) {
    result.pixel[row] = pixel[row].a;
    result.d_pixel_d_point.row(row) = pixel[row].v.segment<3>(kPoint);
    result.d_pixel_d_intrinsics.row(row) = pixel[row].v.segment<kPinholeNumParams>(kIntrinsics);
    result.d_pixel_d_plate.row(row) = pixel[row].v.segment<kPlateNumParams>(kPlate);
  }
  return result;
}

RefractedRay RefractiveCamera::TracePixel(const Eigen::Vector2d& pixel) const {
  RefractedRay ray;
  ray.center = center_in_world();
  const std::optional<Eigen::Vector3d> direction_in_cam = pinhole_.UnprojectToCam(pixel);
  if (!direction_in_cam) {
    ray.status = ProjectionStatus::kNoConvergence;
    return ray;
  }
  ray.direction_air = (cam_from_world_.rotation.inverse() * *direction_in_cam).normalized();
  ray.status =
      RefractThroughPlate(plate_params_.data(), plate_.refractive_index, ray.center.data(),
                          ray.direction_air.data(), ray.top_point.data(), ray.direction_out.data());
  if (ray.status != ProjectionStatus::kOk) return ray;
  // The segment inside the glass, for callers that draw or check the path.
  const Eigen::Vector3d& n = plate_.normal;
  const double bottom = plate_.offset_m - plate_.thickness_m;
  ray.bottom_point =
      ray.center + (bottom - n.dot(ray.center)) / n.dot(ray.direction_air) * ray.direction_air;
  ray.direction_glass = (ray.top_point - ray.bottom_point).normalized();
  return ray;
}

std::optional<WorldRay> RefractiveCamera::Unproject(const Eigen::Vector2d& pixel) const {
  const RefractedRay ray = TracePixel(pixel);
  if (ray.status != ProjectionStatus::kOk) return std::nullopt;
  return WorldRay{ray.top_point, ray.direction_out};
}

}  // namespace footscan
