#include "sim/projector.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "calib/example_rigs.h"
#include "core/error.h"
#include "core/options.h"

namespace footscan {

void SpecklePatternOptions::Check() const {
  OptionChecker check("SpecklePatternOptions");
  check.Greater("width", width, 0);
  check.Greater("height", height, 0);
  check.InRange("dots_per_pixel", dots_per_pixel, 1e-6, 1.0);
  check.Greater("dot_sigma_px", dot_sigma_px, 0.0);
  check.InRange("fill", fill, 0.0, 0.999);
}

float ProjectorPattern::Sample(const Eigen::Vector2d& pixel) const {
  const double x = pixel.x(), y = pixel.y();
  if (!(x >= -0.5 && y >= -0.5 && x <= width - 0.5 && y <= height - 0.5)) return 0.0f;
  // Clamp to the centres of the border pixels (the pattern is constant to the sensor edge).
  const double cx = std::clamp(x, 0.0, width - 1.0), cy = std::clamp(y, 0.0, height - 1.0);
  const int x0 = std::min(static_cast<int>(cx), width - 2 < 0 ? 0 : width - 2);
  const int y0 = std::min(static_cast<int>(cy), height - 2 < 0 ? 0 : height - 2);
  const int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
  const float fx = static_cast<float>(cx - x0), fy = static_cast<float>(cy - y0);
  const float* row0 = values.data() + static_cast<size_t>(y0) * width;
  const float* row1 = values.data() + static_cast<size_t>(y1) * width;
  const float top = row0[x0] + fx * (row0[x1] - row0[x0]);
  const float bottom = row1[x0] + fx * (row1[x1] - row1[x0]);
  return top + fy * (bottom - top);
}

ProjectorPattern MakeSpecklePattern(const SpecklePatternOptions& options) {
  options.Check();
  ProjectorPattern pattern;
  pattern.width = options.width;
  pattern.height = options.height;
  std::vector<float> dots(static_cast<size_t>(options.width) * options.height, 0.0f);
  std::mt19937_64 random(options.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const size_t num_dots =
      static_cast<size_t>(options.dots_per_pixel * options.width * options.height);
  const double sigma = options.dot_sigma_px;
  const int reach = static_cast<int>(std::ceil(3.0 * sigma));
  for (size_t i = 0; i < num_dots; ++i) {
    const double px = uniform(random) * options.width - 0.5;
    const double py = uniform(random) * options.height - 0.5;
    const int ix = static_cast<int>(std::lround(px)), iy = static_cast<int>(std::lround(py));
    for (int y = std::max(0, iy - reach); y <= std::min(options.height - 1, iy + reach); ++y) {
      for (int x = std::max(0, ix - reach); x <= std::min(options.width - 1, ix + reach); ++x) {
        const double r2 = (x - px) * (x - px) + (y - py) * (y - py);
        dots[static_cast<size_t>(y) * options.width + x] +=
            static_cast<float>(std::exp(-0.5 * r2 / (sigma * sigma)));
      }
    }
  }
  pattern.values.resize(dots.size());
  const float fill = static_cast<float>(options.fill);
  for (size_t i = 0; i < dots.size(); ++i) {
    pattern.values[i] = fill + (1.0f - fill) * std::min(dots[i], 1.0f);
  }
  return pattern;
}

void Projector::Check() const {
  OptionChecker check(fmt::format("Projector[{}]", name));
  check.GreaterEqual("irradiance", irradiance, 0.0);
  check.Greater("reference_distance_m", reference_distance_m, 0.0);
  check.Greater("intrinsics.fx", intrinsics.fx, 0.0);
  check.Greater("intrinsics.fy", intrinsics.fy, 0.0);
  check.Greater("pattern.width", pattern.width, 0);
  check.Greater("pattern.height", pattern.height, 0);
  check.That("pattern.values", pattern.values.size(),
             pattern.values.size() == static_cast<size_t>(pattern.width) * pattern.height,
             "must hold width x height values");
}

Projector MakeSpeckleProjector(const std::string& name, CameraRole role,
                               const Eigen::Vector3d& center, const Eigen::Vector3d& target,
                               const Eigen::Vector3d& up_hint, double fov_x_rad,
                               const SpecklePatternOptions& pattern_options, double irradiance) {
  OptionChecker check("MakeSpeckleProjector");
  check.InRange("fov_x_rad", fov_x_rad, 1e-3, 3.0);
  Projector projector;
  projector.name = name;
  projector.role = role;
  projector.pattern = MakeSpecklePattern(pattern_options);
  const double focal = 0.5 * pattern_options.width / std::tan(0.5 * fov_x_rad);
  projector.intrinsics.fx = focal;
  projector.intrinsics.fy = focal;
  projector.intrinsics.cx = 0.5 * (pattern_options.width - 1);
  projector.intrinsics.cy = 0.5 * (pattern_options.height - 1);
  projector.projector_from_world = LookAt(center, target, up_hint);
  projector.irradiance = irradiance;
  projector.reference_distance_m = (target - center).norm();
  projector.Check();
  return projector;
}

namespace {

// Inverse-square falloff relative to the reference distance.
double Falloff(const Projector& projector, double distance_m) {
  const double ratio = projector.reference_distance_m / std::max(distance_m, 1e-6);
  return ratio * ratio;
}

}  // namespace

ProjectorLighting::ProjectorLighting(const Projector& projector, const GlassPlate* plate,
                                     double glass_transmittance)
    : projector_(projector),
      plate_(plate),
      transmittance_(glass_transmittance),
      intrinsics_(projector.intrinsics.ToArray()),
      center_(projector.center_in_world()) {
  if (projector.role == CameraRole::kBelow && plate == nullptr) {
    throw InvalidArgument(fmt::format(
        "Projector[{}] is below the glass but the rig has no plate; add the plate to the rig",
        projector.name));
  }
  const Eigen::Quaterniond& q = projector.projector_from_world.rotation;
  quaternion_[0] = q.x();
  quaternion_[1] = q.y();
  quaternion_[2] = q.z();
  quaternion_[3] = q.w();
  if (plate != nullptr) plate_params_ = plate->ToArray();
  undistorted_ = true;
  for (int i = 4; i < kPinholeNumParams; ++i) undistorted_ = undistorted_ && intrinsics_[i] == 0.0;
}

std::optional<ProjectorLight> ProjectorLighting::FromAbove(const Eigen::Vector3d& point) const {
  Eigen::Vector2d pixel;
  if (!PinholeProject(intrinsics_.data(), quaternion_,
                      projector_.projector_from_world.translation.data(), point.data(),
                      pixel.data())) {
    return std::nullopt;
  }
  const float value = projector_.pattern.Sample(pixel);
  if (value <= 0.0f) return std::nullopt;
  const Eigen::Vector3d to_center = center_ - point;
  const double distance = to_center.norm();
  ProjectorLight light;
  light.irradiance = projector_.irradiance * value * Falloff(projector_, distance);
  light.to_light = to_center / distance;
  light.free_path_m = distance;
  return light;
}

std::optional<ProjectorLight> ProjectorLighting::FromBelow(const Eigen::Vector3d& point_in) const {
  const GlassPlate& plate = *plate_;
  // A point on the glass top (contact) may come out a hair below it from a ray hit.
  const double height = plate.normal.dot(point_in) - plate.offset_m;
  const Eigen::Vector3d point =
      height < 0.0 && height > -1e-5 ? Eigen::Vector3d(point_in - height * plate.normal)
                                     : point_in;
  Eigen::Vector2d pixel;
  if (RefractiveProject(intrinsics_.data(), quaternion_,
                        projector_.projector_from_world.translation.data(), plate_params_.data(),
                        plate.refractive_index, point.data(),
                        pixel.data()) != ProjectionStatus::kOk) {
    return std::nullopt;
  }
  const float value = projector_.pattern.Sample(pixel);
  if (value <= 0.0f) return std::nullopt;
  // The pixel's ray in air (the exact inverse of the projection). A parallel slab leaves the
  // ray's direction unchanged, so the light reaches the point along the air direction; it left
  // the glass top max(height, 0) / cos(angle) before the point.
  Eigen::Vector2d normalized((pixel.x() - intrinsics_[2]) / intrinsics_[0],
                             (pixel.y() - intrinsics_[3]) / intrinsics_[1]);
  if (!undistorted_) {
    const auto undistorted = BrownConradyUndistort(intrinsics_.data(), normalized);
    if (!undistorted) return std::nullopt;
    normalized = *undistorted;
  }
  const Eigen::Vector3d direction =
      (projector_.projector_from_world.rotation.inverse() *
       Eigen::Vector3d(normalized.x(), normalized.y(), 1.0))
          .normalized();
  const double cosine = plate.normal.dot(direction);
  if (!(cosine > 0.0)) return std::nullopt;
  ProjectorLight light;
  light.irradiance = projector_.irradiance * value * transmittance_ *
                     Falloff(projector_, (point - center_).norm());
  light.to_light = -direction;
  light.free_path_m = std::max(height, 0.0) / cosine;
  return light;
}

std::optional<ProjectorLight> ProjectorLighting::LightAt(const Eigen::Vector3d& point,
                                                         const Eigen::Vector3d* normal) const {
  if (projector_.role == CameraRole::kBelow) {
    // Refraction in a 12 mm plate turns the path by far less than the 3 degrees of slack.
    if (normal != nullptr && normal->dot((center_ - point).normalized()) < -0.05) {
      return std::nullopt;
    }
    return FromBelow(point);
  }
  if (plate_ != nullptr && plate_->normal.dot(point) < plate_->offset_m - 1e-9) {
    return std::nullopt;  // below the glass top: the plate is in the way
  }
  if (normal != nullptr && normal->dot(center_ - point) <= 0.0) return std::nullopt;
  return FromAbove(point);
}

std::optional<ProjectorLight> ProjectorLightAt(const Projector& projector,
                                               const GlassPlate* plate,
                                               double glass_transmittance,
                                               const Eigen::Vector3d& point_in_world) {
  return ProjectorLighting(projector, plate, glass_transmittance).LightAt(point_in_world);
}

}  // namespace footscan
